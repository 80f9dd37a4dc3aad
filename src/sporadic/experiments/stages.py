"""CLI stages of the imitator's own learning: ``explore``, ``learn-skills``, ``learn-strategy``.

Each stage is a registered experiment (``sporadic NAME --out DIR --set KEY=VALUE``) that
writes one run directory (:class:`~sporadic.experiments.rundir.RunDir`): ``config.*``,
``metrics.json``, ``figures/``, ``models/``, ``run.log`` and, through the CLI,
``report.html``. Stages chain by run directories:

.. code-block:: text

    sporadic explore --out runs/ball --set goal=approach-ball
    sporadic explore --out runs/charger --set goal=approach-charger
    sporadic learn-skills --out runs/skills --set traces=runs/ball,runs/charger
    sporadic learn-strategy --out runs/strategy --set skills=runs/skills

``explore``
    Exploration traces for one skill goal (:func:`sporadic.skills.explore.explore` with
    the goal's exploration ranges), saved as ``models/<goal>_traces.npz``
    (:meth:`~sporadic.skills.traces.Traces.load`), with a summary figure.
``learn-skills``
    The skill pipeline (Sec. 3.2, :class:`~sporadic.skills.pipeline.SkillLearner`) for the
    imitator's two learned skills, on the traces of ``explore`` runs or on traces it
    records itself. Saves ``models/approach_ball.npz`` and ``models/approach_charger.npz``
    (:meth:`~sporadic.skills.learned.LearnedSkill.load` with the skill's error function),
    the traces it learned from, Fig. 2 per steered actuator, the degree search, and a
    check of each skill from a few starting situations.
``learn-strategy``
    The imitator lives in the world with its skill set (learned approach ball, push ball
    as approach goal, learned approach charger; :func:`sporadic.strategy.imitator_skills`)
    and learns its strategy (:func:`sporadic.strategy.train_agent`, Sec. 3.1). Saves the
    strategy (``models/strategy/``, :func:`sporadic.strategy.load_strategy`), the skills
    it used, the learning log, figures of the regions and rewards over learning and a drive
    trace of the trained robot (battery, motivations and skills over time), and test
    episodes from random starts.

Seeds: approach ball is explored with ``seed``, approach charger with ``seed + 1``, in
``explore`` and ``learn-skills`` alike, so ``explore --set seed=S`` records the traces that
``learn-skills --set seed=S`` would record itself, and ``learn-skills`` exploring on its
own gives the skills of :func:`~sporadic.skills.explore.learn_approach_ball` /
:func:`~sporadic.skills.explore.learn_approach_charger` with ``rng=seed`` (``seed + 1``).
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, Literal

import numpy as np

from sporadic.experiments.config import ConfigError
from sporadic.experiments.limits import (
    Limits,
    at_least,
    check_limits,
    greater_than,
    in_range,
)
from sporadic.experiments.registry import register
from sporadic.experiments.rundir import RunDir, RunDirError, finished_input, load_checked
from sporadic.rng import stream

if TYPE_CHECKING:
    from sporadic.strategy.agent import Agent

__all__ = [
    "GOALS",
    "SKILL_FILES",
    "ExploreConfig",
    "Goal",
    "LearnSkillsConfig",
    "LearnStrategyConfig",
    "explore_stage",
    "find_traces",
    "learn_goal",
    "learn_skills_stage",
    "learn_strategy_stage",
    "load_learned_skills",
]

Goal = Literal["approach-ball", "approach-charger"]
"""A skill goal the imitator explores for."""


@dataclass(frozen=True)
class _GoalSpec:
    """How the imitator explores for and learns one skill (the skills layer's settings)."""

    name: str
    """Skill name and file stem (``approach_ball``)."""
    seed_offset: int
    """Added to the run's seed for this goal's exploration."""
    exploration: Any
    """:class:`~sporadic.skills.explore.ExplorationConfig`."""
    error: Callable[..., Any]
    """The skill's error function."""
    situation: tuple[str, ...]
    """Situation columns of the learner."""
    learner: dict[str, Any]
    """Further :class:`SkillLearner` keyword arguments."""
    goal_error: float
    patience: int
    eval_time: float
    """Simulated seconds of one check run of the learned skill."""


def _goal_specs() -> dict[str, _GoalSpec]:
    from sporadic.skills.errors import approach_ball_error, approach_charger_way_error
    from sporadic.skills.explore import (
        APPROACH_BALL_EXPLORATION,
        APPROACH_BALL_SITUATION,
        APPROACH_CHARGER_EXPLORATION,
        APPROACH_CHARGER_WAY_SITUATION,
    )

    # The settings of ex.learn_approach_ball / ex.learn_approach_charger (tests check that
    # learn_goal reproduces those functions exactly).
    return {
        "approach-ball": _GoalSpec(
            "approach_ball", 0, APPROACH_BALL_EXPLORATION, approach_ball_error,
            APPROACH_BALL_SITUATION, {"cluster_threshold": 0.75}, 0.1, 30, 30.0,
        ),
        "approach-charger": _GoalSpec(
            "approach_charger", 1, APPROACH_CHARGER_EXPLORATION, approach_charger_way_error,
            APPROACH_CHARGER_WAY_SITUATION, {"cluster_threshold": 0.75, "min_improvement": 0.3},
            0.05, 30, 60.0,
        ),
    }


GOALS: tuple[str, ...] = ("approach-ball", "approach-charger")
"""The goals of :data:`Goal`, in skill order."""

SKILL_FILES = {"approach-ball": "approach_ball.npz", "approach-charger": "approach_charger.npz"}
"""File name of each learned skill in a run's ``models/``."""

_TRACE_FILES = {g: f"{n[:-4]}_traces.npz" for g, n in SKILL_FILES.items()}


# ----------------------------------------------------------------------------- helpers


def _save_figure(run: RunDir, fig: Any, name: str, caption: str) -> None:
    fig.tight_layout()
    run.save_figure(fig, name, caption=caption)


def _save_npz(run: RunDir, relpath: str, save: Callable[[Path], Any]) -> Path:
    """Write a model file through ``save(tmp_path)`` atomically (``np.savez`` style)."""
    target = run.path / relpath
    with run.atomic_path(relpath) as tmp:
        save(tmp)
    return target


def _save_dir(run: RunDir, relpath: str, save: Callable[[Path], Any]) -> Path:
    """Write a model directory through ``save(tmp_dir)``, then rename it into place."""
    target = run.path / relpath
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}-", dir=target.parent))
    try:
        save(tmp)
        for p in tmp.rglob("*"):
            if p.is_file():
                with p.open("rb+") as fh:
                    os.fsync(fh.fileno())
        if target.exists():
            old = target.with_name(f".{target.name}-old-{os.getpid()}")
            os.replace(target, old)
            shutil.rmtree(old)
        os.replace(tmp, target)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return target


