import csv
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from sporadic.experiments import registry
from sporadic.experiments.config import ConfigError
from sporadic.experiments.rundir import RunDir
from sporadic.experiments.sweep import (
    SweepError,
    Trial,
    load_records,
    make_trials,
    run_sweep,
    summarize,
)

# ----------------------------------------------------------------------------- trial functions
# Top level so that worker processes import them by reference.


def noisy_mean(trial):
    """A small numerical experiment: the sample mean of n draws of N(mu, 1)."""
    rng = np.random.default_rng(trial.seed)
    x = rng.normal(trial.params.get("mu", 0.0), 1.0, size=trial.params.get("n", 200))
    return {
        "mean": x.mean(),
        "max": float(x.max()),
        "n": int(x.size),
        "positive": bool(x.mean() > 0),
    }


def logged_mean(trial):
    """noisy_mean that logs each call, may sleep, and fails on seed 2 while a flag file exists."""
    with open(trial.params["log"], "a", encoding="utf-8") as fh:
        fh.write(trial.id + "\n")
    time.sleep(trial.params.get("sleep", 0.0))
    flag = trial.params.get("fail_flag")
    if flag and Path(flag).exists() and trial.seed == 2:
        raise RuntimeError("injected failure")
    return noisy_mean(trial)


def returns_a_list(trial):
    return [trial.seed]


