r"""Guided exploration: explore a gap from its start condition and learn its skill (Sec. 6).

:class:`GapExplorer` reaches the gap's start condition (:func:`reach_start`, with the
imitator's own skills along the path :math:`\Gamma` explained), rests with the gripper open,
then tries one random action over *all* actuators held for a random time, recorded as a
trace with the exploration goal's error (:mod:`sporadic.imitation.gaps`);
:func:`learn_gap_skill` fits the skill pipeline (:class:`~sporadic.skills.SkillLearner`:
cut, cluster, PCA, polynomial) on those traces. :class:`UnguidedExplorer` and
:func:`learn_unguided_skill` are the baseline without hints: tries from where the agent's
own strategy takes it, and only a delivery telling a good trace from a bad one.
"""

from __future__ import annotations

import numbers
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from sporadic.imitation.gaps import (
    _IDX10,
    FIELD_RESOLUTION,
    GOAL_THRESHOLD,
    ExplorationGoal,
    StartCondition,
    moved_dimensions,
)
from sporadic.rng import check_random_state
from sporadic.skills.wrappers import REST_MAX, FromRest, gripper_at_rest
from sporadic.world import OBS_FIELDS, Observation
from sporadic.world.perception import OBS_ALL_FIELDS

if TYPE_CHECKING:
    from sporadic.strategy.agent import Agent

__all__ = [
    "ExplorationBatch",
    "GapExplorationConfig",
    "GapExplorer",
    "GapSkillFit",
    "UnguidedExplorer",
    "learn_gap_skill",
    "learn_unguided_skill",
    "own_moved_dimensions",
    "reach_start",
]


# =========================================================================== exploration
@dataclass(frozen=True)
class GapExplorationConfig:
    """How the imitator explores, guided or not (the same rules for both).

    An action ``A`` is a change of the actuator values applied at every control step,
    ``command_t = I_t + A`` with ``I_t`` the measured actuator values -- exactly how a
    :class:`~sporadic.skills.LearnedSkill` with delta actions applies the action it
    computes, so that what is learned is what will be executed. It is drawn uniformly in
    ``[delta_low, delta_high]`` over all four actuators and held for a random time.
    """

    delta_low: tuple[float, float, float, float] = (-0.02, -0.06, -0.6, -0.03)
    """Lowest change per control step of (v m/s, omega rad/s, paddle, lift m): at most
    0.2 m/s^2 and 0.6 rad/s^2 of ramp for the wheels, a paddle or lift change per step
    that the servos can follow or saturate."""
    delta_high: tuple[float, float, float, float] = (0.02, 0.06, 0.6, 0.03)
    """Highest change per control step, same order."""
    hold: tuple[float, float] = (1.0, 3.0)
    """Range (s) of the time an action is held, uniform."""
    actions_per_try: int = 1
    """Actions chained in one try (later ones start from where the earlier ones left)."""
    tries_per_episode: int = 8
    """Tries before the world is reset to a new random situation."""
    rest_time: float = 0.5
    """Least seconds between tries with the gripper at rest (paddles open, lift down,
    standing), the posture the imitator's skills start from; the rest goes on until the
    gripper is there (at most :data:`REST_MAX` s)."""
    reach_time: float = 20.0
    """Simulated seconds a skill of the path may run to reach the start condition."""

    def __post_init__(self) -> None:
        lo, hi = np.asarray(self.delta_low, float), np.asarray(self.delta_high, float)
        if lo.shape != (4,) or hi.shape != (4,) or np.any(lo > hi) or not np.all(np.isfinite(lo)):
            raise ValueError(
                f"delta_low and delta_high need 4 finite values each with low <= high; got "
                f"{self.delta_low}, {self.delta_high}"
            )
        if not 0 < self.hold[0] <= self.hold[1]:
            raise ValueError(f"hold must be a range 0 < low <= high (s); got {self.hold}")
        for name in ("actions_per_try", "tries_per_episode"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"{name} must be an int >= 1; got {v!r}")
        if self.rest_time < 0 or self.reach_time <= 0:
            raise ValueError(
                f"rest_time must be >= 0 and reach_time > 0 (s); got {self.rest_time}, "
                f"{self.reach_time}"
            )