def _bars(progress: bool) -> bool:
    """Whether the library's progress bars (drawn on stdout) may be shown.

    Only on a terminal, so that piped output (the CLI's metrics line, sweeps) stays clean.
    """
    return bool(progress) and sys.stdout.isatty()


def _model_row(file: str, what: str, load: str) -> dict[str, str]:
    return {"file": file, "what": what, "load with": load}


class _Bar:
    """A rich progress bar (a no-op when disabled)."""

    def __init__(self, label: str, total: float, enabled: bool, unit: str = "") -> None:
        self.label, self.total, self.unit = label, total, unit
        self.enabled = bool(enabled) and sys.stderr.isatty()
        self._p: Any = None

    def __enter__(self) -> _Bar:
        if self.enabled:
            from rich.console import Console
            from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

            self._p = Progress(
                TextColumn(self.label), BarColumn(),
                TextColumn("{task.completed:.0f}/{task.total:.0f}" + self.unit),
                TimeElapsedColumn(), transient=True, console=Console(stderr=True),
            )
            self._p.__enter__()
            self._task = self._p.add_task(self.label, total=self.total)
        return self

    def advance(self, amount: float = 1.0) -> None:
        if self._p is not None:
            self._p.update(self._task, advance=amount)

    def __exit__(self, *exc: object) -> None:
        if self._p is not None:
            self._p.__exit__(*exc)


# ----------------------------------------------------------------------------- explore


@dataclass(frozen=True)
class ExploreConfig:
    """``sporadic explore``: exploration traces for one skill goal."""

    seed: int = 0
    """Seed of the exploration (approach charger explores with seed + 1, as learn-skills)."""
    goal: Goal = "approach-ball"
    """Skill goal: approach-ball (drive and turn with open paddles, ball in view at the
    start) or approach-charger (drive forward and turn from anywhere)."""
    n_traces: int = 1000
    """Exploration traces to record (one random held action each)."""
    progress: bool = True
    """Show a progress bar (on a terminal)."""

    LIMITS: ClassVar[Limits] = {"seed": at_least(0), "n_traces": at_least(1)}

    def __post_init__(self) -> None:
        check_limits(self)


