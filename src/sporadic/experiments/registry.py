"""Registry of named experiments (pipeline stages), each with its config class.

Every registered experiment becomes a ``sporadic NAME`` command (one run into
``--out DIR``) and can be swept over seeds x conditions with ``sporadic sweep NAME``.

Adding an experiment
--------------------
Write the stage as a function of its config and a :class:`RunDir`, returning a dict of
metrics, and register it in its module::

    from dataclasses import dataclass, field
    from typing import ClassVar
    from sporadic.experiments.limits import Limits, at_least, check_limits
    from sporadic.experiments.registry import register
    from sporadic.experiments.rundir import RunDir

    @dataclass(frozen=True)
    class ExploreConfig:
        seed: int = 0
        '''Seed of the run's random generator.'''
        episodes: int = field(default=20, metadata={"help": "Exploration episodes."})
        LIMITS: ClassVar[Limits] = {"seed": at_least(0), "episodes": at_least(1)}

        def __post_init__(self):
            check_limits(self)      # every numeric field needs a limit (a test checks)

    @register("explore", config=ExploreConfig,
              conditions={"short": {"episodes": 5}, "long": {"episodes": 50}})
    def explore(config: ExploreConfig, run: RunDir) -> dict:
        '''Explore with random skill choices and record traces.'''
        ...                     # figures: run.save_figure(fig, "traces", caption=...)
        return {"n_traces": 17}

then add the module's name to :data:`EXPERIMENT_MODULES` below. That is all: the CLI
imports those modules when it starts, so ``sporadic explore --out runs/x --set
episodes=5`` and ``sporadic sweep explore --seeds 10 --out runs/sweep`` work. The first
line of the function's docstring (or ``help=``) is the command's help; the config
fields' help texts are listed by ``sporadic explore --show-config``.

Rules checked by :func:`register`: the name is lower-case kebab (``learn-skills``) and
not a built-in command; the config class is a dataclass with an ``int`` field ``seed``
(a sweep sets it per trial); the function takes ``(config, run)``; each condition is a
mapping of dotted config keys to typed values valid for the config class.

Modules outside the package (plugins, tests) are imported from the comma-separated
environment variable ``SPORADIC_EXPERIMENTS``.

In a sweep each trial gets its own run directory ``OUT/runs/<trial_id>/`` (config,
metrics, figures) besides the record ``OUT/trials/<trial_id>.json``; the trial's
parameters are the trial's full config, so the trial id changes when the config does.
"""

import dataclasses
import difflib
import importlib
import inspect
import os
import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sporadic.experiments.config import (
    ConfigError,
    _fields,
    from_dict,
    to_dict,
    with_overrides,
)
from sporadic.experiments.rundir import RunDir, atomic_write_json
from sporadic.experiments.sweep import SweepResult, Trial, run_sweep

__all__ = [
    "ENV_VAR",
    "EXPERIMENT_MODULES",
    "RESERVED_NAMES",
    "Experiment",
    "TrialRunner",
    "experiments",
    "get",
    "load_experiment_modules",
    "names",
    "register",
    "run_experiment",
    "sweep_experiment",
    "sweep_trials",
    "unregister",
]

EXPERIMENT_MODULES: tuple[str, ...] = (
    "sporadic.experiments.demo",
    "sporadic.experiments.stages",
    "sporadic.experiments.paper",
    "sporadic.experiments.guided",
    "sporadic.experiments.society",
)
"""Modules of the package that register experiments; the CLI imports them at start."""

ENV_VAR = "SPORADIC_EXPERIMENTS"
"""Environment variable naming further modules to import (comma-separated)."""

RESERVED_NAMES = frozenset({"report", "sweep", "experiments", "help"})
"""Names taken by built-in CLI commands."""

DEFAULT_CONDITION = "default"

_NAME_RE = re.compile(r"[a-z][a-z0-9]*(?:-[a-z0-9]+)*")
_REGISTRY: dict[str, "Experiment"] = {}


