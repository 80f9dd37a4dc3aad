"""Smoke tests of the pipeline-stage commands: `sporadic explore`, `learn-skills`,
`learn-strategy` (and the other registered stages) run in subprocesses on tiny budgets,
chained by run directories as a user would; then what they wrote is checked with the
library's own loaders."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from sporadic.experiments.stages import GOALS, SKILL_FILES

ENV = {
    "MPLBACKEND": "Agg",
    "OPENBLAS_NUM_THREADS": "1",
    "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"),
}


def _sporadic():
    script = Path(sys.executable).parent / "sporadic"
    return [str(script)] if script.exists() else [sys.executable, "-m", "sporadic.cli"]


def run_cli(*args, timeout=300):
    return subprocess.run(
        [*_sporadic(), *map(str, args)],
        capture_output=True, text=True, timeout=timeout, env={**os.environ, **ENV},
    )


def run_stage(name, out, *sets):
    args = [name, "--out", out]
    for s in sets:
        args += ["--set", s]
    proc = run_cli(*args)
    assert proc.returncode == 0, proc.stderr[-3000:]
    lines = proc.stdout.splitlines()  # a short summary ending with where things are
    assert len(lines) <= 25 and lines[0].startswith(f"sporadic {name}: done"), proc.stdout
    assert f"metrics: {Path(out) / 'metrics.json'}  (--json prints them)" in lines
    return proc


def check_run(out, figures=()):
    """A complete run directory whose report shows every figure and lists its models."""
    out = Path(out)
    assert (out / "COMPLETE").is_file()
    config = json.loads((out / "config.json").read_text())
    metrics = json.loads((out / "metrics.json").read_text())
    report = (out / "report.html").read_text()
    for name in figures:
        assert (out / "figures" / f"{name}.png").stat().st_size > 1000, name
        assert f'src="figures/{name}.png"' in report, name
    for row in metrics.get("models", []):
        assert (out / row["file"]).exists(), row
        assert row["file"] in report
    return config, metrics, report


# ----------------------------------------------------------------------------- the chain

BALL_TRACES, CHARGER_TRACES = 40, 100


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("stages")
    out = {k: root / k for k in ("ball", "charger", "skills", "strategy")}
    run_stage("explore", out["ball"], f"n_traces={BALL_TRACES}", "seed=3")
    run_stage("explore", out["charger"], f"n_traces={CHARGER_TRACES}", "seed=3",
              "goal=approach-charger")
    run_stage("learn-skills", out["skills"], f"traces={out['ball']},{out['charger']}",
              "seed=3", "eval_situations=1")
    run_stage("learn-strategy", out["strategy"], f"skills={out['skills']}", "seed=3",
              "life_seconds=90", "skill_timeout=30", "eval_episodes=1", "eval_time_limit=20",
              "drive_trace_seconds=30", "drive_trace_battery=0.25")
    return out


def test_explore_saves_the_seeded_traces_a_figure_and_metrics(runs):
    from sporadic.skills import Traces
    from sporadic.skills.explore import APPROACH_BALL_EXPLORATION, explore
    from sporadic.world import World

    config, m, report = check_run(runs["ball"], ["approach_ball_traces"])
    assert config == {"seed": 3, "goal": "approach-ball", "n_traces": BALL_TRACES,
                      "progress": True}
    traces = Traces.load(runs["ball"] / "models" / "approach_ball_traces.npz")
    # the same traces as the skills layer's explore() with the run's seed
    assert traces == explore(World(), BALL_TRACES, config=APPROACH_BALL_EXPLORATION, rng=3)
    assert (m["goal"], m["n_traces"], m["n_steps"]) == (
        "approach-ball", BALL_TRACES, int(traces.lengths.sum()))
    assert m["simulated_seconds"] == pytest.approx(0.1 * (traces.lengths - 1).sum())
    assert 0.0 < m["improving_fraction"] < 1.0
    assert 0.0 <= m["error_lowest_mean"] <= m["error_start_mean"] <= 2.0
    charger = Traces.load(runs["charger"] / "models" / "approach_charger_traces.npz")
    assert charger.n_traces == CHARGER_TRACES
    check_run(runs["charger"], ["approach_charger_traces"])


def test_learn_skills_learns_from_the_explore_runs_and_saves_loadable_skills(runs):
    from sporadic.skills import LearnedSkill
    from sporadic.skills.errors import approach_ball_error, approach_charger_way_error

    figures = [f"fig2_{s}_{a}" for s in ("approach_ball", "approach_charger")
               for a in ("v", "omega")] + ["approach_ball_degrees", "approach_charger_degrees"]
    config, m, report = check_run(runs["skills"], figures)
    assert config["traces"] == [str(runs["ball"]), str(runs["charger"])]
    for goal, error, n in (("approach-ball", approach_ball_error, BALL_TRACES),
                           ("approach-charger", approach_charger_way_error, CHARGER_TRACES)):
        name = goal.replace("-", "_")
        skill = LearnedSkill.load(runs["skills"] / "models" / SKILL_FILES[goal], error=error)
        assert skill.name == name
        assert m[f"{name}_traces_in"] == n
        assert m[f"{name}_traces_source"].startswith(str(runs[goal.split("-")[1]]))
        assert 2 <= m[f"{name}_clusters"] <= m[f"{name}_traces_kept"] <= n
        assert m[f"{name}_degrees"] == list(skill.degrees)
        assert m[f"{name}_pca_dims"] == skill.components.shape[0]
        assert 0.0 < m[f"{name}_pca_variance"] <= 1.0 + 1e-12
        assert m[f"{name}_success_rate"] in (0.0, 1.0)  # one check situation
        assert f"models/{SKILL_FILES[goal]}" in report
    # nothing was explored here: the traces came from the explore runs
    assert not list((runs["skills"] / "models").glob("*_traces.npz"))


def test_learn_strategy_saves_a_strategy_that_a_new_agent_can_continue(runs):
    from sporadic.experiments.stages import load_learned_skills
    from sporadic.strategy import Agent, imitator_skills, load_strategy
    from sporadic.world import World

    config, m, report = check_run(
        runs["strategy"], ["strategy_regions", "strategy_rewards", "drive_trace"])
    assert config["skills"] == str(runs["skills"]) and config["life_seconds"] == 90.0
    layer = load_strategy(runs["strategy"] / "models" / "strategy")
    assert layer.abstraction.n_regions_ == m["regions"] >= 1
    learned = load_learned_skills(runs["strategy"])
    agent = Agent(World(), imitator_skills(learned["approach-ball"],
                                           learned["approach-charger"]), layer=layer)
    assert agent.choose(explore=False)[0] in range(3)
    log = np.load(runs["strategy"] / "models" / "learning_log.npz")
    assert log["t"].shape == (m["runs"],) and log["rewards"].shape == (m["runs"], 2)
    assert m["runs_approach_ball"] + m["runs_push_ball"] + m["runs_approach_charger"] == m["runs"]
    assert m["life_sim_s"] >= 90.0 and m["life_sim_s"] == pytest.approx(log["t"][-1])
    assert m["reward_task"] == pytest.approx(log["rewards"][:, 0].sum())
    assert m["episodes"] >= 1 and 0.0 <= m["episode_success_rate"] <= 1.0
    assert m["eval_edge_rate"] in (0.0, 1.0)
    assert 0.0 <= m["drive_trace_min_battery"] <= 1.0
    total = sum(v for k, v in m.items() if k.startswith("drive_trace_seconds_"))
    assert total >= 30.0
    assert m["skills_source"] == str(runs["skills"])
    assert m["reflexes"] is True and config["reflexes"] is True  # the default
    assert "The trained imitator living with both drives" in report  # the caption


def test_learn_skills_exploring_itself_gives_the_skills_layer_learners_skills(tmp_path):
    from sporadic.experiments.registry import run_experiment
    from sporadic.experiments.stages import LearnSkillsConfig, load_learned_skills
    from sporadic.skills import Traces
    from sporadic.skills.explore import learn_approach_ball, learn_approach_charger

    cfg = LearnSkillsConfig(seed=7, approach_ball_traces=50, approach_charger_traces=100,
                            eval_situations=0, progress=False)
    m = run_experiment("learn-skills", cfg, tmp_path / "skills", console=False)
    skills = load_learned_skills(tmp_path / "skills")
    # learn_approach_ball(rng=seed) and learn_approach_charger(rng=seed + 1)
    for goal, ref in (("approach-ball", learn_approach_ball(None, 50, rng=7)),
                      ("approach-charger", learn_approach_charger(None, 100, rng=8))):
        name = goal.replace("-", "_")
        traces = Traces.load(tmp_path / "skills" / "models" / f"{name}_traces.npz")
        assert traces == ref.traces
        assert m[f"{name}_traces_source"] == "explored"
        assert m[f"{name}_traces_kept"] == ref.learner.n_traces_kept_
        skill = skills[goal]
        assert skill.degrees == ref.skill.degrees
        assert (skill.goal_error, skill.patience) == (ref.skill.goal_error, ref.skill.patience)
        for c, c_ref in zip(skill.coefs, ref.skill.coefs, strict=True):
            np.testing.assert_array_equal(c, c_ref)


# ----------------------------------------------------------------------------- errors


def test_bad_set_is_one_line_naming_the_field_and_exit_code_2(tmp_path):
    proc = run_cli("explore", "--out", tmp_path / "x", "--set", "goal=approach-goal")
    assert proc.returncode == 2, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert "goal" in lines[0] and "approach-goal" in lines[0] and "approach-ball" in lines[0]
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["explore", "--set", "n_traces=0"], ["n_traces", ">= 1", "0"]),
        (["explore", "--set", "n_trace=5"], ["n_trace", "did you mean 'n_traces'"]),
        (["learn-skills", "--set", "traces=/no/such/run"], ["traces", "/no/such/run",
                                                           "does not exist"]),
        (["learn-skills", "--set", "approach_ball_traces=-3"], ["approach_ball_traces"]),
        (["learn-strategy", "--set", "skills=/no/such/run"], ["skills", "does not exist"]),
        (["learn-strategy", "--set", "life_seconds=0"], ["life_seconds", "> 0"]),
        (["learn-strategy", "--set", "battery_range=0.5,0.2"], ["battery_range"]),
        (["learn-strategy", "--set", "handcrafted_skills=true", "--set", "skills=."],
         ["handcrafted_skills", "skills"]),
    ],
)
def test_bad_stage_configs_give_one_line_and_exit_code_2(tmp_path, capsys, args, needles):
    from sporadic.cli import main

    assert main([*args[:1], "--out", str(tmp_path / "run"), *args[1:]]) == 2
    lines = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(lines) == 1, lines
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    assert not (tmp_path / "run").exists()


def test_skills_and_traces_paths_must_hold_what_the_stage_needs(tmp_path, capsys):
    from sporadic.cli import main

    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["learn-strategy", "--out", str(tmp_path / "a"), "--set", f"skills={empty}"]) == 2
    assert "holds no learned skills" in capsys.readouterr().err
    assert main(["learn-skills", "--out", str(tmp_path / "b"), "--set", f"traces={empty}"]) == 2
    assert "holds no approach_ball_traces.npz" in capsys.readouterr().err
    odd = tmp_path / "odd.npz"
    odd.write_bytes(b"")
    assert main(["learn-skills", "--out", str(tmp_path / "c"), "--set", f"traces={odd}"]) == 2
    assert "cannot tell the goal" in capsys.readouterr().err


def test_stage_help_lists_the_options_and_show_config_the_fields(capsys):
    from sporadic.cli import main

    for name, field in (("explore", "n_traces"), ("learn-skills", "traces"),
                        ("learn-strategy", "life_seconds")):
        assert main([name, "--help"]) == 0
        out = capsys.readouterr().out
        assert "--set" in out and "--show-config" in out and "--out" in out
        assert main([name, "--show-config"]) == 0
        assert f"  {field} = " in capsys.readouterr().out
    assert set(GOALS) == {"approach-ball", "approach-charger"}


# ----------------------------------------------------------------------------- other stages

TINY_PAPER = ["approach_ball_traces=60", "life_seconds=40", "runs_per_episode=2",
              "skill_timeout=15", "max_steps=80", "noise_draws=2"]
OTHER_STAGES = {
    "demo": ([], []),  # SHARED: the suite's one demo run is in tests/report
    "observe": (TINY_PAPER, []),
    "recognize": (TINY_PAPER, ["fig5"]),
    # the imitator needs some life to calibrate its votes; about a minute
    "guided": (["approach_ball_traces=150", "life_seconds=150", "budget=60",
                "tries_per_batch=3", "practice_time=10", "n_test=1", "test_time=20",
                "skill_checks=1"], []),
    "society": (["n_robots=3", "n_balls=2", "approach_ball_traces=100", "life_seconds=60",
                 "own_time=20", "horizon=20", "test_every=10", "checkpoint_every=10"],
                ["diffusion"]),
}
HEAVY = {"guided", "society"}
SHARED = {"demo"}
"""Smoke-tested on the default suite's one demo run (tests/report/test_demo_report.py)."""
ISSUE_STAGES = {"explore", "learn-skills", "learn-strategy", "observe", "recognize", "guided",
                "demo", "society"}