def _trace_errors(traces: Any, spec: _GoalSpec) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per trace: error at the start, lowest error reached, kept by the pipeline's cut."""
    from sporadic.skills.pipeline import segment_argmin

    e = np.asarray(spec.error(traces.O), dtype=float)
    e0 = e[traces.offsets[:-1]]
    best = e[traces.offsets[:-1] + segment_argmin(e, traces.lengths)]
    return e0, best, (e0 - best) > spec.learner.get("min_improvement", 0.0)


def _traces_figure(run: RunDir, traces: Any, spec: _GoalSpec, dt: float) -> dict[str, float]:
    e0, e1, improved = _trace_errors(traces, spec)
    held = (traces.lengths - 1) * dt
    from sporadic.report import fig_stages

    fig = fig_stages.exploration_traces(traces, spec.name, e0, e1, improved, held)
    _save_figure(run, fig, f"{spec.name}_traces",
                 f"Exploration for {spec.name}: how long each random action was held, the "
                 "skill's error at the start of each trace against the lowest it reached "
                 "(green: the improving traces the skill pipeline keeps, cut at that lowest "
                 "error), and the actions coloured by the error decrease.")
    return {
        "improving_fraction": float(improved.mean()),
        "error_start_mean": float(e0.mean()),
        "error_lowest_mean": float(e1.mean()),
        "mean_trace_seconds": float(held.mean()),
    }


def _explore(goal: str, n_traces: int, rng: np.random.Generator, progress: bool) -> Any:
    from sporadic.skills.explore import explore
    from sporadic.world import World

    return explore(World(), n_traces, config=_goal_specs()[goal].exploration, rng=rng,
                   progress=_bars(progress))


@register("explore", config=ExploreConfig,
          conditions={"approach-ball": {"goal": "approach-ball"},
                      "approach-charger": {"goal": "approach-charger"}})
def explore_stage(config: ExploreConfig, run: RunDir) -> dict[str, Any]:
    """Record exploration traces of random held actions for one skill goal (Sec. 3.2).

    Writes models/<goal>_traces.npz (Traces.load) and a figure of the traces.
    """
    from sporadic.world import CONTROL_DT

    spec = _goal_specs()[config.goal]
    log = run.logger
    log.info("explore %s: %d traces (seed %d)", config.goal, config.n_traces,
             config.seed + spec.seed_offset)
    t0 = time.perf_counter()
    traces = _explore(config.goal, config.n_traces,
                      np.random.default_rng(config.seed + spec.seed_offset), config.progress)
    wall = time.perf_counter() - t0
    rel = f"models/{_TRACE_FILES[config.goal]}"
    _save_npz(run, rel, traces.save)
    sim = float((traces.lengths - 1).sum() * CONTROL_DT)
    log.info("explore %s: %d traces, %.0f s simulated in %.1f s wall -> %s", config.goal,
             traces.n_traces, sim, wall, rel)
    metrics: dict[str, Any] = {
        "goal": config.goal,
        "n_traces": traces.n_traces,
        "n_steps": int(traces.offsets[-1]),
        "simulated_seconds": sim,
        "wall_seconds": round(wall, 3),
    }
    metrics.update(_traces_figure(run, traces, spec, CONTROL_DT))
    metrics["models"] = [_model_row(rel, f"{traces.n_traces} exploration traces",
                                    "sporadic.skills.Traces.load(path)")]
    return metrics


# ----------------------------------------------------------------------------- learn-skills


def find_traces(paths: Sequence[str | os.PathLike[str]]) -> dict[str, Path]:
    """The trace files of explore runs, by goal.

    Parameters
    ----------
    paths : sequence of path
        ``explore`` run directories (their ``models/*_traces.npz``), ``models/`` folders,
        or trace files named ``approach_ball_traces.npz`` / ``approach_charger_traces.npz``.

    Returns
    -------
    dict
        Goal (``"approach-ball"``...) -> trace file.

    Raises
    ------
    ValueError
        A path that does not exist or holds no trace file, or two files for one goal.
    """
    by_name = {f: g for g, f in _TRACE_FILES.items()}
    found: dict[str, Path] = {}
    for raw in paths:
        p = Path(raw)
        if p.exists():
            finished_input(p, "traces")
        if p.is_dir():
            files = [q for d in (p, p / RunDir.MODELS) for q in sorted(d.glob("*_traces.npz"))
                     if q.name in by_name]
            if not files:
                raise ValueError(
                    f"traces: {str(p)!r} holds no {' or '.join(_TRACE_FILES.values())} "
                    "(in it or in its models/); give explore run directories or trace files"
                )
        elif p.is_file():
            if p.name not in by_name:
                raise ValueError(
                    f"traces: cannot tell the goal of {str(p)!r}; trace files are named "
                    f"{' or '.join(_TRACE_FILES.values())}"
                )
            files = [p]
        else:
            raise ValueError(f"traces: {str(p)!r} does not exist")
        for q in files:
            goal = by_name[q.name]
            if goal in found and found[goal].resolve() != q.resolve():
                raise ValueError(
                    f"traces: two trace files for {goal}: {str(found[goal])!r} and "
                    f"{str(q)!r}; give one per goal"
                )
            found[goal] = finished_input(q, "traces")
    return found