@dataclass(frozen=True)
class Experiment:
    """A registered experiment: a stage function and its config class.

    Attributes
    ----------
    name : str
        Command name (kebab case).
    fn : callable
        ``fn(config, run: RunDir) -> dict`` of metrics.
    config_cls : type
        Frozen dataclass with an ``int`` field ``seed``.
    help : str
        One-paragraph description.
    conditions : dict
        Condition name -> dotted config overrides (typed values) for sweeps. Empty means
        one condition, ``"default"``, with the config as given.
    """

    name: str
    fn: Callable[[Any, RunDir], Mapping[str, Any]]
    config_cls: type
    help: str = ""
    conditions: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)

    def default_config(self) -> Any:
        """The config class with every default."""
        return from_dict(self.config_cls, {})


def _validate(exp: Experiment) -> None:
    if not isinstance(exp.name, str) or not _NAME_RE.fullmatch(exp.name):
        raise ValueError(
            "experiment name must be lower-case kebab case such as 'learn-skills', "
            f"got {exp.name!r}"
        )
    if exp.name in RESERVED_NAMES:
        raise ValueError(
            f"experiment name {exp.name!r} is a built-in command; reserved: "
            f"{', '.join(sorted(RESERVED_NAMES))}"
        )
    if not callable(exp.fn):
        raise TypeError(f"experiment {exp.name!r}: fn must be callable, got {exp.fn!r}")
    try:
        inspect.signature(exp.fn).bind(None, None)
    except TypeError:
        raise TypeError(
            f"experiment {exp.name!r}: fn must take (config, run), got signature "
            f"{inspect.signature(exp.fn)}"
        ) from None
    except ValueError:  # builtins without a signature: trust them
        pass
    if not (isinstance(exp.config_cls, type) and dataclasses.is_dataclass(exp.config_cls)):
        raise TypeError(
            f"experiment {exp.name!r}: config must be a dataclass type, got {exp.config_cls!r}"
        )
    fields = _fields(exp.config_cls)
    if "seed" not in fields or fields["seed"][1] is not int:
        raise TypeError(
            f"experiment {exp.name!r}: config class {exp.config_cls.__name__} needs a field "
            "'seed: int' (sweeps set it per trial)"
        )
    try:
        base = exp.default_config()
    except ConfigError as err:
        raise TypeError(
            f"experiment {exp.name!r}: every field of {exp.config_cls.__name__} needs a "
            f"default ({err})"
        ) from None
    for cond, overrides in exp.conditions.items():
        if not isinstance(cond, str) or not cond.strip():
            raise ValueError(
                f"experiment {exp.name!r}: condition names must be strings, got {cond!r}"
            )
        if not isinstance(overrides, Mapping):
            raise TypeError(
                f"experiment {exp.name!r}: condition {cond!r} must map config keys to values, "
                f"got {type(overrides).__name__}"
            )
        with_overrides(base, overrides, source=f"experiment {exp.name!r} condition {cond!r}")


def register(
    name: str,
    fn: Callable[[Any, RunDir], Mapping[str, Any]] | None = None,
    *,
    config: type,
    help: str | None = None,
    conditions: Mapping[str, Mapping[str, Any]] | None = None,
    replace: bool = False,
) -> Any:
    """Register experiment ``name``; usable as a decorator or called with ``fn``.

    Parameters
    ----------
    name : str
        Command name, lower-case kebab case (``"learn-skills"``).
    fn : callable, optional
        ``fn(config, run) -> dict`` of metrics. Omit to use ``register`` as a decorator.
    config : dataclass type
        The experiment's config class; needs an ``int`` field ``seed``.
    help : str, optional
        Description; default: the first paragraph of ``fn``'s docstring.
    conditions : dict, optional
        Condition name -> ``{"dotted.key": value}`` overrides, for sweeps.
    replace : bool
        Allow replacing an experiment registered under the same name by another function.

    Returns
    -------
    Experiment, or the decorator (which returns ``fn`` unchanged).
    """

    def add(func: Callable[[Any, RunDir], Mapping[str, Any]]) -> Experiment:
        doc = help if help is not None else (inspect.getdoc(func) or "").split("\n\n")[0]
        if conditions is not None and not isinstance(conditions, Mapping):
            raise TypeError(
                f"experiment {name!r}: conditions must map condition names to overrides, "
                f"got {type(conditions).__name__}"
            )
        exp = Experiment(
            name=name,
            fn=func,
            config_cls=config,
            help=" ".join(doc.split()),
            conditions=dict(conditions or {}),
        )
        _validate(exp)
        old = _REGISTRY.get(name)
        same = old is not None and (
            old.fn is func
            or (
                getattr(old.fn, "__module__", None) == getattr(func, "__module__", None)
                and getattr(old.fn, "__qualname__", None) == getattr(func, "__qualname__", None)
            )
        )
        if old is not None and not same and not replace:
            raise ValueError(
                f"experiment {name!r} is already registered (by "
                f"{getattr(old.fn, '__module__', '?')}.{getattr(old.fn, '__qualname__', '?')}); "
                "pick another name or pass replace=True"
            )
        _REGISTRY[name] = exp
        return exp

    if fn is not None:
        return add(fn)

    def decorator(
        func: Callable[[Any, RunDir], Mapping[str, Any]],
    ) -> Callable[[Any, RunDir], Mapping[str, Any]]:
        add(func)
        return func

    return decorator