@dataclass(frozen=True)
class ExplorationBatch:
    """What one call of :meth:`GapExplorer.run` (or :meth:`UnguidedExplorer.run`) did.

    Attributes
    ----------
    traces : Traces or None
        The recorded traces (None if none was recorded).
    errors : ndarray of shape (sum(lengths),) or None
        The error of every step of ``traces`` (unguided: 1 until a delivery, then 0).
    seconds : float
        Simulated seconds spent, all of it: reaching the start, resting, acting.
    reach_seconds : float
        The part spent reaching start situations.
    n_tries, n_reached : int
        Tries, and tries in which the start condition was reached.
    """

    traces: Any
    errors: np.ndarray | None
    seconds: float
    reach_seconds: float
    n_tries: int
    n_reached: int

    @property
    def n_traces(self) -> int:
        """Number of traces recorded."""
        return 0 if self.traces is None else self.traces.n_traces


def _default_reset(world: Any, rng: np.random.Generator) -> None:
    world.reset(seed=rng)


def own_moved_dimensions(
    agent: Agent,
    seconds: float = 120.0,
    seed: int | np.random.Generator | None = None,
    *,
    reset: Any = None,
    threshold: float = GOAL_THRESHOLD,
) -> tuple[str, ...]:
    """Fields the imitator's own skills move, from its own runs (not from the demonstration).

    Each of the agent's skills in turn runs from a fresh start (``reset(world, rng)``,
    default ``world.reset(seed=rng)``) by :func:`sporadic.skills.execute` for at most 30 s,
    round after round, until ``seconds`` (simulated) are spent; nothing is learned. A field
    is moved when within some run its 5 %-95 % range exceeds ``threshold`` times the
    field's resolution :data:`FIELD_RESOLUTION` (its own perception is noise-free).

    Every skill is run, rather than the agent's greedy strategy followed: a strategy from a
    short life may never choose a skill where it works (measured: the paper experiment's
    imitator, 2 regions, greedily chose approach goal whenever a ball was in view, so in
    120 s its approach ball never saw a ball and ``x_b, w_b`` counted as not moved by its
    own skills).

    Returns
    -------
    tuple of str
        In :data:`~sporadic.world.OBS_FIELDS` order.
    """
    from sporadic.skills.explore import execute

    rng = check_random_state(seed)
    reset = _default_reset if reset is None else reset
    floor = np.array([FIELD_RESOLUTION[n] for n in OBS_FIELDS])
    runs: list[np.ndarray] = []
    spent = 0.0
    k = 0
    while spent < seconds:
        reset(agent.world, rng)
        skill = agent.skills[k % len(agent.skills)]
        k += 1
        ex = execute(agent.world, skill, max_time=30.0, robot=agent.robot)
        runs.append(ex.observations[:, [_IDX10[n] for n in OBS_FIELDS]])
        spent += max(ex.time, agent.dt)
    o = np.concatenate(runs)
    bounds = np.cumsum([0] + [r.shape[0] for r in runs])
    spans = [(int(a), int(b) - 1) for a, b in zip(bounds[:-1], bounds[1:], strict=True)]
    return moved_dimensions(o, spans, scale=floor, threshold=threshold)