@dataclass(frozen=True)
class LearnSkillsConfig:
    """``sporadic learn-skills``: learn approach ball and approach charger from traces."""

    seed: int = 0
    """Seed of the exploration (approach ball: seed, approach charger: seed + 1), of the
    pipeline's held-out split and of the check runs."""
    traces: tuple[Path, ...] = ()
    """Explore run directories or trace files to learn from (comma-separated); a skill
    without traces here is explored for on the spot."""
    approach_ball_traces: int = 1000
    """Exploration traces for approach ball when it is explored for on the spot."""
    approach_charger_traces: int = 1000
    """Exploration traces for approach charger when it is explored for on the spot."""
    eval_situations: int = 10
    """Starting situations each learned skill is checked from (0: no check)."""
    progress: bool = True
    """Show progress bars (on a terminal)."""

    LIMITS: ClassVar[Limits] = {
        "seed": at_least(0), "approach_ball_traces": at_least(1),
        "approach_charger_traces": at_least(1), "eval_situations": at_least(0),
    }

    def __post_init__(self) -> None:
        check_limits(self)
        if self.traces:
            from sporadic.skills.traces import Traces

            try:
                for path in find_traces(self.traces).values():
                    load_checked(Traces.load, path, "traces", "run explore again")
            except RunDirError as err:
                raise ConfigError(str(err), key="traces") from None


def learn_goal(traces: Any, goal: str, rng: np.random.Generator) -> tuple[Any, Any]:
    """Run the skill pipeline on ``traces`` for ``goal`` with the skills layer's settings.

    The same learner settings, goal error and patience as
    :func:`~sporadic.skills.explore.learn_approach_ball` /
    :func:`~sporadic.skills.explore.learn_approach_charger`.

    Parameters
    ----------
    traces : Traces
        Exploration traces (all perception columns).
    goal : {"approach-ball", "approach-charger"}
        Which skill (its error function, situation columns and learner settings).
    rng : Generator
        Seeds the pipeline's held-out split.

    Returns
    -------
    (LearnedSkill, SkillLearner)
    """
    from sporadic.skills.explore import learn_skill
    from sporadic.skills.pipeline import SkillLearner

    if goal not in GOALS:
        raise ValueError(f"goal must be one of {GOALS}; got {goal!r}")
    spec = _goal_specs()[goal]
    learner = SkillLearner(situation=spec.situation, random_state=rng, **spec.learner)
    return learn_skill(traces, spec.error, name=spec.name, learner=learner,
                       goal_error=spec.goal_error, patience=spec.patience,
                       error_name=spec.name)


def _check_skill(skill: Any, goal: str, n: int, seed: int, progress: bool) -> dict[str, Any]:
    """Run ``skill`` from ``n`` starting situations: success rate and median time."""
    from sporadic.skills.explore import (
        ball_grippable,
        execute,
        place_anywhere,
        place_ball_in_view,
    )
    from sporadic.world import World

    spec = _goal_specs()[goal]
    world = World()
    if goal == "approach-ball":
        place, success = place_ball_in_view, ball_grippable
    else:
        radius = world.config.charger_radius
        place, success = place_anywhere, (lambda o: o.d_c < radius)
    ok, times = [], []
    with _Bar(f"checking {spec.name}", n, progress) as bar:
        for k in range(n):
            place(world, stream(seed, f"skills.check.{goal}", k))
            ex = execute(world, skill, max_time=spec.eval_time, success=success)
            ok.append(ex.success)
            if ex.success:
                times.append(ex.time)
            bar.advance()
    return {
        "success_rate": float(np.mean(ok)),
        "median_success_seconds": float(np.median(times)) if times else float("nan"),
    }