def thread_env(trial):
    return {k: os.environ.get(k, "unset") for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS")}


def reserved_name(trial):
    return {"seed": 1.0}


def expected_mean(trial):
    rng = np.random.default_rng(trial.seed)
    return float(
        rng.normal(trial.params.get("mu", 0.0), 1.0, size=trial.params.get("n", 200)).mean()
    )


# ----------------------------------------------------------------------------- trials


def test_trial_id_is_stable_and_depends_on_everything():
    t = Trial("guided", 3, {"n": 5, "mu": 0.5})
    assert t.id == "guided-s3-459c6bf457"  # must never change: finished sweeps rely on it
    assert Trial("guided", 3, {"mu": 0.5, "n": 5}).id == t.id  # key order is irrelevant
    others = {
        Trial("guided", 4, {"n": 5, "mu": 0.5}).id,
        Trial("random", 3, {"n": 5, "mu": 0.5}).id,
        Trial("guided", 3, {"n": 6, "mu": 0.5}).id,
    }
    assert t.id not in others and len(others) == 3
    assert Trial("a b/c", 0).id.startswith("a_b_c-s0-")
    assert Trial.from_dict(t.to_dict()) == t
    assert hash(t) == hash(Trial("guided", 3, {"mu": 0.5, "n": 5}))


@pytest.mark.parametrize(
    ("args", "error", "match"),
    [
        (("", 0), ValueError, "condition must be a non-empty string"),
        (("a", -1), ValueError, "seed must be an int >= 0"),
        (("a", True), ValueError, "seed must be an int >= 0"),
        (("a", 1.0), ValueError, "seed must be an int >= 0"),
        (("a", 0, {"x": object()}), TypeError, "JSON-serialisable"),
        (("a", 0, [1]), TypeError, "params must be a dict"),
    ],
)
def test_bad_trials_are_rejected(args, error, match):
    with pytest.raises(error, match=match):
        Trial(*args)


def test_make_trials_is_condition_major_and_merges_params():
    trials = make_trials({"lo": {"mu": -1.0}, "hi": {"mu": 1.0, "n": 3}}, [5, 7], {"n": 10})
    assert [(t.condition, t.seed, t.params) for t in trials] == [
        ("lo", 5, {"n": 10, "mu": -1.0}),
        ("lo", 7, {"n": 10, "mu": -1.0}),
        ("hi", 5, {"n": 3, "mu": 1.0}),
        ("hi", 7, {"n": 3, "mu": 1.0}),
    ]
    assert [t.seed for t in make_trials(["a"], 3)] == [0, 1, 2]
    with pytest.raises(ValueError, match="seeds"):
        make_trials(["a"], 0)
    with pytest.raises(TypeError, match="list of names"):
        make_trials("a", 2)


# ----------------------------------------------------------------------------- summaries


@settings(max_examples=50, deadline=None)
@given(
    st.lists(st.floats(-1e6, 1e6, allow_nan=False), min_size=2, max_size=30),
    st.sampled_from([0.8, 0.95, 0.99]),
)
def test_confidence_interval_matches_scipy_t_interval(values, confidence):
    (row,) = summarize(
        [{"condition": "c", "seed": i, "x": v} for i, v in enumerate(values)], confidence
    )
    x = np.asarray(values)
    assert row["n"] == len(values)
    assert row["mean"] == pytest.approx(x.mean(), rel=1e-9, abs=1e-9)
    assert row["std"] == pytest.approx(x.std(ddof=1), rel=1e-6, abs=1e-9)
    if x.std() > 0:
        lo, hi = stats.t.interval(confidence, len(x) - 1, loc=x.mean(), scale=stats.sem(x))
        assert row["ci_low"] == pytest.approx(lo, rel=1e-6, abs=1e-6)
        assert row["ci_high"] == pytest.approx(hi, rel=1e-6, abs=1e-6)
    else:
        assert row["ci_low"] == row["ci_high"] == pytest.approx(x.mean())


def test_summary_groups_by_condition_and_skips_non_numbers():
    rows = [
        {"condition": "a", "seed": 0, "trial_id": "t0", "acc": 1.0, "ok": True, "name": "x"},
        {"condition": "a", "seed": 1, "trial_id": "t1", "acc": 3.0, "ok": False, "name": "y"},
        {"condition": "b", "seed": 0, "trial_id": "t2", "acc": 5.0, "ok": True, "name": "z"},
    ]
    out = {(r["condition"], r["metric"]): r for r in summarize(rows)}
    assert set(out) == {("a", "acc"), ("a", "ok"), ("b", "acc"), ("b", "ok")}
    assert out["a", "acc"]["mean"] == 2.0
    assert out["a", "ok"]["mean"] == 0.5  # booleans are rates
    assert out["b", "acc"]["n"] == 1 and out["b", "acc"]["ci_low"] is None
    with pytest.raises(ValueError, match="confidence"):
        summarize(rows, confidence=1.5)


# ----------------------------------------------------------------------------- run_sweep


def test_serial_and_local_backends_give_the_same_results(tmp_path, tests_importable):
    trials = make_trials({"lo": {"mu": -1.0}, "hi": {"mu": 1.0}}, 3)
    serial = run_sweep(noisy_mean, trials, tmp_path / "serial", backend="serial", progress=False)
    local = run_sweep(noisy_mean, trials, tmp_path / "local", backend="local", n_workers=2)
    assert local.metrics() == serial.metrics()
    assert [r["trial"]["id"] for r in local.records] == [t.id for t in trials]
    for t in trials:
        record = json.loads((tmp_path / "local" / "trials" / f"{t.id}.json").read_text())
        assert record["metrics"]["mean"] == pytest.approx(expected_mean(t), abs=0)
        assert record["trial"] == {"id": t.id, **t.to_dict()}
        assert record["backend"] == "local"
    with open(tmp_path / "local" / "results.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["trial_id"] for r in rows] == [t.id for t in trials]
    assert float(rows[0]["mean"]) == local.records[0]["metrics"]["mean"]
    summary = json.loads((tmp_path / "local" / "summary.json").read_text())
    hi = next(r for r in summary if r["condition"] == "hi" and r["metric"] == "mean")
    values = [expected_mean(t) for t in trials if t.condition == "hi"]
    lo_ci, hi_ci = stats.t.interval(0.95, 2, loc=np.mean(values), scale=stats.sem(values))
    assert (hi["ci_low"], hi["ci_high"]) == pytest.approx((lo_ci, hi_ci))
    assert load_records(tmp_path / "local").metrics() == local.metrics()


def test_rerun_of_a_finished_sweep_runs_nothing(tmp_path):
    trials = make_trials(["a"], 3, {"log": str(tmp_path / "calls.log")})
    first = run_sweep(logged_mean, trials, tmp_path / "s", backend="serial", progress=False)
    again = run_sweep(logged_mean, trials, tmp_path / "s", backend="serial", progress=False)
    assert (first.n_run, again.n_run, again.n_skipped) == (3, 0, 3)
    assert again.metrics() == first.metrics()
    assert len((tmp_path / "calls.log").read_text().split()) == 3


def test_failed_trial_is_reported_and_the_restart_runs_only_it(tmp_path, tests_importable):
    flag = tmp_path / "fail"
    flag.write_text("on")
    log = tmp_path / "calls.log"
    trials = make_trials(["a"], 5, {"log": str(log), "fail_flag": str(flag)})
    out = tmp_path / "s"
    with pytest.raises(SweepError, match="1 of 5 trials failed") as info:
        run_sweep(logged_mean, trials, out, backend="local", n_workers=2, progress=False)
    failed = trials[2].id
    assert list(info.value.failures) == [failed]
    assert "RuntimeError: injected failure" in info.value.failures[failed]
    assert (out / "trials" / f"{failed}.error.txt").exists()
    assert not (out / "trials" / f"{failed}.json").exists()
    assert len(list((out / "trials").glob("*.json"))) == 4

    flag.unlink()
    result = run_sweep(logged_mean, trials, out, backend="local", n_workers=2, progress=False)
    assert (result.n_run, result.n_skipped) == (1, 4)
    calls = log.read_text().split()
    assert sorted(calls) == sorted([t.id for t in trials] + [failed])  # only the failed one twice
    assert not (out / "trials" / f"{failed}.error.txt").exists()
    assert result.metrics()[failed]["mean"] == expected_mean(trials[2])


def _records(out):
    """Finished trial records; hidden ``.NAME.*.tmp.json`` files are writes in progress."""
    return [p for p in (out / "trials").glob("*.json") if not p.name.startswith(".")]


def _kill_trials(tmp_path):
    return make_trials(["a", "b"], 4, {"log": str(tmp_path / "calls.log"), "sleep": 0.4})


def test_sweep_killed_mid_way_resumes_and_every_trial_ends_exactly_once(tmp_path, tests_importable):
    out = tmp_path / "sweep"
    trials = _kill_trials(tmp_path)
    code = textwrap.dedent(
        f"""
        import sys
        sys.path.insert(0, {str(tests_importable)!r})
        from pathlib import Path
        from sporadic.experiments.sweep import run_sweep
        from tests.experiments.test_sweep import _kill_trials, logged_mean
        trials = _kill_trials(Path({str(tmp_path)!r}))
        run_sweep(logged_mean, trials, {str(out)!r}, backend="local", n_workers=2, progress=False)
        """
    )
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    proc = subprocess.Popen([sys.executable, "-c", code], start_new_session=True, env=env)
    try:
        deadline = time.monotonic() + 60
        while len(_records(out)) < 3:
            assert proc.poll() is None, f"the sweep ended on its own (rc={proc.returncode})"
            assert time.monotonic() < deadline, "the sweep made no progress"
            time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGKILL)  # the driver and its pool workers
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    done_before = {p.stem: p.read_bytes() for p in _records(out)}
    assert 3 <= len(done_before) < len(trials)
    assert not (out / "results.csv").exists()
    calls_before = len((tmp_path / "calls.log").read_text().split())

    result = run_sweep(logged_mean, trials, out, backend="local", n_workers=2, progress=False)

    assert result.n_skipped == len(done_before)
    assert result.n_run == len(trials) - len(done_before)
    assert sorted(p.stem for p in _records(out)) == sorted(t.id for t in trials)
    for trial_id, data in done_before.items():
        assert (out / "trials" / f"{trial_id}.json").read_bytes() == data  # untouched
    calls_after = (tmp_path / "calls.log").read_text().split()[calls_before:]
    assert not set(calls_after) & set(done_before)  # no finished trial ran again
    assert sorted(calls_after) == sorted(set(t.id for t in trials) - set(done_before))
    for t in trials:
        assert result.metrics()[t.id]["mean"] == expected_mean(t)
    with open(out / "results.csv", newline="") as fh:
        assert len(list(csv.DictReader(fh))) == len(trials)


def test_corrupt_or_foreign_record_is_rerun(tmp_path):
    trials = make_trials(["a"], 2, {"log": str(tmp_path / "calls.log")})
    out = tmp_path / "s"
    (out / "trials").mkdir(parents=True)
    (out / "trials" / f"{trials[0].id}.json").write_text("{not json")
    (out / "trials" / f"{trials[1].id}.json").write_text(json.dumps({"trial": {"id": "x"}}))
    result = run_sweep(logged_mean, trials, out, backend="serial", progress=False)
    assert (result.n_run, result.n_skipped) == (2, 0)


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"backend": "dask"}, ValueError, "backend must be one of local, ray, serial"),
        ({"backend": "local", "address": "auto"}, ValueError, "address is for backend='ray'"),
        ({"n_workers": 0}, ValueError, "n_workers must be an int >= 1"),
    ],
)
def test_bad_sweep_arguments(tmp_path, kwargs, error, match):
    with pytest.raises(error, match=match):
        run_sweep(noisy_mean, make_trials(["a"], 1), tmp_path, **kwargs)


