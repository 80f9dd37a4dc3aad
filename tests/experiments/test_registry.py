"""The experiment registry: what a stage must return, re-registration, loading modules.

(Name, config and condition validation, sweeps and a complete run are checked in
``test_sweep.py``.)
"""

from dataclasses import dataclass

import pytest

from sporadic.experiments import registry
from sporadic.experiments.rundir import RunDir


@dataclass(frozen=True)
class CountConfig:
    seed: int = 0
    n: int = 3


def count_experiment(config, run):
    """Count to n."""
    return {"n": config.n, "seed": config.seed}


def list_experiment(config, run):
    return [config.n]


@pytest.fixture
def names():
    made = []

    def register(name, fn, **kwargs):
        made.append(name)
        return registry.register(name, fn, config=CountConfig, **kwargs)

    yield register
    for name in made:
        registry.unregister(name)


def test_a_stage_that_returns_no_dict_fails_and_leaves_the_run_incomplete(tmp_path, names):
    names("test-reg-list", list_experiment)
    with pytest.raises(TypeError, match="experiment 'test-reg-list' must return a dict of "
                       "metrics, got list"):
        registry.run_experiment("test-reg-list", CountConfig(), tmp_path / "r", console=False)
    run = RunDir.open(tmp_path / "r")
    assert not run.is_complete
    assert run.load_config(CountConfig) == CountConfig()  # saved before the stage ran


def test_a_trial_runs_in_its_own_directory_with_its_params(tmp_path, names):
    exp = names("test-reg-count", count_experiment)
    (trial,) = registry.sweep_trials(exp, CountConfig(n=7), [4])
    runner = registry.TrialRunner(exp.fn, exp.config_cls, str(tmp_path / "runs"))
    assert runner(trial) == {"n": 7, "seed": 4}
    run = RunDir.open(tmp_path / "runs" / trial.id)
    assert run.is_complete and run.metrics() == {"n": 7, "seed": 4}
    assert run.load_config(CountConfig) == CountConfig(seed=4, n=7)


def test_registering_the_same_function_again_is_a_no_op_and_another_needs_replace(names):
    first = names("test-reg-same", count_experiment)
    again = names("test-reg-same", count_experiment)
    assert again == first and registry.get("test-reg-same").fn is count_experiment
    with pytest.raises(ValueError, match="already registered .* pass replace=True"):
        names("test-reg-same", list_experiment)
    names("test-reg-same", list_experiment, replace=True)
    assert registry.get("test-reg-same").fn is list_experiment


def test_the_help_is_the_first_paragraph_of_the_docstring_unless_given(names):
    assert names("test-reg-help", count_experiment).help == "Count to n."
    assert names("test-reg-help2", count_experiment, help="Other.").help == "Other."


def test_sweep_trials_one_default_condition_and_one_trial_per_seed(names):
    exp = names("test-reg-trials", count_experiment)
    trials = registry.sweep_trials(exp, CountConfig(n=2), [3, 1])
    assert [(t.condition, t.seed, t.params["n"]) for t in trials] == [
        ("default", 3, 2), ("default", 1, 2)]
    with pytest.raises(ValueError, match="seeds is empty"):
        registry.sweep_trials(exp, CountConfig(), [])
    with pytest.raises(ValueError, match="conditions is empty"):
        registry.sweep_trials(exp, CountConfig(), [0], [])


def test_load_experiment_modules_reports_a_failing_module_and_keeps_the_others(monkeypatch):
    monkeypatch.setenv(registry.ENV_VAR, "sporadic.no_such_module_here")
    errors = registry.load_experiment_modules(extra=["sporadic.also_missing"])
    assert set(errors) == {"sporadic.no_such_module_here", "sporadic.also_missing"}
    assert all(isinstance(e, ModuleNotFoundError) for e in errors.values())
    # the package's own modules registered their stages all the same
    assert {"explore", "learn-skills", "learn-strategy", "observe", "recognize"} <= set(
        registry.names())


def test_every_package_module_registers_a_stage_from_its_own_module():
    registry.load_experiment_modules()
    modules = {e.fn.__module__ for e in registry.experiments()}
    assert set(registry.EXPERIMENT_MODULES) <= modules