def _learning_figures(run: RunDir, spec: _GoalSpec, learner: Any) -> list[str]:
    from sporadic.report import fig_stages
    from sporadic.report.fig2 import plot_fig2

    names = []
    explored = [i for i, (lo, hi) in enumerate(zip(spec.exploration.command_low,
                                                     spec.exploration.command_high,
                                                     strict=True)) if hi > lo]
    for i in explored:
        act = learner.act_names_[i]
        name = f"fig2_{spec.name}_{act}"
        with run.atomic_path(run.figure_path(name)) as tmp:
            plot_fig2(learner, tmp, actuator=i)
        run.set_caption(run.figure_path(name),
                        f"Fig. 2 for {spec.name}, actuator {act}: the polynomials of degree "
                        f"0 .. {int(learner.degrees_[i])} over two PCA dimensions with the "
                        "training representatives; the simplest sufficient one is chosen.")
        names.append(name)
    fig = fig_stages.degree_search(learner, explored, spec.name)
    name = f"{spec.name}_degrees"
    _save_figure(run, fig, name,
                 f"Degree search of {spec.name}: held-out error (± s.e.) of every degree "
                 "tried per steered actuator; the chosen degree is the first below the "
                 "threshold, or else the simplest within one standard error of the best.")
    names.append(name)
    return names


def _learn_skills(
    run: RunDir, traces_from: dict[str, Path], *, seed: int, budgets: dict[str, int],
    eval_situations: int, progress: bool,
) -> tuple[dict[str, Any], dict[str, Any]]:
    """Learn both skills (loading or exploring their traces); returns (skills, metrics)."""
    from sporadic.skills.traces import Traces
    from sporadic.world import CONTROL_DT

    log = run.logger
    skills: dict[str, Any] = {}
    metrics: dict[str, Any] = {}
    for goal in GOALS:
        spec = _goal_specs()[goal]
        rng = np.random.default_rng(seed + spec.seed_offset)
        t0 = time.perf_counter()
        if goal in traces_from:
            traces = load_checked(Traces.load, traces_from[goal], "traces", "run explore again")
            source = str(traces_from[goal])
            log.info("%s: %d traces from %s", spec.name, traces.n_traces, source)
        else:
            log.info("%s: exploring %d traces (seed %d)", spec.name, budgets[goal],
                     seed + spec.seed_offset)
            traces = _explore(goal, budgets[goal], rng, progress)
            source = "explored"
            _save_npz(run, f"models/{_TRACE_FILES[goal]}", traces.save)
        t1 = time.perf_counter()
        skill, learner = learn_goal(traces, goal, rng)
        t2 = time.perf_counter()
        _save_npz(run, f"models/{SKILL_FILES[goal]}", skill.save)
        log.info("%s: kept %d of %d traces, %d clusters, PCA %d dims (%.3f of the variance),"
                 " degrees %s; learned in %.2f s", spec.name, learner.n_traces_kept_,
                 learner.n_traces_in_, learner.n_clusters_, learner.n_components_,
                 learner.explained_variance_, list(skill.degrees), t2 - t1)
        m: dict[str, Any] = {
            "traces_source": source,
            "traces_in": int(learner.n_traces_in_),
            "traces_kept": int(learner.n_traces_kept_),
            "clusters": int(learner.n_clusters_),
            "pca_dims": int(learner.n_components_),
            "pca_variance": float(learner.explained_variance_),
            "degrees": [int(d) for d in learner.degrees_],
            "degrees_converged": [bool(c) for c in learner.converged_],
            "heldout_rmse": [float(e[d]) for e, d in zip(learner.heldout_errors_,
                                                         learner.degrees_, strict=True)],
            "simulated_seconds": float((traces.lengths - 1).sum() * CONTROL_DT),
            "explore_wall_seconds": round(t1 - t0, 3) if source == "explored" else 0.0,
            "learn_wall_seconds": round(t2 - t1, 3),
        }
        _learning_figures(run, spec, learner)
        if eval_situations:
            check = _check_skill(skill, goal, eval_situations, seed, progress)
            log.info("%s: reached its goal from %.0f%% of %d starting situations", spec.name,
                     100 * check["success_rate"], eval_situations)
            m.update(check)
        metrics.update({f"{spec.name}_{k}": v for k, v in m.items()})
        skills[goal] = skill
    return skills, metrics


def _budgets(config: Any) -> dict[str, int]:
    return {"approach-ball": config.approach_ball_traces,
            "approach-charger": config.approach_charger_traces}


def _skill_rows(prefix: str = "models/") -> list[dict[str, str]]:
    return [
        _model_row(f"{prefix}{SKILL_FILES[g]}", f"learned {g} skill",
                   f"LearnedSkill.load(path, error={_goal_specs()[g].error.__name__})")
        for g in GOALS
    ]