def test_duplicate_trials_and_unpicklable_functions_are_refused(tmp_path):
    t = Trial("a", 0)
    with pytest.raises(ValueError, match="same trial twice"):
        run_sweep(noisy_mean, [t, Trial("a", 0)], tmp_path)
    with pytest.raises(TypeError, match="picklable"):
        run_sweep(lambda trial: {}, [t], tmp_path, backend="local")
    with pytest.raises(ValueError, match="trials is empty"):
        run_sweep(noisy_mean, [], tmp_path)


def test_trial_function_must_return_a_dict(tmp_path):
    with pytest.raises(SweepError) as info:
        run_sweep(returns_a_list, [Trial("a", 0)], tmp_path, backend="serial", progress=False)
    assert "must return a dict of metrics, got list" in next(iter(info.value.failures.values()))


def test_local_workers_are_single_threaded_unless_the_caller_says_otherwise(
    tmp_path, monkeypatch, tests_importable
):
    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "2")
    result = run_sweep(thread_env, [Trial("a", 0)], tmp_path, n_workers=1, progress=False)
    assert result.records[0]["metrics"] == {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "2"}
    assert "OMP_NUM_THREADS" not in os.environ  # the driver's environment is restored


def test_reserved_metric_names_are_refused(tmp_path):
    with pytest.raises(SweepError) as info:
        run_sweep(reserved_name, [Trial("a", 0)], tmp_path, backend="serial", progress=False)
    assert "reserved" in next(iter(info.value.failures.values()))