def unregister(name: str) -> None:
    """Remove experiment ``name`` (no error if it is not registered)."""
    _REGISTRY.pop(name, None)


def load_experiment_modules(extra: Iterable[str] = ()) -> dict[str, BaseException]:
    """Import :data:`EXPERIMENT_MODULES`, those in ``$SPORADIC_EXPERIMENTS`` and ``extra``.

    Returns
    -------
    dict
        Module name -> the exception its import raised, for modules that failed (the
        others are still registered).
    """
    env = [m.strip() for m in os.environ.get(ENV_VAR, "").split(",") if m.strip()]
    errors: dict[str, BaseException] = {}
    for module in (*EXPERIMENT_MODULES, *env, *extra):
        try:
            importlib.import_module(module)
        except Exception as err:  # noqa: BLE001 - reported to the caller
            errors[module] = err
    return errors


def names() -> list[str]:
    """Registered experiment names, sorted."""
    return sorted(_REGISTRY)


def experiments() -> list[Experiment]:
    """Registered experiments, sorted by name."""
    return [_REGISTRY[n] for n in names()]


def get(name: str) -> Experiment:
    """The experiment registered as ``name``.

    Raises
    ------
    ValueError
        One line listing the registered names (and the closest match) if it is unknown.
    """
    if name in _REGISTRY:
        return _REGISTRY[name]
    known = names()
    close = difflib.get_close_matches(name, known, n=1)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    listing = ", ".join(known) if known else "none"
    raise ValueError(f"unknown experiment {name!r}{hint} (registered: {listing})")


def _as_experiment(exp: Experiment | str) -> Experiment:
    return exp if isinstance(exp, Experiment) else get(exp)


def run_experiment(
    exp: Experiment | str,
    config: Any,
    out_dir: str | Path,
    *,
    console: bool = True,
    force: bool = False,
) -> dict[str, Any]:
    """Run one experiment into run directory ``out_dir`` and return its metrics.

    The config is saved first, then ``fn(config, run)`` runs, its metrics go to
    ``metrics.json`` and the run is marked complete. If ``fn`` raises, the run stays
    incomplete and the exception propagates. ``force``: write into a directory that holds
    files no sporadic run wrote (see :class:`RunDir`).
    """
    exp = _as_experiment(exp)
    if not isinstance(config, exp.config_cls):
        raise TypeError(
            f"config for {exp.name!r} must be a {exp.config_cls.__name__}, "
            f"got {type(config).__name__}"
        )
    with RunDir(out_dir, console=console, force=force) as run:
        return _run_in(run, exp.fn, config, f"experiment {exp.name!r}", started=exp.name)


def _run_in(run: RunDir, fn: Callable[[Any, RunDir], Mapping[str, Any]], config: Any,
            what: str, *, started: str | None = None) -> dict[str, Any]:
    """Save ``config`` into ``run``, run ``fn(config, run)``, write and return its metrics."""
    run.save_config(config)
    if started is not None:
        run.logger.info("%s: started in %s", started, run.path)
    metrics = fn(config, run)
    if not isinstance(metrics, Mapping):
        raise TypeError(f"{what} must return a dict of metrics, got {type(metrics).__name__}")
    run.write_metrics(metrics)
    return dict(metrics)


