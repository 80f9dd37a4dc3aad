"""Stages trust only finished inputs: COMPLETE checked, truncated or corrupt files named.

A stage that reads another run's output (learn-skills the traces of explore, learn-strategy
the skills of learn-skills, the paper's stages their cached imitator) refuses an unfinished
run and a truncated or corrupt ``.npz``/``.json`` in one line naming the file, exit 2,
before any work; a corrupt cached imitator is discarded and trained again, with a warning.
"""

import json
import logging
import shutil

import numpy as np
import pytest

from sporadic.experiments.paper import PaperConfig, train_imitator
from sporadic.experiments.rundir import RunDir, RunDirError, load_checked


@pytest.fixture(scope="module")
def explore_run(tmp_path_factory):
    """A finished explore run of 3 traces (real physics, seconds of simulated time)."""
    from sporadic.experiments import registry

    registry.load_experiment_modules()
    out = tmp_path_factory.mktemp("explore") / "ball"
    cfg = registry.get("explore").config_cls(n_traces=3, progress=False)
    registry.run_experiment("explore", cfg, out, console=False)
    return out


@pytest.fixture
def ball(explore_run, sandbox):
    """A copy of the explore run inside the sandbox (the case may damage it)."""
    copy = sandbox.root / "ball"
    shutil.copytree(explore_run, copy)
    (copy / ".lock").unlink(missing_ok=True)
    return copy


TRACES = "models/approach_ball_traces.npz"


def _truncate(path, keep=0.5):
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * keep)])


def test_finished_traces_are_taken(ball):
    from sporadic.experiments.stages import LearnSkillsConfig

    assert LearnSkillsConfig(traces=(ball,)).traces == (ball,)


@pytest.mark.parametrize(
    ("damage", "needles"),
    [
        (lambda b: (b / "COMPLETE").unlink(), ["traces", "unfinished run", "COMPLETE"]),
        (lambda b: (b / "COMPLETE").write_text('{"completed'), ["unfinished run"]),
        (lambda b: _truncate(b / TRACES), ["traces", TRACES, "truncated or corrupt"]),
        (lambda b: _truncate(b / TRACES, 0.02), ["traces", TRACES, "truncated or corrupt"]),
        (lambda b: (b / TRACES).write_bytes(b"\x00" * 500), [TRACES, "truncated or corrupt"]),
        (lambda b: np.savez(b / TRACES, A=np.zeros(3)), [TRACES, "not a Traces file"]),
    ],
    ids=["no-COMPLETE", "corrupt-COMPLETE", "half-npz", "2%-npz", "zeros-npz", "wrong-npz"],
)
def test_learn_skills_refuses_an_unfinished_or_corrupt_input(main, sandbox, ball, one_line,
                                                             damage, needles):
    damage(ball)
    sandbox.freeze()
    code, err = main("learn-skills", "--out", sandbox.run, "--set", f"traces={ball}")
    assert code == 2
    one_line(err, *needles)
    assert not sandbox.run.exists() and sandbox.unchanged()


def test_a_traces_file_given_by_path_inside_an_unfinished_run_is_refused(main, sandbox, ball,
                                                                       one_line):
    (ball / "COMPLETE").unlink()
    sandbox.freeze()
    code, err = main("learn-skills", "--out", sandbox.run, "--set", f"traces={ball / TRACES}")
    assert code == 2
    one_line(err, "unfinished run", str(ball))
    assert sandbox.unchanged()


def _fake_skills_run(root):
    with RunDir(root, console=False) as run:
        for name in ("approach_ball.npz", "approach_charger.npz"):
            run.write_bytes(f"models/{name}", b"PK\x03\x04 not really a zip")
    return root


def test_learn_strategy_refuses_corrupt_skills(main, sandbox, one_line):
    skills = _fake_skills_run(sandbox.root / "skills")
    sandbox.freeze()
    code, err = main("learn-strategy", "--out", sandbox.run, "--set", f"skills={skills}")
    assert code == 2
    one_line(err, "skills", "models/approach_ball.npz", "truncated or corrupt",
             "learn-skills again")
    assert not sandbox.run.exists() and sandbox.unchanged()


def test_the_real_command_names_the_truncated_file(cli, sandbox, ball, one_line):
    _truncate(ball / TRACES)
    sandbox.freeze()
    proc = cli("learn-skills", "--out", sandbox.run, "--set", f"traces={ball}")
    assert proc.returncode == 2
    one_line(proc.stderr, TRACES, "truncated or corrupt")
    assert not sandbox.run.exists() and sandbox.unchanged()


def test_load_checked_names_a_corrupt_json_file(tmp_path):
    path = tmp_path / "imitator.json"
    path.write_text('{"fields": [')
    with pytest.raises(RunDirError, match=r"imitator\.json' is truncated or corrupt \(JSONDecode"):
        load_checked(lambda p: json.loads(p.read_text()), path, "cache", "delete it")


def test_a_corrupt_cached_imitator_is_discarded_and_trained_again(tmp_path, caplog):
    cfg = PaperConfig(approach_ball_traces=60, life_seconds=60)
    first = train_imitator(cfg, cache_dir=tmp_path)
    cache = first.path
    assert cache.parent == tmp_path and (cache / "imitator.json").is_file()
    _truncate(cache / "votes_approach_goal.npz")
    log = logging.getLogger("test.imitator.cache")
    with caplog.at_level(logging.WARNING, logger=log.name):
        again = train_imitator(cfg, cache_dir=tmp_path, log=log)
    warned = [r for r in caplog.records if r.levelno == logging.WARNING]
    assert len(warned) == 1 and "unreadable" in warned[0].getMessage()
    assert str(cache) in warned[0].getMessage()
    # trained again, the same imitator (training is seeded), and the cache whole again
    same = ("regions", "runs", "runs_per_skill", "calibration_steps", "change_range")
    assert {k: again.stats[k] for k in same} == {k: first.stats[k] for k in same}
    reloaded = train_imitator(cfg, cache_dir=tmp_path)
    assert reloaded.stats == again.stats
    assert sorted(p.name for p in tmp_path.iterdir()) == [cache.name]  # no temporary left