class _Recorder:
    """Random held actions in a world, recorded as traces (the shared core of both explorers)."""

    def __init__(self, world: Any, config: GapExplorationConfig, rng: np.random.Generator,
                 robot: int) -> None:
        if not isinstance(config, GapExplorationConfig):
            raise TypeError(f"config must be a GapExplorationConfig; got {type(config).__name__}")
        self.world, self.config, self.rng, self.robot = world, config, rng, robot
        self.lo = np.asarray(config.delta_low, dtype=np.float64)
        self.hi = np.asarray(config.delta_high, dtype=np.float64)
        self.dt = float(world.config.control_dt)
        self.cmd = np.zeros((world.n_robots, 4))
        self.cmd[:, 2] = 1.0
        self.A: list[np.ndarray] = []
        self.I: list[np.ndarray] = []
        self.O: list[np.ndarray] = []
        self.deliveries: list[np.ndarray] = []

    def step(self, command: np.ndarray) -> tuple[bool, int]:
        """One control step; (ok, deliveries credited to the robot). ok False: tipped/diverged."""
        from sporadic.world import SimulationDiverged

        self.cmd[self.robot] = command
        try:
            rep = self.world.step(self.cmd)
        except SimulationDiverged:
            return False, 0
        if rep.tipped[self.robot]:
            return False, 0
        return True, sum(1 for _, r in rep.deliveries if r == self.robot)

    def rest(self, seconds: float) -> tuple[bool, int]:
        """Stand with the gripper at rest for ``seconds``, and on until it is; (ok, steps).

        The rest posture (stopped, paddles open, lift down) is held at least ``seconds``
        and at most :data:`REST_MAX` s, until the measured paddles are open and the lift is
        down (:data:`REST_PADDLE`, :data:`REST_LIFT`): the imitator's skills keep the
        gripper where they find it, so a try must not start with a raised lift.
        """
        n_min = int(round(seconds / self.dt))
        n_max = max(n_min, int(round(REST_MAX / self.dt)))
        for k in range(n_max):
            ok, _ = self.step(np.array([0.0, 0.0, 1.0, 0.0]))
            if not ok:
                return False, k + 1
            if k + 1 >= n_min:
                a = self.world.actuator_values(self.robot)
                if gripper_at_rest(a) and abs(a[0]) < 0.05:
                    return True, k + 1
        return True, n_max

    def action(self) -> tuple[bool, int]:
        """One random held action, recorded; (ok, steps). A failed trace is dropped."""
        w, i = self.world, self.robot
        A = self.rng.uniform(self.lo, self.hi)
        n = max(1, int(round(self.rng.uniform(*self.config.hold) / self.dt)))
        Is, Os, got = [w.actuator_values(i)], [w.perceive(i).full_vector()], [0]
        for k in range(n):
            ok, delivered = self.step(w.actuator_values(i) + A)
            if not ok:
                return False, k + 1
            Is.append(w.actuator_values(i))
            Os.append(w.perceive(i).full_vector())
            got.append(got[-1] + delivered)
        self.A.append(A)
        self.I.append(np.array(Is))
        self.O.append(np.array(Os))
        self.deliveries.append(np.array(got))
        return True, n

    def take(self) -> tuple[Any, np.ndarray | None]:
        """The traces recorded since the last call, and their delivery counts per step."""
        from sporadic.skills.traces import Traces
        from sporadic.world import ACTUATOR_NAMES

        if not self.A:
            return None, None
        tr = Traces.from_list(
            list(zip(self.A, self.I, self.O, strict=True)),
            act_names=ACTUATOR_NAMES, obs_names=OBS_ALL_FIELDS, action_kind="delta",
        )
        got = np.concatenate(self.deliveries)
        self.A, self.I, self.O, self.deliveries = [], [], [], []
        return tr, got