@pytest.fixture(scope="module")
def registered():
    proc = run_cli("experiments")
    assert proc.returncode == 0, proc.stderr
    return {line.split(":", 1)[0] for line in proc.stdout.splitlines() if ":" in line}


def test_every_registered_stage_has_a_smoke_test_and_none_was_dropped(registered):
    mine = {"explore", "learn-skills", "learn-strategy"}
    assert registered - mine <= set(OTHER_STAGES), "give the new stage a tiny budget here"
    assert ISSUE_STAGES == mine | set(OTHER_STAGES)
    # a stage dropped from the registry fails here (its smoke test below fails too)
    assert not ISSUE_STAGES - registered, f"not registered: {sorted(ISSUE_STAGES - registered)}"


@pytest.mark.parametrize(
    "name",
    [pytest.param(n, marks=pytest.mark.slow) if n in HEAVY else n
     for n in sorted(set(OTHER_STAGES) - SHARED)],
)
def test_other_registered_stage_runs_on_a_tiny_budget(tmp_path, registered, name):
    assert name in registered, f"{name} is not registered (is its module in EXPERIMENT_MODULES?)"
    sets, figures = OTHER_STAGES[name]
    out = tmp_path / name
    run_stage(name, out, *sets)
    config, metrics, report = check_run(out, figures)
    assert metrics and config["seed"] == 0
    for png in (out / "figures").glob("*.png"):
        assert f"figures/{png.name}" in report
    for video in (out / "video").glob("*.mp4"):
        assert video.stat().st_size > 1000 and f"video/{video.name}" in report


