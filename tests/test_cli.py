"""CLI smoke tests: `sporadic` run in a subprocess on a small test-only experiment.

The experiment below (a Monte Carlo estimate of pi) is registered when this module is
imported. The subprocesses import it as the top-level module ``test_cli`` through the
``SPORADIC_EXPERIMENTS`` environment variable, with this directory on ``PYTHONPATH``.
"""

import json
import math
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from sporadic.experiments import registry

TESTS_DIR = Path(__file__).resolve().parent


@dataclass(frozen=True)
class PiConfig:
    seed: int = 0
    """Seed of the sample generator."""
    samples: int = 2000
    """Points drawn uniformly in the unit square."""
    figure: bool = True
    """Save a scatter plot of the points."""
    fail: bool = False
    """Raise instead of estimating (to test failure handling)."""


def pi_estimate(seed, samples):
    xy = np.random.default_rng(seed).random((samples, 2))
    return 4.0 * float(((xy**2).sum(axis=1) <= 1.0).mean()), xy


def estimate_pi(config, run):
    """Estimate pi from the fraction of random points inside the quarter circle."""
    if config.fail:
        raise RuntimeError("asked to fail")
    value, xy = pi_estimate(config.seed, config.samples)
    if config.figure:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(3, 3))
        inside = (xy**2).sum(axis=1) <= 1.0
        ax.scatter(*xy[inside].T, s=1, c="tab:blue")
        ax.scatter(*xy[~inside].T, s=1, c="tab:orange")
        run.save_figure(fig, "samples", caption=f"{config.samples} points; pi ~ {value:.4f}")
        plt.close(fig)
    run.logger.info("pi estimate %.5f", value)
    inside = (xy**2).sum(axis=1) <= 1.0
    running = [{"samples": n, "pi_hat": 4.0 * float(inside[:n].mean())}
               for n in np.linspace(config.samples / 4, config.samples, 4).astype(int).tolist()]
    return {"pi_hat": value, "abs_error": abs(value - math.pi), "samples": config.samples,
            "close": abs(value - math.pi) < 0.05, "running": running}


registry.register(
    "pi-estimate",
    estimate_pi,
    config=PiConfig,
    conditions={"small": {"samples": 200}, "large": {"samples": 20000, "figure": False}},
)


def _sporadic():
    script = Path(sys.executable).parent / "sporadic"
    return [str(script)] if script.exists() else [sys.executable, "-m", "sporadic.cli"]


def run_cli(*args, cwd=None):
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join(filter(None, [str(TESTS_DIR), os.environ.get("PYTHONPATH")])),
        registry.ENV_VAR: "test_cli",
        "MPLBACKEND": "Agg",
        "OPENBLAS_NUM_THREADS": "1",
    }
    return subprocess.run(
        [*_sporadic(), *map(str, args)],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
        cwd=cwd,
    )


def _one_error_line(proc, *needles):
    assert proc.returncode == 2, (proc.returncode, proc.stdout, proc.stderr)
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    return lines[0]


# ----------------------------------------------------------------------------- subprocess


def test_the_command_line_starts_without_the_heavy_numerics():
    # `sporadic --help`, a config error or a sweep's worker start-up import the CLI and
    # every registered experiment; scikit-learn and scipy.stats (about 2 s of CPU between
    # them, most of the start-up before) load only where a skill is fitted or a test run
    probe = ("import sys, sporadic.cli; print(' '.join(m for m in ('sklearn', 'scipy.stats', "
             "'torch', 'ray', 'matplotlib') if m in sys.modules))")
    proc = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                          timeout=120, env={**os.environ, "OPENBLAS_NUM_THREADS": "1"})
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == [], proc.stdout


def test_help_lists_the_commands_and_each_command_explains_its_options():
    top = run_cli("--help")
    assert top.returncode == 0, top.stderr
    for name in ("report", "sweep", "experiments", "pi-estimate"):
        assert name in top.stdout
    sweep = run_cli("sweep", "--help")
    assert sweep.returncode == 0
    for option in ("--backend", "--address", "--seeds", "--workers", "--out", "--set", "--config"):
        assert option in sweep.stdout
    assert "local | ray | serial" in sweep.stdout
    report = run_cli("report", "--help")
    assert report.returncode == 0 and "RUN_DIR" in report.stdout
    exp = run_cli("pi-estimate", "--help")
    assert exp.returncode == 0
    assert "Estimate pi from the fraction" in exp.stdout
    assert "--show-config" in exp.stdout and "--set" in exp.stdout


