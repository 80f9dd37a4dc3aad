"""Exploration in the world and learning the imitator's skills from it (Sec. 3.2).

Exploration (DESIGN.md Sec. 3, step 1): from varied starting situations the robot takes
random actions -- a change of its actuator values, held for a random time -- and records
the traces ``T = (A, [(I_0, O_0), ..., (I_t, O_t)])``: the measured actuator values and
perception before the action and after each control step it was held. Several actions are
chained per episode, so that later traces start while the robot is already moving (varied
``I_0``). Perception is recorded with all fields (``Observation.full_vector``, columns
:data:`~sporadic.world.perception.OBS_ALL_FIELDS`) so that any error function -- Eq. 1 over
the ball, or the charger error over the way to the charger (from ``d_z, theta_z, d_c,
theta_c``) -- can be evaluated on the traces.

Then :func:`learn_skill` runs the pipeline (:class:`~sporadic.skills.pipeline.SkillLearner`)
on the traces with a skill's error function; :func:`learn_approach_ball` and
:func:`learn_approach_charger` do so for the imitator's two learned skills.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sporadic.rng import check_random_state
from sporadic.skills.base import Trials
from sporadic.skills.errors import (
    WAY_FIELDS,
    approach_ball_error,
    approach_charger_error,
    approach_charger_way_error,
    way_columns,
)
from sporadic.skills.learned import LearnedSkill
from sporadic.skills.pipeline import SkillLearner
from sporadic.skills.traces import Traces
from sporadic.world import ACTUATOR_NAMES, SimulationDiverged, World
from sporadic.world.perception import OBS_ALL_FIELDS

__all__ = [
    "APPROACH_BALL_EXPLORATION",
    "APPROACH_CHARGER_EXPLORATION",
    "APPROACH_CHARGER_WAY_SITUATION",
    "REACH_STARTS",
    "Execution",
    "ExplorationConfig",
    "LearnedResult",
    "ball_grippable",
    "execute",
    "explore",
    "learn_approach_ball",
    "learn_approach_charger",
    "learn_skill",
    "reach_charger",
    "Reach",
    "place_anywhere",
    "place_ball_in_view",
    "place_near_platform",
    "with_way_columns",
]

GRIP_WIDTH = 0.47
"""Ball image width at which a centred ball sits between the paddles (the handcrafted
ApproachBall's success test, :data:`sporadic.skills.handcrafted.GRIP_WIDTH`)."""
GRIP_CENTRED = 0.12
"""Largest |x_b| of a grippable ball (:data:`sporadic.skills.handcrafted.GRIP_CENTRED`)."""


def ball_grippable(obs: Any) -> bool:
    """The ball is centred and at gripping size (in view, ``w_b >= 0.47``, ``|x_b| <= 0.12``)."""
    return bool(obs.ball_in_view and obs.w_b >= GRIP_WIDTH and abs(obs.x_b) <= GRIP_CENTRED)


# ---------------------------------------------------------------- starting situations
def place_ball_in_view(
    world: World,
    rng: np.random.Generator,
    *,
    distance: tuple[float, float] = (0.6, 4.0),
    bearing_deg: float = 25.0,
    max_tries: int = 1000,
) -> None:
    """Reset ``world`` with robot 0 at a random pose and the ball in its camera's view.

    The ball lies on the floor at a distance drawn uniformly from ``distance`` (m, from
    the robot's centre) and a bearing uniform in ``[-bearing_deg, bearing_deg]`` (the
    camera sees +-30 deg), clear of the walls and the platform, and really visible
    (not hidden behind the platform).
    """
    half = 0.5 * world.config.field_size
    for _ in range(max_tries):
        world.reset(seed=rng)
        x, y, yaw = world.robot_pose(0)
        r = rng.uniform(*distance)
        b = yaw + math.radians(rng.uniform(-bearing_deg, bearing_deg))
        ball = np.array([x + r * math.cos(b), y + r * math.sin(b)])
        if np.any(np.abs(ball) > half - 0.4) or world.arena.platform_gap(ball) < 0.4:
            continue
        world.reset(seed=rng, robot_poses=[[x, y, yaw]], ball_positions=[ball])
        if world.perceive(0).ball_in_view:
            return
    raise RuntimeError(f"could not place a visible ball in {max_tries} tries; widen distance")


def place_anywhere(world: World, rng: np.random.Generator) -> None:
    """Reset ``world`` with the robot and the ball at random places (the world's sampler)."""
    world.reset(seed=rng)


def place_near_platform(
    world: World,
    rng: np.random.Generator,
    *,
    gap: tuple[float, float] = (0.45, 1.5),
    behind_from: Sequence[float] | None = None,
    max_tries: int = 10000,
) -> None:
    """Reset ``world`` with robot 0 near the platform, at a random heading, the ball at random.

    The robot's centre lies ``gap`` (m, uniform in area) from the platform's square
    footprint, inside the field. With ``behind_from`` (a point, e.g. the charger's centre)
    only places from which the straight line to that point crosses the platform are drawn:
    the platform is in the way.
    """
    lo, hi = gap
    if not 0.0 <= lo < hi:
        raise ValueError(f"gap must be a range 0 <= low < high (m); got {gap}")
    c = np.asarray(world.config.platform_center, dtype=float)
    half = 0.5 * world.config.platform_size
    lim = 0.5 * world.config.field_size - 0.3
    for _ in range(max_tries):
        xy = c + rng.uniform(-(half + hi), half + hi, size=2)
        if np.any(np.abs(xy) > lim) or not lo <= world.arena.platform_gap(xy) <= hi:
            continue
        if behind_from is not None and not world.arena.segment_crosses_platform(
            xy, np.asarray(behind_from, dtype=float)
        ):
            continue
        world.reset(seed=rng, robot_poses=[[xy[0], xy[1], rng.uniform(-math.pi, math.pi)]])
        return
    raise RuntimeError(f"no place near the platform found in {max_tries} tries; widen gap")


# ------------------------------------------------------------------------ exploration
@dataclass(frozen=True)
class ExplorationConfig:
    """How to explore for one skill."""

    command_low: tuple[float, ...] = (-0.3, -1.5, 0.0, 0.0)
    """Lowest held command per actuator (``ACTUATOR_NAMES`` order: v, omega, paddle, lift)."""
    command_high: tuple[float, ...] = (0.8, 1.5, 1.0, 0.5)
    """Highest held command per actuator; low == high fixes that actuator."""
    hold: tuple[float, float] = (0.3, 2.0)
    """Range (s) of the time an action is held; uniform."""
    actions_per_episode: int = 4
    """Random actions chained from one starting situation."""
    start: str = "ball_in_view"
    """Starting situations: ``"ball_in_view"`` (:func:`place_ball_in_view`) or
    ``"anywhere"`` (:func:`place_anywhere`)."""
    ball_distance: tuple[float, float] = (0.6, 4.0)
    """Ball distance range (m) for ``"ball_in_view"`` starts."""
    stop_when_ball_lost: bool = True
    """End the episode (after recording the step) once the ball leaves the view."""
    near_platform: float = 0.0
    """Fraction of ``"anywhere"`` episodes that start near the platform instead
    (:func:`place_near_platform`): the platform in the way, or right beside the robot."""


APPROACH_BALL_EXPLORATION = ExplorationConfig(
    command_low=(-0.3, -1.5, 1.0, 0.0), command_high=(0.8, 1.5, 1.0, 0.0),
)
"""Approach ball: drive and turn at random with the paddles open and the lift down (the
ball must end up between open paddles)."""

APPROACH_CHARGER_EXPLORATION = ExplorationConfig(
    command_low=(0.0, -3.0, 1.0, 0.0), command_high=(0.5, 3.0, 1.0, 0.0), hold=(0.5, 2.0),
    actions_per_episode=8, start="anywhere", stop_when_ball_lost=False, near_platform=0.3,
)
"""Approach charger: drive forward and turn at random from anywhere on the field, a third
of the episodes starting near the platform. Without reversing, a trace facing away from
the charger improves only by turning towards it (with reversing, backing up improves too,
and the mean improving action does neither well). Turn rates up to 3 rad/s and speeds
up to 0.5 m/s: the mean improving action is then a tight turn (radius about 0.2 m), so
that the learned skill turns round on the spot instead of circling into walls or round
the charging spot (with +-1.5 rad/s and 0.8 m/s it reached the spot from 0.60-0.83 of
random starts, with these ranges from 0.93-0.98)."""

_STARTS = ("ball_in_view", "anywhere")


def explore(
    world: World,
    n_traces: int,
    *,
    config: ExplorationConfig = APPROACH_BALL_EXPLORATION,
    rng: int | np.random.Generator | None = None,
    progress: bool = False,
    robot: int = 0,
) -> Traces:
    """Record ``n_traces`` exploration traces of random held actions.

    Each action draws a command ``c`` uniformly in ``[command_low, command_high]`` and
    holds it for a random time; the trace's action is the change ``A = c - I_0`` of the
    actuator values (``action_kind="delta"``). A trace holds the state before the action
    and after each control step it was held. An episode (``actions_per_episode``
    actions) ends early when the ball leaves the view (if so configured), the robot tips
    over or the simulation diverges (that trace is dropped).

    Parameters
    ----------
    world : World
        Reset at every episode; robot ``robot`` explores.
    n_traces : int
        Number of traces to record.
    config : ExplorationConfig
        Command ranges, hold times, starting situations.
    rng : int, Generator or None
        Seeds the starting situations and the actions.
    progress : bool
        Show a rich progress bar.
    robot : int
        Index of the exploring robot.

    Returns
    -------
    Traces
        ``act_names`` = ``ACTUATOR_NAMES``, ``obs_names`` = ``OBS_ALL_FIELDS``.
    """
    if int(n_traces) != n_traces or n_traces < 1:
        raise ValueError(f"n_traces must be a positive integer; got {n_traces}")
    if config.start not in _STARTS:
        raise ValueError(f"config.start must be one of {_STARTS}; got {config.start!r}")
    lo = np.asarray(config.command_low, dtype=float)
    hi = np.asarray(config.command_high, dtype=float)
    if lo.shape != (4,) or hi.shape != (4,) or np.any(lo > hi):
        raise ValueError(
            "command_low and command_high need 4 values each with low <= high; got "
            f"{config.command_low}, {config.command_high}"
        )
    if not 0.0 <= config.near_platform <= 1.0:
        raise ValueError(f"config.near_platform must lie in [0, 1]; got {config.near_platform}")
    h0, h1 = config.hold
    if not 0 < h0 <= h1:
        raise ValueError(f"hold must be a range 0 < low <= high (s); got {config.hold}")
    gen = check_random_state(rng, "rng")
    dt = world.config.control_dt
    n_robots = world.config.n_robots
    A_list: list[np.ndarray] = []
    I_list: list[np.ndarray] = []
    O_list: list[np.ndarray] = []

    def start_episode() -> None:
        if config.start == "ball_in_view":
            place_ball_in_view(world, gen, distance=config.ball_distance)
        elif config.near_platform > 0.0 and gen.uniform() < config.near_platform:
            place_near_platform(world, gen)
        else:
            place_anywhere(world, gen)

    from rich.console import Console
    from rich.progress import Progress

    with Progress(disable=not progress, transient=True, console=Console(stderr=True)) as bar:
        task = bar.add_task("exploring", total=int(n_traces))
        while len(A_list) < n_traces:
            start_episode()
            for _ in range(config.actions_per_episode):
                if len(A_list) >= n_traces:
                    break
                c = gen.uniform(lo, hi)
                steps = max(1, int(round(gen.uniform(h0, h1) / dt)))
                I0 = world.actuator_values(robot)
                obs = world.perceive(robot)
                Is, Os = [I0], [obs.full_vector()]
                cmd = np.zeros((n_robots, 4))
                cmd[:, 2] = 1.0
                cmd[robot] = c
                ok, lost = True, False
                for _ in range(steps):
                    try:
                        rep = world.step(cmd)
                    except SimulationDiverged:
                        ok = False
                        break
                    if rep.tipped[robot]:
                        ok = False
                        break
                    obs = world.perceive(robot)
                    Is.append(world.actuator_values(robot))
                    Os.append(obs.full_vector())
                    if config.stop_when_ball_lost and not obs.ball_in_view:
                        lost = True
                        break
                if not ok:
                    break
                A_list.append(c - I0)
                I_list.append(np.array(Is))
                O_list.append(np.array(Os))
                bar.advance(task)
                if lost:
                    break
    return Traces.from_list(
        list(zip(A_list, I_list, O_list, strict=True)),
        act_names=ACTUATOR_NAMES, obs_names=OBS_ALL_FIELDS, action_kind="delta",
    )


# --------------------------------------------------------------------------- learning
@dataclass
class LearnedResult:
    """A learned skill with what it was learned from."""

    skill: LearnedSkill
    """The skill."""
    learner: SkillLearner
    """The fitted learner (degrees, held-out errors, PCA, ...)."""
    traces: Traces
    """The exploration traces."""
    explore_seconds: float
    """Wall time of the exploration."""
    learn_seconds: float
    """Wall time of the learning (pipeline fit)."""
    simulated_seconds: float = field(default=0.0)
    """Simulated time spent exploring."""


def _error_over_rows(error: Callable[..., Any]) -> Callable[[np.ndarray], np.ndarray]:
    return lambda O: np.asarray(error(O), dtype=float)  # noqa: E741


def learn_skill(
    traces: Traces,
    error: Callable[..., Any],
    *,
    name: str,
    learner: SkillLearner,
    goal_error: float | None,
    patience: int,
    error_name: str | None = None,
) -> tuple[LearnedSkill, SkillLearner]:
    """Fit ``learner`` on ``traces`` with the vectorised ``error`` and wrap the skill.

    A learner whose situation names :data:`WAY_FIELDS` gets them appended to the traces
    (:func:`with_way_columns`) if the traces do not have them.
    """
    if set(WAY_FIELDS) & set(learner.situation or ()) - set(traces.obs_names):
        traces = with_way_columns(traces)
    learner.fit(traces, _error_over_rows(error))
    skill = learner.to_skill(
        name, error, goal_error=goal_error, patience=patience,
        error_name=error_name or getattr(error, "__name__", None),
    )
    return skill, learner


APPROACH_BALL_SITUATION = ("v", "omega", "x_b", "y_b", "w_b")
"""Situation columns of approach ball: what moves the ball in the image (platform, lift
and paddles do not -- "actuators that don't influence the effect can be ignored")."""
APPROACH_CHARGER_SITUATION = ("v", "omega", "d_c", "theta_c")
"""Situation columns of approach charger (straight at the charger)."""
APPROACH_CHARGER_WAY_SITUATION = ("v", "omega", "theta_w")
"""Situation columns of approach charger round the platform: the first bearing of the way
(:func:`~sporadic.skills.errors.way_to_charger`). Its length is left out: with it, the
turn's dependence on the bearing was lost in the PCA on some exploration seeds (learning
seeds 1-4, 2,000 traces: from behind the platform 0.85, 0.00, 0.95, 0.75 with it, 0.80,
0.65, 0.85, 0.75 without; from random starts 0.96-1.00 either way)."""


def with_way_columns(traces: Traces) -> Traces:
    """``traces`` (10 observation columns) with the :data:`WAY_FIELDS` columns appended."""
    if tuple(traces.obs_names) != OBS_ALL_FIELDS:
        raise ValueError(
            f"traces need the 10 observation fields {OBS_ALL_FIELDS}; got {traces.obs_names}"
        )
    return Traces(
        traces.A, traces.I, np.hstack([traces.O, way_columns(traces.O)]), traces.lengths,
        act_names=traces.act_names, obs_names=(*traces.obs_names, *WAY_FIELDS),
        action_kind=traces.action_kind,
    )


def _learn(
    world: World | None, n_traces: int, config: ExplorationConfig, error, *, name: str,
    situation: Sequence[str], rng, progress: bool, goal_error: float, patience: int,
    learner_kwargs: dict[str, Any],
) -> LearnedResult:
    world = World() if world is None else world
    gen = check_random_state(rng, "rng")
    t0 = time.perf_counter()
    traces = explore(world, n_traces, config=config, rng=gen, progress=progress)
    t1 = time.perf_counter()
    kwargs = {"situation": situation, "cluster_threshold": 0.75, "random_state": gen}
    kwargs.update(learner_kwargs)
    skill, learner = learn_skill(
        traces, error, name=name,
        learner=SkillLearner(**kwargs), goal_error=goal_error, patience=patience,
        error_name=name,
    )
    t2 = time.perf_counter()
    steps = int((traces.lengths - 1).sum())
    return LearnedResult(skill, learner, traces, t1 - t0, t2 - t1, steps * world.config.control_dt)


def learn_approach_ball(
    world: World | None = None,
    n_traces: int = 3000,
    *,
    rng: int | np.random.Generator | None = None,
    progress: bool = False,
    config: ExplorationConfig = APPROACH_BALL_EXPLORATION,
    goal_error: float = 0.1,
    patience: int = 30,
    **learner_kwargs: Any,
) -> LearnedResult:
    """Explore and learn the imitator's approach-ball skill from Eq. 1.

    ``learner_kwargs`` override the :class:`SkillLearner` hyperparameters (situation
    columns default to :data:`APPROACH_BALL_SITUATION`, ``cluster_threshold`` to 0.75,
    about the median nearest-neighbour distance of the z-scored trace attributes, so
    that clustering merges about a third of the traces). The skill ends at Eq. 1 error
    ``goal_error`` or after ``patience`` steps without improvement.
    """
    return _learn(
        world, n_traces, config, approach_ball_error, name="approach_ball",
        situation=APPROACH_BALL_SITUATION, rng=rng, progress=progress, goal_error=goal_error,
        patience=patience, learner_kwargs=learner_kwargs,
    )


def learn_approach_charger(
    world: World | None = None,
    n_traces: int = 3000,
    *,
    rng: int | np.random.Generator | None = None,
    progress: bool = False,
    config: ExplorationConfig = APPROACH_CHARGER_EXPLORATION,
    goal_error: float = 0.05,
    patience: int = 30,
    way_round: bool = True,
    **learner_kwargs: Any,
) -> LearnedResult:
    """Explore and learn the approach-charger skill from the error over the charger's way.

    As :func:`learn_approach_ball`, with ``min_improvement=0.3`` by default: only traces
    that lowered the error by 0.3 (about 0.3 m closer) are kept, since small improvements
    come from nearly any action here. With ``way_round`` (default) the error is
    :func:`~sporadic.skills.errors.approach_charger_way_error` and the situation
    :data:`APPROACH_CHARGER_WAY_SITUATION`: distance and bearing of the way to the
    charging spot round the platform (the straight line wherever the platform is not in
    the way); without it, :func:`~sporadic.skills.errors.approach_charger_error` over
    ``d_c, theta_c`` and :data:`APPROACH_CHARGER_SITUATION` (straight at the charger).
    """
    learner_kwargs = {"min_improvement": 0.3, **learner_kwargs}
    error = approach_charger_way_error if way_round else approach_charger_error
    situation = APPROACH_CHARGER_WAY_SITUATION if way_round else APPROACH_CHARGER_SITUATION
    return _learn(
        world, n_traces, config, error, name="approach_charger",
        situation=situation, rng=rng, progress=progress,
        goal_error=goal_error, patience=patience, learner_kwargs=learner_kwargs,
    )


# -------------------------------------------------------------------------- execution
@dataclass(frozen=True)
class Execution:
    """One run of a skill (:func:`execute`)."""

    success: bool
    """Whether ``success(obs)`` held at some step."""
    time: float
    """Simulated seconds until success, or until the run ended."""
    observations: np.ndarray
    """Perceptions (full vectors) from the start to the end, shape (T, 10)."""
    errors: np.ndarray
    """The skill's error at each of them, shape (T,)."""
    reason: str
    """``"success"``, ``"done"`` (the skill stopped), ``"timeout"``, ``"tipped"`` or
    ``"diverged"``."""


def execute(
    world: World,
    skill: Any,
    *,
    max_time: float = 30.0,
    success: Callable[[Any], bool] | None = None,
    robot: int = 0,
    stop_on_done: bool = True,
) -> Execution:
    """Run ``skill`` on robot ``robot`` from the world's current state.

    Parameters
    ----------
    world : World
        In the state to start from.
    skill : Skill
        Anything with the skill protocol (``start``, ``act``, ``done``, ``error``).
    max_time : float
        Simulated seconds at most.
    success : callable, optional
        ``success(obs) -> bool``; the run succeeds (and stops) the first time it holds.
    robot : int
        Index of the robot that runs the skill.
    stop_on_done : bool
        Stop when ``skill.done(obs)``.
    """
    dt = world.config.control_dt
    n_robots = world.config.n_robots
    obs = world.perceive(robot)
    skill.start(obs)
    Os, es = [obs.full_vector()], [skill.error(obs)]
    cmd = np.zeros((n_robots, 4))
    cmd[:, 2] = 1.0
    reason = "timeout"
    steps = 0
    ok = success is not None and success(obs)
    if ok:
        reason = "success"
    while not ok and steps * dt < max_time - 1e-9:
        cmd[robot] = skill.act(obs, world.actuator_values(robot))
        try:
            rep = world.step(cmd)
        except SimulationDiverged:
            reason = "diverged"
            break
        steps += 1
        obs = world.perceive(robot)
        Os.append(obs.full_vector())
        es.append(skill.error(obs))
        if rep.tipped[robot]:
            reason = "tipped"
            break
        if success is not None and success(obs):
            ok, reason = True, "success"
            break
        if stop_on_done and skill.done(obs):
            reason = "done"
            break
    return Execution(ok, steps * dt, np.array(Os), np.array(es, dtype=float), reason)


# ------------------------------------------------------------------ reaching the charger
REACH_STARTS = ("random", "behind_platform")
"""Starting situations of :func:`reach_charger`: the world's random starts, or a place
0.45-0.9 m beside the platform from which it lies between the robot and the charger
(where a robot stands after pushing a ball to the platform's far side)."""


@dataclass(frozen=True)
class Reach(Trials):
    """Outcome of :func:`reach_charger`, one entry per start.

    ``success``: the robot's centre came within ``dock_radius`` of the charger's.
    """

    reason: list[str]
    """How each run ended (:attr:`Execution.reason`)."""
    starts: np.ndarray
    """Starting pose (x, y, yaw) of each run, (n, 3)."""


def reach_charger(
    world: World,
    skill: Any,
    n: int,
    *,
    rng: int | np.random.Generator | None = None,
    starts: str = "random",
    max_time: float = 60.0,
    dock_radius: float = 0.35,
) -> Reach:
    """How often ``skill`` brings robot 0 onto the charging spot from ``n`` starts.

    Each run starts from a world reset (``starts``: one of :data:`REACH_STARTS`) and
    succeeds the first time ``d_c <= dock_radius`` (the spot's radius is 0.4 m), within
    ``max_time`` simulated seconds; it also ends when the skill is done, the robot tips
    over or the simulation diverges.

    Parameters
    ----------
    world : World
        Reset for every run.
    skill : Skill
        The approach-charger skill (learned, wrapped or handcrafted).
    n : int
        Number of runs.
    rng : int, Generator or None
        Seeds the starts.
    starts : {"random", "behind_platform"}
        Starting situations (:data:`REACH_STARTS`).
    max_time : float
        Simulated seconds per run at most.
    dock_radius : float
        Distance (m) of the robot's centre from the charger's that counts as arrived.
    """
    if int(n) != n or n < 1:
        raise ValueError(f"n must be a positive integer; got {n}")
    if starts not in REACH_STARTS:
        raise ValueError(f"starts must be one of {REACH_STARTS}; got {starts!r}")
    gen = check_random_state(rng, "rng")
    charger = np.asarray(world.config.charger_center, dtype=float)
    succ, times, reasons, poses = [], [], [], []
    for _ in range(int(n)):
        if starts == "random":
            world.reset(seed=gen)
        else:
            place_near_platform(world, gen, gap=(0.45, 0.9), behind_from=charger)
        poses.append(world.robot_pose(0))
        ex = execute(world, skill, max_time=max_time, success=lambda o: o.d_c <= dock_radius)
        succ.append(ex.success)
        times.append(ex.time)
        reasons.append(ex.reason)
    return Reach(np.array(succ, dtype=bool), np.array(times), reasons, np.array(poses))
