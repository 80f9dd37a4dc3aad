from dataclasses import replace

import numpy as np
import pytest

from sporadic.skills import LearnedSkill
from sporadic.skills.base import Skill
from sporadic.skills.demonstrators import ScriptedDemonstrator
from sporadic.skills.errors import ERROR_FUNCTIONS, approach_ball_error
from sporadic.skills.explore import (
    APPROACH_BALL_EXPLORATION,
    ExplorationConfig,
    ball_grippable,
    execute,
    explore,
    learn_approach_ball,
    place_ball_in_view,
)
from sporadic.skills.handcrafted import IDLE, ApproachBall
from sporadic.skills.votes import fit_skill_votes
from sporadic.world import ACTUATOR_NAMES, CONTROL_DT, World
from sporadic.world.perception import OBS_ALL_FIELDS


@pytest.fixture(scope="module")
def world():
    return World()


@pytest.fixture(scope="module")
def learned(world):
    return learn_approach_ball(world, 500, rng=3)


def _situations(world, n, seed):
    out = []
    for k in range(n):
        place_ball_in_view(world, np.random.default_rng(seed + k))
        out.append((world.robot_pose(0), world.ball_position(0)[:2]))
    return out


def test_exploration_is_seeded_and_records_held_actions(world):
    a = explore(world, 25, rng=11)
    b = explore(world, 25, rng=11)
    assert a == b
    assert a.act_names == ACTUATOR_NAMES and a.obs_names == OBS_ALL_FIELDS
    assert a.action_kind == "delta" and a.n_traces == 25
    lo = np.array(APPROACH_BALL_EXPLORATION.command_low)
    hi = np.array(APPROACH_BALL_EXPLORATION.command_high)
    cmd = a.commands()  # I_0 + A: the command held during each trace
    assert np.all(cmd >= lo - 1e-12) and np.all(cmd <= hi + 1e-12)
    _, O0 = a.starts()
    assert np.all(O0[:, OBS_ALL_FIELDS.index("ball_in_view")] == 1.0)
    assert np.all(a.lengths >= 2)
    c = explore(world, 25, rng=12)
    assert not np.array_equal(a.A, c.A)


def test_exploration_config_errors(world):
    with pytest.raises(ValueError, match="low <= high"):
        explore(world, 3, config=ExplorationConfig(command_low=(1, 0, 0, 0),
                                                   command_high=(0, 0, 0, 0)))
    with pytest.raises(ValueError, match="config.start"):
        explore(world, 3, config=ExplorationConfig(start="moon"))
    with pytest.raises(ValueError, match="n_traces"):
        explore(world, 0)


def test_learned_approach_ball_brings_the_ball_into_the_gripper(world, learned):
    L = learned.learner
    assert isinstance(learned.skill, Skill)  # the protocol of skills/base.py
    assert L.situation_columns_ == ("v", "omega", "x_b", "y_b", "w_b")
    assert L.n_traces_kept_ < L.n_traces_in_ == 500
    assert 1 <= L.n_components_ <= 5 and L.explained_variance_ >= 0.95
    ok = 0
    for pose, ball in _situations(world, 6, 500):
        world.reset(seed=0, robot_poses=[pose], ball_positions=[ball])
        ok += execute(world, learned.skill, max_time=30.0, success=ball_grippable).success
    assert ok >= 5


def test_learned_skill_from_file_drives_the_same_trajectory(world, learned, tmp_path):
    p = tmp_path / "approach_ball.npz"
    learned.skill.save(p)
    back = LearnedSkill.load(p, error=approach_ball_error)
    (pose, ball), = _situations(world, 1, 900)
    runs = []
    for sk in (learned.skill, back):
        world.reset(seed=0, robot_poses=[pose], ball_positions=[ball])
        runs.append(execute(world, sk, max_time=10.0, stop_on_done=False))
    np.testing.assert_array_equal(runs[0].observations, runs[1].observations)


def test_execute_runs_the_handcrafted_skill_to_success(world):
    (pose, ball), = _situations(world, 1, 77)
    world.reset(seed=0, robot_poses=[pose], ball_positions=[ball])
    ex = execute(world, ApproachBall(), max_time=30.0, success=ball_grippable)
    assert ex.success and ex.reason == "success"
    assert ex.errors[-1] < ex.errors[0]
    assert ex.observations.shape == (round(ex.time / CONTROL_DT) + 1, 10)