@dataclass(frozen=True)
class TrialRunner:
    """Picklable trial function of a sweep: rebuild the config, run, return the metrics.

    Each trial runs in its own run directory ``runs_dir/<trial_id>/``.
    """

    fn: Callable[[Any, RunDir], Mapping[str, Any]]
    config_cls: type
    runs_dir: str

    def __call__(self, trial: Trial) -> dict[str, Any]:
        """Run ``trial`` and return its metrics."""
        config = from_dict(self.config_cls, trial.params, source=f"trial {trial.id}")
        with RunDir(Path(self.runs_dir) / trial.id, console=False) as run:
            return _run_in(run, self.fn, config, "the experiment function")


def sweep_trials(
    exp: Experiment | str,
    config: Any,
    seeds: Iterable[int],
    conditions: Sequence[str] | None = None,
) -> list[Trial]:
    """The trials of a sweep of ``exp``: each condition's overrides applied to ``config``.

    Parameters
    ----------
    exp : Experiment or str
        The experiment or its registered name.
    config : the experiment's config class
        Base config (e.g. from ``resolve_config``); its ``seed`` is replaced per trial.
    seeds : iterable of int
        Seeds of the trials of every condition.
    conditions : sequence of str, optional
        A subset of the experiment's conditions (default: all of them).
    """
    exp = _as_experiment(exp)
    available = dict(exp.conditions) or {DEFAULT_CONDITION: {}}
    chosen = list(available) if conditions is None else list(conditions)
    for cond in chosen:
        if cond not in available:
            raise ValueError(
                f"experiment {exp.name!r} has no condition {cond!r}; its conditions: "
                f"{', '.join(available)}"
            )
    if not chosen:
        raise ValueError("conditions is empty; name at least one condition")
    seed_list = list(seeds)
    if not seed_list:
        raise ValueError("seeds is empty; give at least one seed")
    trials = []
    for cond in chosen:
        cond_config = with_overrides(config, available[cond], source=f"condition {cond!r}")
        for seed in seed_list:
            seeded = dataclasses.replace(cond_config, seed=seed)
            trials.append(Trial(cond, seed, to_dict(seeded)))
    return trials


def sweep_experiment(
    exp: Experiment | str,
    config: Any,
    seeds: Iterable[int],
    out_dir: str | Path,
    *,
    conditions: Sequence[str] | None = None,
    backend: str = "local",
    n_workers: int | None = None,
    address: str | None = None,
    progress: bool = True,
    console: bool = True,
    force: bool = False,
) -> SweepResult:
    """Sweep ``exp`` over seeds x conditions into ``out_dir`` (resumable).

    ``out_dir`` is a run directory of its own: the base config, ``sweep.json`` (the
    experiment, seeds, conditions and backend), the trial records in ``trials/``, the
    trials' run directories in ``runs/``, ``results.csv``, ``summary.csv`` and
    ``metrics.json`` holding the per-condition summary; it is marked complete when every
    trial has finished. See :func:`sporadic.experiments.sweep.run_sweep` for the rest.
    The directory is locked for the sweep (a second sweep into it fails at once) and kept
    on a rerun, which resumes; ``force`` as in :func:`run_experiment`.
    """
    exp = _as_experiment(exp)
    trials = sweep_trials(exp, config, seeds, conditions)
    with RunDir(out_dir, console=console, force=force, resume=True) as run:
        run.save_config(config)
        atomic_write_json(
            run.claim("sweep.json"),
            {
                "experiment": exp.name,
                "seeds": sorted({t.seed for t in trials}),
                "conditions": list(dict.fromkeys(t.condition for t in trials)),
                "backend": backend,
                "trial_ids": [t.id for t in trials],
            },
        )
        for t in trials:  # each trial's run directory is this sweep's (see RunDir.claim)
            run.claim(f"runs/{t.id}")
        runner = TrialRunner(exp.fn, exp.config_cls, str(run.path / "runs"))
        result = run_sweep(
            runner,
            trials,
            run.path,
            backend=backend,
            n_workers=n_workers,
            address=address,
            progress=progress,
            logger=run.logger,
            claim=run.claim,
        )
        run.write_metrics(
            {
                "experiment": exp.name,
                "n_trials": len(trials),
                "n_run": result.n_run,
                "n_skipped": result.n_skipped,
                "summary": result.summary(),
            }
        )
    return result