def test_missing_ray_says_how_to_install(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)
    with pytest.raises(ImportError, match=r"pip install 'sporadic\[ray\]'"):
        run_sweep(noisy_mean, [Trial("a", 0)], tmp_path, backend="ray", progress=False)


@pytest.fixture(scope="module")
def local_ray(tests_importable):
    import ray

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        warnings.simplefilter("ignore", FutureWarning)
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        ray.shutdown()


@pytest.mark.xdist_group("ray")  # never beside another Ray test (tests/society/test_ray.py)
@pytest.mark.filterwarnings("ignore::DeprecationWarning")
@pytest.mark.filterwarnings("ignore::FutureWarning")
def test_ray_backend_matches_local_and_resumes_a_local_sweep(tmp_path, local_ray):
    trials = make_trials({"lo": {"mu": -1.0}, "hi": {"mu": 1.0}}, 2)
    local = run_sweep(noisy_mean, trials, tmp_path / "local", backend="local", n_workers=2)
    on_ray = run_sweep(noisy_mean, trials, tmp_path / "ray", backend="ray", n_workers=2)
    assert on_ray.metrics() == local.metrics()
    assert {r["backend"] for r in on_ray.records} == {"ray"}
    # Half a sweep done locally, finished on Ray: nothing lost, nothing run twice.
    mixed = tmp_path / "mixed"
    run_sweep(noisy_mean, trials[:2], mixed, backend="local", n_workers=2, progress=False)
    finished = run_sweep(noisy_mean, trials, mixed, backend="ray", progress=False)
    assert (finished.n_skipped, finished.n_run) == (2, 2)
    assert finished.metrics() == local.metrics()
    assert local_ray.is_initialized()  # an existing ray.init is reused, not shut down


# ----------------------------------------------------------------------------- registry


@dataclass(frozen=True)
class Sampling:
    n: int = 50
    """Draws per trial."""
    mu: float = 0.0
    """Mean of the draws."""


@dataclass(frozen=True)
class MeanConfig:
    seed: int = 0
    """Seed of the run."""
    sampling: Sampling = field(default_factory=Sampling)


def mean_experiment(config, run):
    """Sample mean of N(mu, 1)."""
    rng = np.random.default_rng(config.seed)
    x = rng.normal(config.sampling.mu, 1.0, size=config.sampling.n)
    run.write_text("models/draws.txt", " ".join(f"{v:.6f}" for v in x))
    return {"mean": float(x.mean())}


def other_mean_experiment(config, run):
    return mean_experiment(config, run)


@dataclass(frozen=True)
class NoSeed:
    n: int = 1