@pytest.mark.slow
def test_learn_strategy_learns_its_skills_on_the_spot(tmp_path):
    out = tmp_path / "strategy"
    run_stage("learn-strategy", out, "approach_ball_traces=300", "approach_charger_traces=300",
              "life_seconds=300", "eval_episodes=3", "drive_trace_seconds=120",
              "reflexes=false")
    config, m, report = check_run(out, ["strategy_regions", "strategy_rewards", "drive_trace",
                                        "fig2_approach_ball_omega"])
    assert m["skills_source"] == "learned here"
    assert m["reflexes"] is False  # the bare skills, as asked
    assert m["approach_ball_traces_kept"] >= 2 and len(m["approach_charger_degrees"]) == 4
    for goal in GOALS:
        assert (out / "models" / SKILL_FILES[goal]).is_file()


@pytest.mark.slow
def test_sweep_of_explore_runs_both_goals(tmp_path):
    out = tmp_path / "sweep"
    proc = run_cli("sweep", "explore", "--seeds", "2", "--backend", "serial", "--no-progress",
                   "--out", out, "--set", "n_traces=20", "--set", "progress=false")
    assert proc.returncode == 0, proc.stderr
    assert "4 trials" in proc.stdout
    goals = sorted(json.loads(p.read_text())["metrics"]["goal"]
                   for p in (out / "trials").glob("*.json"))
    assert goals == ["approach-ball"] * 2 + ["approach-charger"] * 2