def reach_start(world: Any, path: Sequence[Any], start: StartCondition, *,
                max_time: float = 20.0, robot: int = 0,
                candidates: Sequence[Any] | None = None) -> tuple[bool, float]:
    r"""Reach a start condition with the imitator's own skills; (reached, simulated s).

    The skill of ``candidates`` (default: the path's; the experiment gives all the
    imitator's skills, since :math:`\Gamma` may have explained the demonstrator's last
    stretch before the gap by another skill) whose own error is lowest at :math:`o_a` --
    the one whose work ends where the gap began -- runs first (by
    :func:`sporadic.skills.execute`, until it ends by its own rule: its goal reached or its
    progress stalled; or ``max_time``); if
    the start condition does not hold then, the whole path runs from its first skill, that
    skill given one more run at the end, the condition checked after each. The skills run
    to their own end rather than stopping the moment the start condition holds (a start
    that holds before any skill ran, e.g. after a try that left the ball between the
    paddles, is taken as it is), because that condition is read off a noisy view of
    another robot: it says roughly where the gap began, the skill says precisely where its
    own work ends (for approach ball: the ball between the open paddles). The
    demonstrator's whole path is not replayed first: the imitator starts elsewhere, and
    another skill of the path (approach goal, where the demonstrator turned to the
    platform before it lifted) takes it away from the start (measured on the random
    starts of seeds 5 and 7: replaying the path first reached the start in 1 of 8, the
    lowest-error skill first in 8 of 8 for seed 7).

    Parameters
    ----------
    world : World
        In the situation to start from.
    path : sequence of Skill
        The skills :math:`\Gamma` explained before the gap (non-empty).
    start : StartCondition
        Where the gap began.
    max_time : float
        Simulated seconds each skill may run.
    robot : int
        The robot that runs them.
    candidates : sequence of Skill, optional
        Skills to choose the first one from.
    """
    from sporadic.skills.explore import execute

    spent = 0.0
    now = world.perceive(robot)
    if start.matches(now):
        return True, spent
    first = _closest_skill(list(path) if candidates is None else list(candidates), start, now)
    for skill in [first, *path, first] if len(path) > 1 else [first, first]:
        ex = execute(world, skill, max_time=max_time, robot=robot)
        spent += ex.time
        if ex.reason in ("tipped", "diverged"):
            return False, spent
        if start.matches(world.perceive(robot)):
            return True, spent
    return False, spent


def _closest_skill(skills: Sequence[Any], start: StartCondition, now: Any) -> Any:
    """The skill of ``skills`` with the lowest error at the start's :math:`o_a` (first if tied).

    :math:`o_a` as an :class:`~sporadic.world.Observation`: the six fields of the paper's
    ``o`` from the start condition, the charger and battery as the robot perceives them
    ``now`` (the demonstrator's are not observed).
    """
    o = start.obs
    o_a = Observation(
        x_b=float(o[0]), y_b=float(o[1]), w_b=float(o[2]), h_b=float(o[3]), d_z=float(o[4]),
        theta_z=float(o[5]), ball_in_view=bool(o[2] > 0), d_c=float(now.d_c),
        theta_c=float(now.theta_c), battery=float(now.battery),
    )
    errors = [float(sk.error(o_a)) for sk in skills]
    return skills[int(np.argmin(errors))]


class _Explorer:
    """The tries both explorers make (see :class:`GapExplorer`).

    A try: after the first try of an episode rest for ``rest_time``; approach (reach the
    start condition, or follow the strategy); then ``actions_per_try`` random actions, each
    recorded as a trace. A new episode (``reset(world, rng)``) after ``tries_per_episode``
    tries, a failed approach, a tipped robot or a diverged simulation.
    """

    config: GapExplorationConfig
    reset: Any
    _rec: _Recorder
    _tries_in_episode: int

    def _explore(self, n_tries: int, world: Any, approach: Callable[[], tuple[bool, float]]
                 ) -> tuple[float, float, int]:
        """Make ``n_tries`` tries; (seconds spent, of them approaching, tries approached)."""
        if isinstance(n_tries, bool) or not isinstance(n_tries, numbers.Integral) or n_tries < 1:
            raise ValueError(f"n_tries must be an int >= 1; got {n_tries!r}")
        rec, cfg, dt = self._rec, self.config, self._rec.dt
        seconds = reach = 0.0
        reached = 0
        for _ in range(int(n_tries)):
            if self._tries_in_episode >= cfg.tries_per_episode:
                self.reset(world, rec.rng)
                self._tries_in_episode = 0
            elif cfg.rest_time > 0:
                ok, n = rec.rest(cfg.rest_time)
                seconds += n * dt
                if not ok:
                    self._tries_in_episode = cfg.tries_per_episode
                    continue
            self._tries_in_episode += 1
            ok, spent = approach()
            seconds += spent
            reach += spent
            if not ok:
                self._tries_in_episode = cfg.tries_per_episode
                continue
            reached += 1
            for _ in range(cfg.actions_per_try):
                ok, n = rec.action()
                seconds += n * dt
                if not ok:
                    self._tries_in_episode = cfg.tries_per_episode
                    break
        return seconds, reach, reached