def _demo(world, seed, max_steps=900):
    place_ball_in_view(world, np.random.default_rng(seed))
    demo = ScriptedDemonstrator()
    obs = world.perceive(0)
    demo.reset(obs)
    Os, labels = [obs.full_vector()], []
    for _ in range(max_steps):
        cmd = demo.act(obs, world.actuator_values(0))
        labels.append(demo.current_skill)
        world.step(cmd[None])
        obs = world.perceive(0)
        Os.append(obs.full_vector())
        if demo.finished:
            break
    return np.array(Os), np.array(labels)


def _top1(world, n_train, n_test):
    names = ("approach_ball", "lift_ball", "approach_goal")
    train = [_demo(world, 100 + s) for s in range(n_train)]
    test = [_demo(world, 200 + s) for s in range(n_test)]
    scale = np.concatenate([o[:, :6] for o, _ in train]).std(axis=0)
    models = [fit_skill_votes([o for o, _ in train], ERROR_FUNCTIONS[b],
                              active=[lab == b for _, lab in train], context_scale=scale)
              for b in names]
    hit = tot = 0
    for o, lab in test:
        V = np.column_stack([m.vote_episode(ERROR_FUNCTIONS[b](o), o)
                             for m, b in zip(models, names, strict=True)])
        moving = (np.linalg.norm(np.diff(o[:, :6], axis=0), axis=1) > 1e-6) & (lab != IDLE)
        for t in np.flatnonzero(moving):
            tot += 1
            hit += names[int(np.argmax(V[t]))] == lab[t]
    return hit / tot


def test_votes_pick_the_active_demonstrator_skill_on_most_steps(world):
    assert _top1(world, 10, 4) > 0.8


@pytest.mark.slow
def test_learned_approach_ball_large(world):
    res = learn_approach_ball(world, 2000, rng=0)
    ok = 0
    sits = _situations(world, 40, 5000)
    for pose, ball in sits:
        world.reset(seed=0, robot_poses=[pose], ball_positions=[ball])
        ok += execute(world, res.skill, max_time=30.0, success=ball_grippable).success
    assert ok / len(sits) >= 0.9


@pytest.mark.slow
def test_votes_top1_large(world):
    assert _top1(world, 20, 10) >= 0.85


def _crosses(p, q, c, half, k=400):
    t = np.linspace(0.0, 1.0, k)[:, None]
    pts = p[None, :] + t * (q - p)[None, :]
    return bool(np.any(np.all(np.abs(pts - c) < half, axis=1)))


def test_starts_near_the_platform_lie_in_the_gap_and_behind_it_when_asked(world):
    from sporadic.skills.explore import place_near_platform

    rng = np.random.default_rng(4)
    c = np.asarray(world.platform_center, dtype=float)
    charger = np.asarray(world.charger_center, dtype=float)
    half = 0.5 * world.config.platform_size
    behind = 0
    for k in range(30):
        kw = {"behind_from": charger} if k % 2 else {}
        place_near_platform(world, rng, gap=(0.45, 0.9), **kw)
        xy = world.robot_pose(0)[:2]
        assert 0.45 - 1e-9 <= world.arena.platform_gap(xy) <= 0.9 + 1e-9
        if kw:
            assert _crosses(xy, charger, c, half)  # the platform is in the way
        behind += _crosses(xy, charger, c, half)
    assert behind < 30  # without behind_from, places all round the platform
    with pytest.raises(ValueError, match="gap"):
        place_near_platform(world, rng, gap=(1.0, 0.5))


def test_charger_exploration_starts_near_the_platform_in_its_share_of_episodes(world):
    from sporadic.skills.explore import APPROACH_CHARGER_EXPLORATION

    cfg = replace(APPROACH_CHARGER_EXPLORATION, actions_per_episode=1)
    tr = explore(world, 60, config=cfg, rng=2)
    _, O0 = tr.starts()
    d_z = O0[:, OBS_ALL_FIELDS.index("d_z")]
    # d_z <= 0.5 * sqrt(2) + 1.5 for every start near the platform; few random ones
    share = float(np.mean(d_z < 0.5 * np.sqrt(2.0) + 1.5))
    assert 0.15 <= share <= 0.5
    with pytest.raises(ValueError, match="near_platform"):
        explore(world, 3, config=replace(cfg, near_platform=1.5))


def test_reach_charger_checks_its_arguments(world):
    from sporadic.skills.explore import reach_charger

    with pytest.raises(ValueError, match="n must"):
        reach_charger(world, ApproachBall(), 0)
    with pytest.raises(ValueError, match="starts"):
        reach_charger(world, ApproachBall(), 1, starts="moon")