@pytest.fixture
def mean_exp():
    exp = registry.register(
        "test-sweep-mean",
        mean_experiment,
        config=MeanConfig,
        conditions={"lo": {"sampling.mu": -2.0}, "hi": {"sampling.mu": 2.0}},
    )
    yield exp
    registry.unregister("test-sweep-mean")


def test_register_validates_name_config_and_conditions(mean_exp):
    assert registry.get("test-sweep-mean") is mean_exp
    assert mean_exp.help == "Sample mean of N(mu, 1)."
    cases = [
        (("Bad_Name",), {"config": MeanConfig}, ValueError, "kebab case"),
        (("sweep",), {"config": MeanConfig}, ValueError, "built-in command"),
        (("x-no-seed",), {"config": NoSeed}, TypeError, "needs a field 'seed: int'"),
        (("x-cfg",), {"config": dict}, TypeError, "dataclass type"),
        (
            ("x-cond",),
            {"config": MeanConfig, "conditions": {"c": {"sampling.m": 1}}},
            ConfigError,
            "did you mean 'sampling.mu'",
        ),
        (
            ("x-cond2",),
            {"config": MeanConfig, "conditions": {"c": {"seed": "one"}}},
            ConfigError,
            "seed expects an int",
        ),
        (("test-sweep-mean",), {"config": MeanConfig}, ValueError, "already registered"),
    ]
    for args, kwargs, error, match in cases:
        with pytest.raises(error, match=match):
            fn = other_mean_experiment if args[0] == "test-sweep-mean" else mean_experiment
            registry.register(*args, fn, **kwargs)
    with pytest.raises(TypeError, match=r"take \(config, run\)"):
        registry.register("x-sig", noisy_mean, config=MeanConfig)
    assert "x-cond" not in registry.names()


def test_unknown_experiment_suggests_the_closest_name(mean_exp):
    with pytest.raises(ValueError, match="did you mean 'test-sweep-mean'"):
        registry.get("test-sweep-man")


def test_sweep_experiment_end_to_end_and_resume(tmp_path, mean_exp, tests_importable):
    base = MeanConfig(sampling=Sampling(n=30))
    out = tmp_path / "sweep"
    result = registry.sweep_experiment(
        mean_exp,
        base,
        [0, 1, 2],
        out,
        backend="local",
        n_workers=2,
        progress=False,
        console=False,
    )
    assert len(result.records) == 6
    assert RunDir.open(out).is_complete
    sweep = json.loads((out / "sweep.json").read_text())
    assert sweep["conditions"] == ["lo", "hi"] and sweep["seeds"] == [0, 1, 2]
    for rec in result.records:
        trial_run = RunDir.open(out / "runs" / rec["trial"]["id"])
        assert trial_run.is_complete
        cfg = trial_run.load_config(MeanConfig)
        assert cfg.seed == rec["trial"]["seed"]
        assert cfg.sampling.mu == {"lo": -2.0, "hi": 2.0}[rec["trial"]["condition"]]
        assert cfg.sampling.n == 30
        draws = np.array((trial_run.path / "models" / "draws.txt").read_text().split(), float)
        assert rec["metrics"]["mean"] == pytest.approx(draws.mean(), abs=1e-6)
    metrics = json.loads((out / "metrics.json").read_text())
    means = {r["condition"]: r["mean"] for r in metrics["summary"] if r["metric"] == "mean"}
    assert means["lo"] < -1 < 1 < means["hi"]
    again = registry.sweep_experiment(
        mean_exp,
        base,
        [0, 1, 2, 3],
        out,
        conditions=["hi"],
        backend="serial",
        progress=False,
        console=False,
    )
    assert (again.n_skipped, again.n_run) == (3, 1)


def test_sweep_trials_rejects_unknown_conditions(mean_exp):
    with pytest.raises(ValueError, match="has no condition 'mid'; its conditions: lo, hi"):
        registry.sweep_trials(mean_exp, MeanConfig(), [0], ["mid"])


def test_run_experiment_writes_a_complete_run(tmp_path, mean_exp):
    metrics = registry.run_experiment(
        "test-sweep-mean", MeanConfig(seed=5), tmp_path / "r", console=False
    )
    run = RunDir.open(tmp_path / "r")
    assert run.is_complete
    assert run.metrics() == metrics
    assert run.load_config(MeanConfig).seed == 5
    with pytest.raises(TypeError, match="must be a MeanConfig"):
        registry.run_experiment(mean_exp, NoSeed(), tmp_path / "r2")