class GapExplorer(_Explorer):
    """Guided exploration of one gap: reach its start condition, then act at random there.

    A *try*: (after the first try of an episode) rest for ``rest_time``; if the start
    condition does not hold, reach it with the path's skills (:func:`reach_start`); then
    ``actions_per_try`` random actions, each recorded
    as a trace. After ``tries_per_episode`` tries, or a failed reach, a tipped robot or a
    diverged simulation, the world is reset to a new random situation
    (``World.reset(seed=rng)``).

    Parameters
    ----------
    world : World
        Robot ``robot`` explores (the world is reset by the explorer).
    path : sequence of Skill
        The imitator's skills that lead to the start (:attr:`GapHint.path`).
    start : StartCondition
    config : GapExplorationConfig
    rng : int, Generator or None
    robot : int
    reset : callable, optional
        ``reset(world, rng)`` starts a new episode; default ``world.reset(seed=rng)``
        (random starts), e.g. :func:`sporadic.skills.explore.place_ball_in_view` for an
        imitator whose life starts with the ball in view.
    candidates : sequence of Skill, optional
        Skills :func:`reach_start` may start with (default: the path's).

    Notes
    -----
    This is an adapter over the trace format of :mod:`sporadic.skills.explore`, which
    resets the world to its own start situations in every episode and holds a command
    ``I_0 + A`` fixed; here the start is reached by skills and the action is re-applied
    to the measured actuator values at every step (see :class:`GapExplorationConfig`).
    """

    def __init__(
        self,
        world: Any,
        path: Sequence[Any],
        start: StartCondition,
        *,
        config: GapExplorationConfig | None = None,
        rng: int | np.random.Generator | None = None,
        robot: int = 0,
        reset: Any = None,
        candidates: Sequence[Any] | None = None,
    ) -> None:
        if not isinstance(start, StartCondition):
            raise TypeError(f"start must be a StartCondition; got {type(start).__name__}")
        path = list(path)
        if not path:
            raise ValueError(
                "path is empty: give the skills that lead to the start condition (GapHint.path "
                "mapped to skill objects); with no explained step before the gap, use the "
                "imitator's first skill"
            )
        self.path = path
        self.candidates = None if candidates is None else list(candidates)
        self.start = start
        self.config = GapExplorationConfig() if config is None else config
        self._rec = _Recorder(world, self.config, check_random_state(rng, "rng"), robot)
        self.world, self.robot = world, robot
        self.reset = _default_reset if reset is None else reset
        self._tries_in_episode = self.config.tries_per_episode  # forces a reset first

    def _reach(self) -> tuple[bool, float]:
        return reach_start(self.world, self.path, self.start,
                           max_time=self.config.reach_time, robot=self.robot,
                           candidates=self.candidates)

    def run(self, n_tries: int) -> ExplorationBatch:
        """Explore for ``n_tries`` tries; returns the traces and what it cost."""
        seconds, reach, reached = self._explore(n_tries, self.world, self._reach)
        traces, _ = self._rec.take()
        return ExplorationBatch(traces, None, seconds, reach, int(n_tries), reached)


# ============================================================================== learning
@dataclass(frozen=True)
class GapSkillFit:
    """A skill learned for a gap, with its learner (:func:`learn_gap_skill`).

    Attributes
    ----------
    skill : LearnedSkill
    learner : SkillLearner
        The fitted pipeline (kept traces, clusters, PCA, degrees).
    n_improving : int
        Traces that improved the goal's error by at least ``min_improvement``.
    """

    skill: Any
    learner: Any
    n_improving: int