def test_experiment_command_writes_a_complete_run_with_report(tmp_path):
    out = tmp_path / "pi"
    proc = run_cli("pi-estimate", "--out", out, "--set", "samples=500", "--set", "seed=4")
    assert proc.returncode == 0, proc.stderr
    config = json.loads((out / "config.json").read_text())
    assert config == {"seed": 4, "samples": 500, "figure": True, "fail": False}
    assert "samples = 500" in (out / "config.toml").read_text()
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["pi_hat"] == pi_estimate(4, 500)[0]
    # the terminal gets a short summary with the key numbers and where the report is
    lines = proc.stdout.splitlines()
    assert len(lines) <= 25 and lines[0].startswith("sporadic pi-estimate: done in")
    assert f"report:  {out / 'report.html'}" in lines
    assert any("pi_hat" in ln and f"{metrics['pi_hat']:.4g}" in ln for ln in lines)
    assert (out / "COMPLETE").exists()
    assert "pi estimate" in (out / "run.log").read_text()
    report = (out / "report.html").read_text()
    assert 'src="figures/samples.png"' in report and "500 points" in report

    scripted = run_cli("pi-estimate", "--out", tmp_path / "pi2", "--set", "samples=500",
                       "--set", "seed=4", "--json", "--no-report")
    assert scripted.returncode == 0, scripted.stderr
    assert json.loads(scripted.stdout) == metrics  # --json: the metrics, nothing else

    again = run_cli("report", out, "--title", "Pi by darts")
    assert again.returncode == 0, again.stderr
    assert again.stdout.strip() == str(out / "report.html")
    assert "<title>Pi by darts</title>" in (out / "report.html").read_text()


def test_sweep_command_runs_seeds_by_conditions_and_resumes(tmp_path):
    out = tmp_path / "sweep"
    args = ("sweep", "pi-estimate", "--seeds", "3", "--workers", "2", "--out", out)
    proc = run_cli(*args, "--no-progress")
    assert proc.returncode == 0, proc.stderr
    assert "6 trials" in proc.stdout and "(6 run, 0 already finished)" in proc.stdout
    records = [json.loads(p.read_text()) for p in sorted((out / "trials").glob("*.json"))]
    assert len(records) == 6
    for rec in records:
        samples = {"small": 200, "large": 20000}[rec["trial"]["condition"]]
        assert rec["metrics"]["pi_hat"] == pi_estimate(rec["trial"]["seed"], samples)[0]
        assert (out / "runs" / rec["trial"]["id"] / "COMPLETE").exists()
    summary = json.loads((out / "metrics.json").read_text())["summary"]
    large = next(r for r in summary if r["condition"] == "large" and r["metric"] == "pi_hat")
    assert large["n"] == 3 and abs(large["mean"] - math.pi) < 0.05
    assert (out / "summary.csv").read_text().startswith("condition,metric,n,mean")
    page = (out / "report.html").read_text()
    assert "summary.csv" in page and "<h1>Sweep of pi-estimate</h1>" in page
    assert 'id=per-condition' in page and 'data-key="running"' in page  # the curve's figure
    for rec in records:  # each trial linked to its own report, which exists
        assert f'href="runs/{rec["trial"]["id"]}/report.html"' in page
        assert (out / "runs" / rec["trial"]["id"] / "report.html").is_file()
    assert (out / "COMPLETE").exists()
    lines = proc.stdout.splitlines()
    assert len(lines) <= 25 and f"report:  {out / 'report.html'}" in lines
    row = next(line.split() for line in lines if line.split()[:1] == ["pi_hat"])
    small = next(r for r in summary if r["condition"] == "small" and r["metric"] == "pi_hat")
    assert row[1:3] == [f"{small['mean']:.4g}", f"[{small['ci_low']:.4g},"]  # t, as summary.csv

    rebuilt = run_cli("report", out)
    assert rebuilt.returncode == 0 and rebuilt.stdout.strip() == str(out / "report.html")

    resumed = run_cli(*args, "--backend", "serial")
    assert resumed.returncode == 0, resumed.stderr
    assert "(0 run, 6 already finished)" in resumed.stdout