@register("learn-skills", config=LearnSkillsConfig)
def learn_skills_stage(config: LearnSkillsConfig, run: RunDir) -> dict[str, Any]:
    """Learn approach ball and approach charger with the skill pipeline (Sec. 3.2, Fig. 2).

    From the traces of explore runs (--set traces=RUN,...) or from traces it records itself.
    """
    found = find_traces(config.traces) if config.traces else {}
    _, metrics = _learn_skills(
        run, found, seed=config.seed, budgets=_budgets(config),
        eval_situations=config.eval_situations, progress=config.progress,
    )
    rows = _skill_rows()
    rows += [_model_row(f"models/{_TRACE_FILES[g]}", f"the {g} traces explored here",
                        "sporadic.skills.Traces.load(path)") for g in GOALS if g not in found]
    metrics["models"] = rows
    return metrics


def load_learned_skills(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The learned skills of a ``learn-skills`` run directory (or its ``models/``), by goal.

    Returns
    -------
    dict
        ``{"approach-ball": LearnedSkill, "approach-charger": LearnedSkill}``.
    """
    from sporadic.skills.learned import LearnedSkill

    folder = _skills_folder(finished_input(path, "skills"))
    return {g: load_checked(lambda p, g=g: LearnedSkill.load(p, error=_goal_specs()[g].error),
                            finished_input(folder / SKILL_FILES[g], "skills"), "skills",
                            "run learn-skills again")
            for g in GOALS}


def _skills_folder(p: Path) -> Path:
    for d in (p / RunDir.MODELS, p):
        if all((d / f).is_file() for f in SKILL_FILES.values()):
            return d
    raise ValueError(
        f"skills: {str(p)!r} holds no learned skills (expected models/"
        f"{' and models/'.join(SKILL_FILES.values())}); give a learn-skills run directory"
    )


# ----------------------------------------------------------------------------- learn-strategy


@dataclass(frozen=True)
class LearnStrategyConfig:
    """``sporadic learn-strategy``: the imitator lives with its skills and learns its strategy."""

    seed: int = 0
    """Seed of the life (starts, battery levels, exploration), of the test episodes and of
    skills learned on the spot (as learn-skills)."""
    skills: Path | None = None
    """learn-skills run directory to take the learned skills from; none: learn them here."""
    handcrafted_skills: bool = False
    """Use the handcrafted approach ball and the approach-charger stand-in instead of
    learned skills (a baseline; skills must then be unset)."""
    approach_ball_traces: int = 1000
    """Exploration traces for approach ball when it is learned on the spot."""
    approach_charger_traces: int = 1000
    """Exploration traces for approach charger when it is learned on the spot."""
    reflexes: bool = True
    """A robot living on its own: the learned approach ball searches while no ball is in
    view, every skill backs off when it drives but does not move (sporadic.skills.wrappers);
    false: the bare skills."""
    life_seconds: float = 1500.0
    """Simulated seconds the imitator lives with its skills to learn its strategy."""
    episode_seconds: float = 180.0
    """Longest episode of its life (simulated s); then the world is reset."""
    battery_range: tuple[float, float] = (0.05, 1.0)
    """Range of the battery level drawn at the start of every episode."""
    skill_timeout: float = 120.0
    """Simulated seconds after which one of its skill runs is stopped."""
    region_radius: float = 0.35
    """Novelty radius of its regions (normalised units of its region vector)."""
    adapt_every: int = 25
    """Split and merge regions after this many skill runs (0: never)."""
    eval_episodes: int = 10
    """Test episodes (random starts, full battery, no exploration): ball to the edge?"""
    eval_time_limit: float = 120.0
    """Simulated seconds a test episode may take."""
    drive_trace_seconds: float = 600.0
    """Simulated seconds of the drive trace of the trained robot (0: none)."""
    drive_trace_battery: float = 0.3
    """Battery level at the start of the drive trace."""
    progress: bool = True
    """Show progress bars (on a terminal)."""

    LIMITS: ClassVar[Limits] = {
        "seed": at_least(0), "approach_ball_traces": at_least(1),
        "approach_charger_traces": at_least(1), "adapt_every": at_least(0),
        "eval_episodes": at_least(0), "life_seconds": greater_than(0),
        "episode_seconds": greater_than(0), "skill_timeout": greater_than(0),
        "eval_time_limit": greater_than(0), "drive_trace_seconds": at_least(0),
        "region_radius": greater_than(0),
        "battery_range": in_range(0, 1, low_open=True, ordered=True),
        "drive_trace_battery": in_range(0, 1, low_open=True),
    }

    def __post_init__(self) -> None:
        check_limits(self)
        if self.handcrafted_skills and self.skills is not None:
            raise ConfigError("handcrafted_skills=true and skills are both set; unset one",
                              key="skills")
        if self.skills is not None:
            if not Path(self.skills).exists():
                raise ValueError(f"skills: {str(self.skills)!r} does not exist")
            try:
                load_learned_skills(self.skills)
            except RunDirError as err:
                raise ConfigError(str(err), key="skills") from None


def _learning_figures_strategy(run: RunDir, log: Any, drive_names: Sequence[str]) -> None:
    from sporadic.report import fig_stages

    fig = fig_stages.strategy_regions(log)
    _save_figure(run, fig, "strategy_regions",
                 "Number of regions of the imitator's state abstraction over its life: new "
                 "regions split off where outcomes disagree, merges join what the strategies "
                 "cannot tell apart.")

    fig = fig_stages.strategy_rewards(log, drive_names)
    _save_figure(run, fig, "strategy_rewards",
                 "Rewards per drive while learning: task (ball at the platform's edge), "
                 "energy (battery change, discomfort on a low battery).")


def _drive_trace(agent: Agent, seconds: float, battery: float, rng: np.random.Generator,
                 progress: bool) -> dict[str, Any]:
    """Live with the trained strategy (no exploration, no learning) and record the drives."""
    from sporadic.skills.explore import place_ball_in_view

    world = agent.world
    # the imitator's day starts where it sees a ball (it has no search skill), as in the
    # paper experiment's training
    place_ball_in_view(world, rng)
    for e in world.energy_drives:
        e.battery = float(battery)
    agent.begin_episode()
    start, first_run = agent.age, len(agent.runs)
    t = [0.0]
    motiv = [agent.motivations()]
    ends = []
    with _Bar("drive trace", seconds, progress, " s sim") as bar:
        while agent.age - start < seconds:
            run = agent.step(explore=False, learn=False)
            t.append(agent.age - start)
            motiv.append(agent.motivations())
            bar.advance(run.duration)
            if run.ends_episode:
                ends.append(run.end)
                level = world.energy_drives[agent.robot].battery
                place_ball_in_view(world, rng)
                for e in world.energy_drives:
                    e.battery = float(max(level, battery) if run.end == "empty" else level)
                agent.begin_episode()
    steps = agent.step_arrays()
    mine = steps["run"] >= first_run
    runs = agent.runs[first_run:]
    t_step = [r.t_start - start + agent.dt * np.arange(1, r.n_steps + 1) for r in runs]
    from sporadic.world.perception import OBS_ALL_FIELDS

    return {
        "t_run": np.asarray(t),
        "motivations": np.asarray(motiv),
        "t_step": np.concatenate(t_step) if t_step else np.zeros(0),
        "battery": steps["obs_after"][mine, OBS_ALL_FIELDS.index("battery")],
        "runs": runs,
        "start": start,
        "ends": ends,
    }


def _drive_trace_figure(run: RunDir, trace: dict[str, Any], names: Sequence[str],
                        drive_names: Sequence[str]) -> None:
    from sporadic.report import fig_stages

    fig = fig_stages.drive_trace(trace, names, drive_names)
    _save_figure(run, fig, "drive_trace",
                 "The trained imitator living with both drives, from a start with a ball in "
                 "view (after an episode ends: a new such start, the battery level kept, an "
                 "empty one recharged to the start level): battery and the motivation of "
                 "each drive (1 - satisfaction) over time, and the skill runs it chose.")


@register("learn-strategy", config=LearnStrategyConfig,
          conditions={"learned": {}, "handcrafted": {"handcrafted_skills": True}})
def learn_strategy_stage(config: LearnStrategyConfig, run: RunDir) -> dict[str, Any]:
    """The imitator lives in the world with its skills and learns its strategy (Sec. 3.1).

    Skills from a learn-skills run (--set skills=RUN), learned on the spot, or handcrafted.
    """
    from sporadic.strategy import (
        Agent,
        edge_trials,
        imitator_skills,
        save_strategy,
        train_agent,
    )
    from sporadic.world import DRIVE_NAMES, World

    log = run.logger
    rows: list[dict[str, str]] = []
    metrics: dict[str, Any] = {}
    if config.handcrafted_skills:
        skillset = imitator_skills(handcrafted_charger=True, reflexes=config.reflexes)
        metrics["skills_source"] = "handcrafted"
    else:
        if config.skills is not None:
            learned = load_learned_skills(config.skills)
            metrics["skills_source"] = str(config.skills)
            log.info("skills loaded from %s", config.skills)
            for g, skill in learned.items():
                _save_npz(run, f"models/{SKILL_FILES[g]}", skill.save)
        else:
            log.info("learning the skills on the spot")
            learned, skill_metrics = _learn_skills(
                run, {}, seed=config.seed, budgets=_budgets(config), eval_situations=0,
                progress=config.progress,
            )
            metrics["skills_source"] = "learned here"
            metrics.update({k: v for k, v in skill_metrics.items()
                            if k.endswith(("_traces_kept", "_degrees", "_pca_dims"))})
        rows += _skill_rows()
        skillset = imitator_skills(learned["approach-ball"], learned["approach-charger"],
                                   reflexes=config.reflexes)
    metrics["reflexes"] = bool(config.reflexes)
    names = [s.name for s in skillset]
    agent = Agent(World(), skillset, novelty_radius=config.region_radius,
                  skill_timeout=config.skill_timeout, adapt_every=config.adapt_every,
                  seed=stream(config.seed, "strategy.agent"))
    log.info("living %.0f s simulated with skills %s", config.life_seconds, names)
    layer, life = train_agent(
        None, skillset, config.life_seconds, seed=stream(config.seed, "strategy.life"),
        progress=_bars(config.progress), episode_s=config.episode_seconds,
        battery_range=tuple(config.battery_range), agent=agent,
    )
    _save_dir(run, "models/strategy", lambda d: save_strategy(layer, d))
    _save_npz(run, "models/learning_log.npz", lambda p: np.savez(
        p, t=life.t, n_regions=life.n_regions, rewards=life.rewards, skill=life.skill,
        end=life.end, chosen=life.chosen, episode_start=life.episode_start,
        episode_duration=life.episode_duration, episode_end=np.array(life.episode_end),
        skill_names=np.array(life.skill_names), drive_names=np.array(DRIVE_NAMES)))
    rows += [
        _model_row("models/strategy", "the learned strategy layer (regions, SMDP, strategies)",
                   "sporadic.strategy.load_strategy(path)"),
        _model_row("models/learning_log.npz", "per run: age, regions, rewards, skill, end",
                   "numpy.load(path)"),
    ]
    n_regions = int(layer.abstraction.n_regions_)
    runs_per_skill = np.bincount(life.skill, minlength=len(names))
    log.info("lived %.0f s in %.1f s wall: %d runs, %d episodes, %d regions", life.t[-1],
             life.wall_seconds, life.t.size, len(life.episode_end), n_regions)
    metrics.update({
        "life_sim_s": float(life.t[-1]) if life.t.size else 0.0,
        "life_wall_s": round(float(life.wall_seconds), 2),
        "runs": int(life.t.size),
        "episodes": len(life.episode_end),
        "episode_success_rate": float(life.episode_success.mean()) if life.episode_end else 0.0,
        "regions": n_regions,
        **{f"runs_{n}": int(c) for n, c in zip(names, runs_per_skill, strict=True)},
        **{f"reward_{d}": float(life.rewards[:, k].sum()) for k, d in enumerate(DRIVE_NAMES)},
    })
    _learning_figures_strategy(run, life, DRIVE_NAMES)

    if config.eval_episodes:
        rng = stream(config.seed, "strategy.edge_test")
        trials = []
        with _Bar("test episodes", config.eval_episodes, config.progress) as bar:
            for _ in range(config.eval_episodes):
                trials.append(edge_trials(agent, 1, rng, time_limit=config.eval_time_limit))
                bar.advance()
        ok = np.concatenate([tr.success for tr in trials])
        times = np.concatenate([tr.time for tr in trials])
        metrics["eval_edge_rate"] = float(ok.mean())
        metrics["eval_median_seconds"] = float(np.median(times[ok])) if ok.any() else float("nan")
        log.info("test episodes: ball to the edge in %d of %d", int(ok.sum()), ok.size)

    if config.drive_trace_seconds > 0:
        trace = _drive_trace(agent, config.drive_trace_seconds, config.drive_trace_battery,
                             stream(config.seed, "strategy.living"), config.progress)
        _drive_trace_figure(run, trace, names, DRIVE_NAMES)
        per_skill = dict.fromkeys(names, 0.0)
        for r in trace["runs"]:
            per_skill[names[r.skill]] += r.duration
        metrics["drive_trace_min_battery"] = (float(trace["battery"].min())
                                              if trace["battery"].size else float("nan"))
        metrics["drive_trace_battery_empty"] = int(sum(e == "empty" for e in trace["ends"]))
        metrics["drive_trace_edges"] = int(sum(e in ("edge", "delivered")
                                               for e in trace["ends"]))
        metrics.update({f"drive_trace_seconds_{n}": round(s, 1) for n, s in per_skill.items()})
    metrics["models"] = rows
    return metrics