def learn_gap_skill(
    traces: Any,
    goal: ExplorationGoal,
    *,
    name: str | None = None,
    errors: np.ndarray | None = None,
    situation: Sequence[str] | None = None,
    config: GapExplorationConfig | None = None,
    min_improvement: float = 0.5,
    goal_error: float = 0.1,
    patience: int = 15,
    random_state: int | np.random.Generator | None = None,
    min_traces: int = 3,
    **learner_kwargs: Any,
) -> GapSkillFit | None:
    """Learn a skill for a gap with the pipeline of Sec. 3.2 on the goal's error.

    The :class:`~sporadic.skills.SkillLearner` cuts every trace at its lowest goal error,
    drops those that improve by less than ``min_improvement`` (in goal-error units: 0.5 is
    half of the way from :math:`o_a` to :math:`o_b`), clusters with average linkage, runs PCA
    on the situation and fits the polynomials; the result is wrapped as a
    :class:`~sporadic.skills.LearnedSkill` that ends at ``goal_error`` or after
    ``patience`` steps without progress. The highest degree tried grows with the evidence:
    0 (the representatives' mean action) below 8 improving traces, 1 below 20, else 2 --
    with fewer representatives than coefficients the held-out test of Fig. 2 cannot judge
    a polynomial.

    Parameters
    ----------
    traces : Traces
        Exploration traces (perception with all fields, ``OBS_ALL_FIELDS``).
    goal : ExplorationGoal
        Its error drives the cut (unless ``errors`` are given).
    name : str, optional
        Skill name; default ``"learned_" + "_".join(goal.dims)``.
    errors : ndarray of shape (sum(lengths),), optional
        Per-step errors to cut by instead of the goal's (the unguided baseline's reward).
    situation : sequence of str, optional
        Situation columns; default all actuators and the goal's fields.
    config : GapExplorationConfig, optional
        The exploration's action ranges: the degree search stops below a held-out error of
        a quarter of each actuator's half range (default ``GapExplorationConfig()``).
    min_improvement, goal_error, patience :
        See above.
    random_state : int, Generator or None
        Seed of the held-out split.
    min_traces : int
        Improving traces needed before a skill is learned (at least 2: one is held out).
    **learner_kwargs :
        Override other :class:`~sporadic.skills.SkillLearner` arguments.

    Returns
    -------
    GapSkillFit or None
        None while fewer than ``min_traces`` traces improve enough (explore more).
    """
    from sporadic.skills.pipeline import SkillLearner, segment_argmin
    from sporadic.world import ACTUATOR_NAMES

    if not isinstance(goal, ExplorationGoal):
        raise TypeError(f"goal must be an ExplorationGoal; got {type(goal).__name__}")
    if traces is None:
        return None
    cfg = GapExplorationConfig() if config is None else config
    e = goal.error(traces.O) if errors is None else np.asarray(errors, dtype=np.float64)
    best = segment_argmin(e, traces.lengths)
    first = traces.offsets[:-1]
    n_improving = int(np.sum(e[first] - e[first + best] > min_improvement))
    if n_improving < max(2, int(min_traces)):
        return None
    half = 0.5 * (np.asarray(cfg.delta_high) - np.asarray(cfg.delta_low))
    # a polynomial needs more representatives than coefficients to be tested on held-out
    # ones: with a handful of good traces only their mean (degree 0) is supported
    max_degree = 0 if n_improving < 8 else (1 if n_improving < 20 else 2)
    kwargs: dict[str, Any] = {
        "variance": 0.95,
        "error_threshold": np.maximum(0.25 * half, 1e-6).tolist(),
        "max_degree": max_degree,
        "cluster_threshold": 0.5,
        "situation": tuple(situation) if situation is not None else (*ACTUATOR_NAMES, *goal.dims),
        "min_improvement": float(min_improvement),
        "random_state": random_state,
    }
    kwargs.update(learner_kwargs)
    learner = SkillLearner(**kwargs)
    try:
        learner.fit(traces, e)
    except ValueError:
        return None
    skill = learner.to_skill(
        name or "learned_" + "_".join(goal.dims), goal, goal_error=goal_error,
        patience=patience, error_name=goal.name,
    )
    return GapSkillFit(FromRest(skill), learner, n_improving)


# ================================================================ the unguided baseline
def _no_goal_error(obs: Any) -> Any:
    """Error of a skill learned without a goal: constant 1 (nothing to see in ``o``)."""
    if isinstance(obs, Observation):
        return 1.0
    a = np.asarray(obs, dtype=np.float64)
    return np.ones(a.shape[:-1]) if a.ndim > 1 else 1.0