def test_bad_config_value_is_one_line_and_exit_code_2(tmp_path):
    _one_error_line(
        run_cli("pi-estimate", "--out", tmp_path / "x", "--set", "samples=lots"),
        "--set samples=lots",
        "samples expects an int, got 'lots'",
    )
    assert not (tmp_path / "x").exists()  # nothing is started on a bad config


def test_unknown_option_and_command_are_one_line_and_exit_code_2():
    _one_error_line(run_cli("sweep", "pi-estimate", "--wrokers", "2"), "No such option")
    _one_error_line(run_cli("pi-estimat"), "No such command")


def test_failing_experiment_exits_1_and_leaves_the_run_incomplete(tmp_path):
    out = tmp_path / "fail"
    proc = run_cli("pi-estimate", "--out", out, "--set", "fail=true", "--no-report")
    assert proc.returncode == 1
    assert "RuntimeError: asked to fail" in proc.stderr
    assert (out / "config.json").exists() and not (out / "COMPLETE").exists()


# ----------------------------------------------------------------------------- in process


@pytest.fixture
def cli_main():
    from sporadic.cli import main

    return main


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["sweep", "pi-estimate", "--seeds", "x"], ["--seeds", "got 'x'"]),
        (["sweep", "pi-estimate", "--seeds", "5-2"], ["--seeds"]),
        (["sweep", "pi-estimate", "--seeds", "1,1"], ["repeated"]),
        (["sweep", "pi-estimate", "--backend", "spark"], ["--backend", "local, ray, serial"]),
        (["sweep", "pi-estimate", "--address", "auto"], ["--address needs --backend ray"]),
        (["sweep", "pi-estimate", "--workers", "0"], ["--workers"]),
        (["sweep", "pi-estimate", "--conditions", "huge"], ["small, large", "'huge'"]),
        (["sweep", "pi-estmate"], ["did you mean 'pi-estimate'"]),
        (["sweep"], ["Missing argument 'NAME'"]),
        (["sweep", "pi-estimate", "--set", "sample=3"], ["did you mean 'samples'"]),
        (["sweep", "pi-estimate", "--set", "samples"], ["expected KEY=VALUE"]),
        (["sweep", "pi-estimate", "--config", "/nonexistent.toml"], ["does not exist"]),
        (["report", "/nonexistent/run"], ["RUN_DIR", "does not exist"]),
        (["experiments", "nothing-here"], ["unknown experiment 'nothing-here'"]),
    ],
)
def test_bad_arguments_give_one_line_and_exit_code_2(cli_main, capsys, args, needles):
    assert cli_main(args) == 2
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])


def test_bad_toml_file_names_the_file_and_field(cli_main, capsys, tmp_path):
    path = tmp_path / "pi.toml"
    path.write_text('samples = "many"\n')
    assert cli_main(["sweep", "pi-estimate", "--config", str(path), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert str(path) in err and "samples expects an int, got 'many'" in err


def test_failed_sweep_trials_exit_1_with_the_reason(cli_main, capsys, tmp_path):
    args = ["sweep", "pi-estimate", "--seeds", "2", "--backend", "serial", "--no-progress"]
    code = cli_main([*args, "--set", "fail=true", "--out", str(tmp_path / "s")])
    assert code == 1
    err = capsys.readouterr().err
    assert "sweep failed: 4 of 4 trials failed" in err and "asked to fail" in err


def test_experiments_lists_and_describes(cli_main, capsys):
    assert cli_main(["experiments"]) == 0
    assert "pi-estimate: Estimate pi" in capsys.readouterr().out
    assert cli_main(["experiments", "pi-estimate"]) == 0
    out = capsys.readouterr().out
    assert "samples = 2000  [an int]" in out
    assert "Points drawn uniformly in the unit square." in out
    assert "large: samples=20000, figure=False" in out


def test_parse_seeds():
    from sporadic.cli import parse_seeds

    assert parse_seeds("4") == [0, 1, 2, 3]
    assert parse_seeds("3-5") == [3, 4, 5]
    assert parse_seeds("3:3") == [3]
    assert parse_seeds("9,2") == [9, 2]
    for bad in ("0", "-1", "a", "4-1", "1,a", ","):
        with pytest.raises(Exception, match="--seeds|seeds"):
            parse_seeds(bad)
