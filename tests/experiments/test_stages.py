"""The stage commands' parts: learning a goal, finding traces, loading learned skills.

(The stages run end to end through the CLI in ``tests/test_cli_stages.py``.)
"""

import numpy as np
import pytest

from sporadic.experiments.rundir import RunDirError
from sporadic.experiments.stages import (
    GOALS,
    SKILL_FILES,
    find_traces,
    learn_goal,
    load_learned_skills,
)
from sporadic.skills.explore import APPROACH_BALL_EXPLORATION, explore, learn_approach_ball
from sporadic.world import World


def test_learn_goal_is_the_skills_layers_learn_approach_ball_on_the_same_traces():
    ref = learn_approach_ball(World(), 120, rng=5)
    gen = np.random.default_rng(5)
    traces = explore(World(), 120, config=APPROACH_BALL_EXPLORATION, rng=gen)
    np.testing.assert_array_equal(traces.A, ref.traces.A)
    skill, learner = learn_goal(traces, "approach-ball", gen)  # the generator, used on
    assert learner.degrees_.tolist() == ref.learner.degrees_.tolist()
    for c, c_ref in zip(skill.coefs, ref.skill.coefs, strict=True):
        np.testing.assert_array_equal(c, c_ref)
    assert (skill.name, skill.goal_error, skill.patience) == ("approach_ball", 0.1, 30)


def test_learn_goal_names_the_goals_it_knows():
    with pytest.raises(ValueError, match=r"goal must be one of \('approach-ball', "
                       r"'approach-charger'\); got 'lift'"):
        learn_goal(None, "lift", np.random.default_rng(0))


def _touch(path):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(b"")
    return path


def test_find_traces_by_goal_from_files_folders_and_models(tmp_path):
    ball = _touch(tmp_path / "a" / "approach_ball_traces.npz")
    charger = _touch(tmp_path / "b" / "models" / "approach_charger_traces.npz")
    _touch(tmp_path / "b" / "models" / "other_traces.npz")  # not a goal's: ignored in a folder
    found = find_traces([ball, tmp_path / "b"])
    assert found == {"approach-ball": ball.absolute(), "approach-charger": charger.absolute()}
    assert find_traces([ball, ball]) == {"approach-ball": ball.absolute()}  # the same file
    assert find_traces([]) == {}


@pytest.mark.parametrize("make, match", [
    (lambda d: d / "missing", "does not exist"),
    (lambda d: _touch(d / "traces.npz"), "cannot tell the goal"),
    (lambda d: (d / "empty").mkdir() or d / "empty", "holds no approach_ball_traces.npz"),
])
def test_find_traces_refuses_what_holds_no_goals_traces(tmp_path, make, match):
    with pytest.raises(ValueError, match=match):
        find_traces([make(tmp_path)])


def test_find_traces_refuses_two_files_for_one_goal(tmp_path):
    a = _touch(tmp_path / "a" / "approach_ball_traces.npz")
    b = _touch(tmp_path / "b" / "approach_ball_traces.npz")
    with pytest.raises(ValueError, match="two trace files for approach-ball"):
        find_traces([a, b])


def test_load_learned_skills_says_which_file_is_broken_and_what_to_do(tmp_path):
    models = tmp_path / "models"
    for goal in GOALS:
        (_touch(models / SKILL_FILES[goal])).write_bytes(b"not a zip file")
    with pytest.raises(RunDirError, match=r"skills: .*approach_ball\.npz.* is truncated or "
                       r"corrupt .*; run learn-skills again"):
        load_learned_skills(tmp_path)


def test_load_learned_skills_needs_both_skill_files(tmp_path):
    _touch(tmp_path / "models" / SKILL_FILES["approach-ball"])
    with pytest.raises(ValueError, match="holds no learned skills .* give a learn-skills run"):
        load_learned_skills(tmp_path)
