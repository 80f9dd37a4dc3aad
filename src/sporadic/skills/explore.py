"""Exploration in the world and learning the imitator's skills from it (Sec. 3.2).

Exploration (DESIGN.md Sec. 3, step 1): from varied starting situations the robot takes
random actions -- a change of its actuator values, held for a random time -- and records
the traces ``T = (A, [(I_0, O_0), ..., (I_t, O_t)])``: the measured actuator values and
perception before the action and after each control step it was held. Several actions are
chained per episode, so that later traces start while the robot is already moving (varied
``I_0``). Perception is recorded with all fields (``Observation.full_vector``, columns
:data:`~sporadic.world.perception.OBS_ALL_FIELDS`) so that any error function -- Eq. 1 over
the ball, or the charger error over ``d_c, theta_c`` -- can be evaluated on the traces.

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

from sporadic.skills.errors import approach_ball_error, approach_charger_error
from sporadic.skills.learned import LearnedSkill
from sporadic.skills.pipeline import SkillLearner
from sporadic.skills.traces import Traces
from sporadic.world import ACTUATOR_NAMES, SimulationDiverged, World
from sporadic.world.perception import OBS_ALL_FIELDS

__all__ = [
    "APPROACH_BALL_EXPLORATION",
    "APPROACH_CHARGER_EXPLORATION",
    "Execution",
    "ExplorationConfig",
    "LearnedResult",
    "ball_grippable",
    "execute",
    "explore",
    "learn_approach_ball",
    "learn_approach_charger",
    "learn_skill",
    "place_ball_in_view",
    "place_anywhere",
]

GRIP_WIDTH = 0.47
"""Ball image width at which a centred ball sits between the paddles (the handcrafted
ApproachBall's success test, :data:`sporadic.skills.handcrafted.GRIP_WIDTH`)."""
GRIP_CENTRED = 0.12
"""Largest |x_b| of a grippable ball (:data:`sporadic.skills.handcrafted.GRIP_CENTRED`)."""


def ball_grippable(obs: Any) -> bool:
    """The ball is centred and at gripping size (in view, ``w_b >= 0.47``, ``|x_b| <= 0.12``)."""
    return bool(obs.ball_in_view and obs.w_b >= GRIP_WIDTH and abs(obs.x_b) <= GRIP_CENTRED)


def _rng(seed: int | np.random.Generator | None) -> np.random.Generator:
    if isinstance(seed, np.random.Generator):
        return seed
    if seed is None or isinstance(seed, int | np.integer):
        return np.random.default_rng(seed)
    raise TypeError(f"rng must be an int, a numpy Generator or None; got {type(seed).__name__}")


# ---------------------------------------------------------------- starting situations
def _platform_gap(world: World, xy: np.ndarray) -> float:
    c = np.asarray(world.config.platform_center, dtype=float)
    q = np.abs(np.asarray(xy, dtype=float) - c) - 0.5 * world.config.platform_size
    return float(np.hypot(max(q[0], 0.0), max(q[1], 0.0)))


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
        if np.any(np.abs(ball) > half - 0.4) or _platform_gap(world, ball) < 0.4:
            continue
        world.reset(seed=rng, robot_poses=[[x, y, yaw]], ball_positions=[ball])
        if world.perceive(0).ball_in_view:
            return
    raise RuntimeError(f"could not place a visible ball in {max_tries} tries; widen distance")


def place_anywhere(world: World, rng: np.random.Generator) -> None:
    """Reset ``world`` with the robot and the ball at random places (the world's sampler)."""
    world.reset(seed=rng)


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


APPROACH_BALL_EXPLORATION = ExplorationConfig(
    command_low=(-0.3, -1.5, 1.0, 0.0), command_high=(0.8, 1.5, 1.0, 0.0),
)
"""Approach ball: drive and turn at random with the paddles open and the lift down (the
ball must end up between open paddles)."""

APPROACH_CHARGER_EXPLORATION = ExplorationConfig(
    command_low=(0.0, -1.5, 1.0, 0.0), command_high=(0.8, 1.5, 1.0, 0.0), hold=(0.5, 3.0),
    actions_per_episode=6, start="anywhere", stop_when_ball_lost=False,
)
"""Approach charger: drive forward and turn at random from anywhere on the field. Without
reversing, a trace facing away from the charger improves only by turning towards it (with
reversing, backing up improves too, and the mean improving action does neither well)."""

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
    h0, h1 = config.hold
    if not 0 < h0 <= h1:
        raise ValueError(f"hold must be a range 0 < low <= high (s); got {config.hold}")
    gen = _rng(rng)
    dt = world.config.control_dt
    n_robots = world.config.n_robots
    A_list: list[np.ndarray] = []
    I_list: list[np.ndarray] = []
    O_list: list[np.ndarray] = []

    def start_episode() -> None:
        if config.start == "ball_in_view":
            place_ball_in_view(world, gen, distance=config.ball_distance)
        else:
            place_anywhere(world, gen)

    from rich.progress import Progress

    with Progress(disable=not progress, transient=True) as bar:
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
    """Fit ``learner`` on ``traces`` with the vectorised ``error`` and wrap the skill."""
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
"""Situation columns of approach charger."""


def _learn(
    world: World | None, n_traces: int, config: ExplorationConfig, error, *, name: str,
    situation: Sequence[str], rng, progress: bool, goal_error: float, patience: int,
    learner_kwargs: dict[str, Any],
) -> LearnedResult:
    world = World() if world is None else world
    gen = _rng(rng)
    t0 = time.perf_counter()
    traces = explore(world, n_traces, config=config, rng=gen, progress=progress)
    t1 = time.perf_counter()
    kwargs = {"situation": situation, "cluster_threshold": 0.75, "random_state": gen}
    kwargs.update(learner_kwargs)
    skill, learner = learn_skill(
        traces, error, name=name, learner=SkillLearner(**kwargs), goal_error=goal_error,
        patience=patience, error_name=name,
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
    **learner_kwargs: Any,
) -> LearnedResult:
    """Explore and learn the approach-charger skill from the error over ``d_c, theta_c``.

    As :func:`learn_approach_ball`, with :data:`APPROACH_CHARGER_SITUATION` and
    ``min_improvement=0.3`` by default: only traces that lowered the error by 0.3 (about
    0.3 m closer) are kept, since small improvements come from nearly any action here.
    """
    learner_kwargs = {"min_improvement": 0.3, **learner_kwargs}
    return _learn(
        world, n_traces, config, approach_charger_error, name="approach_charger",
        situation=APPROACH_CHARGER_SITUATION, rng=rng, progress=progress,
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