class UnguidedExplorer(_Explorer):
    """The baseline: the same explorer without hints.

    A *try*: follow the imitator's own strategy (greedy skill choices, each skill run by
    :func:`sporadic.skills.execute`) for a random time drawn uniformly from
    ``follow_time``, so that tries start from random situations along its own strategy's
    trajectories; then ``actions_per_try`` random actions over all actuators, recorded
    as traces, exactly as :class:`GapExplorer` does. Resting between tries, episodes of
    ``tries_per_episode`` tries and world resets follow the same rules. The only signal
    is the task drive's: a trace is "improving" only if a ball was delivered onto the
    platform during it (:attr:`ExplorationBatch.errors` is 1 before and 0 after a delivery).

    Parameters
    ----------
    agent : Agent
        The imitator (its world, skills and strategy; only its choices are used).
    config : GapExplorationConfig
    rng : int, Generator or None
    follow_time : (float, float)
        Range (s) of the time the strategy is followed before a try.
    reset : callable, optional
        ``reset(world, rng)`` starts a new episode (see :class:`GapExplorer`).
    """

    def __init__(
        self,
        agent: Agent,
        *,
        config: GapExplorationConfig | None = None,
        rng: int | np.random.Generator | None = None,
        follow_time: tuple[float, float] = (0.0, 30.0),
        reset: Any = None,
    ) -> None:
        self.agent = agent
        self.reset = _default_reset if reset is None else reset
        self.config = GapExplorationConfig() if config is None else config
        if not 0 <= follow_time[0] <= follow_time[1]:
            raise ValueError(
                f"follow_time must be a range 0 <= low <= high (s); got {follow_time}"
            )
        self.follow_time = follow_time
        self._rec = _Recorder(agent.world, self.config, check_random_state(rng, "rng"), agent.robot)
        self._tries_in_episode = self.config.tries_per_episode

    def _follow(self, seconds: float) -> tuple[bool, float]:
        from sporadic.skills.explore import execute

        ag, spent = self.agent, 0.0
        while spent < seconds - 1e-9:
            b, _ = ag.choose(explore=False)
            ex = execute(ag.world, ag.skills[b], max_time=seconds - spent, robot=ag.robot)
            spent += max(ex.time, ag.dt)
            if ex.reason in ("tipped", "diverged"):
                return False, spent
        return True, spent

    def run(self, n_tries: int) -> ExplorationBatch:
        """Explore for ``n_tries`` tries; returns the traces, their reward errors and the cost."""
        rng = self._rec.rng
        seconds, reach, _ = self._explore(
            n_tries, self.agent.world, lambda: self._follow(float(rng.uniform(*self.follow_time))))
        traces, got = self._rec.take()
        errors = None if got is None else np.where(got > 0, 0.0, 1.0)
        return ExplorationBatch(traces, errors, seconds, reach, int(n_tries), int(n_tries))


def learn_unguided_skill(
    traces: Any,
    errors: np.ndarray,
    *,
    name: str = "learned_task",
    config: GapExplorationConfig | None = None,
    random_state: int | np.random.Generator | None = None,
) -> GapSkillFit | None:
    """The unguided learner's skill: the pipeline on the task reward (:class:`UnguidedExplorer`).

    The situation is every actuator and every field of the paper's o; a trace counts as
    improving when a delivery happened during it. Returns None while fewer than two did.
    """
    from sporadic.world import ACTUATOR_NAMES

    if traces is None:
        return None
    fit = learn_gap_skill(
        traces,
        _UNGUIDED_GOAL,
        name=name,
        errors=errors,
        situation=(*ACTUATOR_NAMES, *OBS_FIELDS),
        config=config,
        min_improvement=0.5,
        random_state=random_state,
        min_traces=2,
    )
    if fit is None:
        return None
    skill = fit.learner.to_skill(name, _no_goal_error, goal_error=None, patience=10,
                                 error_name="task_reward")
    return GapSkillFit(FromRest(skill), fit.learner, fit.n_improving)


_UNGUIDED_GOAL = ExplorationGoal(
    dims=("h_b",), target=np.zeros(1), origin=np.ones(1), span=np.ones(1),
    change=np.zeros(len(OBS_FIELDS)), scale=np.ones(len(OBS_FIELDS)),
)
