"""What an agent perceives of its state, what it is rewarded for, what ends its runs.

The rules an :class:`~sporadic.strategy.Agent` lives by, apart from the agent:

* the **region vector** (:func:`region_vector`), by default the fields :data:`REGION_FIELDS`:

  ============  ==========  ===============================================================
  field         range       why the strategy needs it
  ============  ==========  ===============================================================
  ball_in_view  0 / 1       searching or not (``x_b, y_b, w_b`` are 0 when no ball is seen)
  w_b           0 .. 0.5    how close the ball is (about 0.47 when it sits in the mouth)
  d_z           0 .. 10 m   how far the platform is (where the task ends)
  d_c           0 .. 10 m   how far the charging spot is (what a recharge costs)
  battery       0 .. 0.6    the energy drive's state (its range is half the charge, so that
                            low levels, where decisions change, are resolved more finely)
  ============  ==========  ===============================================================

  Each field is normalised by its range (:data:`REGION_RANGES`, through
  :meth:`~sporadic.strategy.NearestNeighbourAbstraction.from_ranges`), so that a step of
  one unit means "the whole range" in every dimension. Bearings are left out: they wrap
  at +-pi, which a Euclidean nearest neighbour would misread, and the skills steer by
  them themselves;
* the **rewards** per drive of one control step (:class:`RewardRule`), summed over the
  control steps of a run:

  * task: ``delivery`` (+1) for each ball that came to rest on the platform, and the shaping
    ``edge`` (+0.5) when a ball on the floor comes within ``edge_gap`` of the platform's
    side (its surface to the platform's footprint, horizontally): without a lift this is
    the best the imitator can do, and it is where a lift would be needed next. In a world of
    several robots a ball at the edge is everyone's event (who pushed it is not known).
  * energy: the change of the battery in the step (charge gained minus energy spent, in
    full charges), minus ``low_battery_cost * max(0, 1 - b / low_battery)`` per second of
    running on a battery below ``low_battery`` (discomfort, so that the value of a low
    battery falls steadily rather than only at the brink), minus ``empty_penalty`` when the
    battery runs empty.
* the **exploration** while learning (:class:`ExplorationRule`);
* the **task** (:class:`Task`): which events end a skill run, and the episode with it, and
  which of them count as the task done. :data:`EDGE_TASK` is the imitator's task while it
  cannot lift (a ball at the platform's edge), :data:`DELIVERY_TASK` the demonstrator's
  (a ball onto the platform).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from sporadic.world import BALL_RADIUS, Observation, World

__all__ = [
    "CHOICE_KINDS",
    "DELIVERY_TASK",
    "EDGE_TASK",
    "END_REASONS",
    "EVENTS",
    "REGION_FIELDS",
    "REGION_RANGES",
    "ExplorationRule",
    "RewardRule",
    "Task",
    "ball_edge_gaps",
    "region_vector",
]

#: Observation fields of the default region vector (see the module docstring).
REGION_FIELDS = ("ball_in_view", "w_b", "d_z", "d_c", "battery")

#: Normalisation range (low, high) of every field that a region vector may use.
REGION_RANGES = {
    "x_b": (-1.0, 1.0),
    "y_b": (-1.0, 1.0),
    "w_b": (0.0, 0.5),
    "h_b": (0.0, 0.5),
    "d_z": (0.0, 10.0),
    "theta_z": (-math.pi, math.pi),
    "ball_in_view": (0.0, 1.0),
    "d_c": (0.0, 10.0),
    "theta_c": (-math.pi, math.pi),
    "battery": (0.0, 0.6),
}

def region_vector(obs: Observation, fields: Sequence[str] = REGION_FIELDS) -> np.ndarray:
    """The region vector of an observation: the named fields as floats.

    Parameters
    ----------
    obs : Observation
        The perception.
    fields : sequence of str
        Names from :data:`~sporadic.world.perception.OBS_ALL_FIELDS`
        (``ball_in_view`` becomes 0.0 or 1.0).

    Returns
    -------
    ndarray of shape (len(fields),)

    Examples
    --------
    >>> from sporadic.world import Observation
    >>> o = Observation(0.1, -0.2, 0.3, 0.0, 4.0, 0.5, True, 6.0, -1.0, 0.8)
    >>> region_vector(o).tolist()
    [1.0, 0.3, 4.0, 6.0, 0.8]
    """
    if not isinstance(obs, Observation):
        raise TypeError(f"obs: expected a sporadic.world.Observation; got {type(obs).__name__}")
    return np.array([float(getattr(obs, f)) for f in fields], dtype=np.float64)


def ball_edge_gaps(world: World) -> np.ndarray:
    """Horizontal gap (m) between each ball's surface and the platform's footprint.

    ``max(0, dist(ball centre, footprint square) - ball radius)``: 0 for a ball touching
    the platform's side (or over the platform), shape (n_balls,).
    """
    return np.maximum(world.arena.platform_gaps(world.ball_positions()[:, :2]) - BALL_RADIUS, 0.0)


def _check_numbers(rule: object, names: Sequence[str], ok: Callable[[float], bool],
                   expected: str) -> None:
    """Raise unless every field ``names`` of ``rule`` is a number for which ``ok`` holds."""
    for name in names:
        v = getattr(rule, name)
        if not (isinstance(v, int | float) and ok(v)):
            raise ValueError(f"{type(rule).__name__}.{name}: expected {expected}; got {v!r}")


@dataclass(frozen=True)
class RewardRule:
    """Rewards per drive of one control step (see the module docstring).

    Attributes
    ----------
    delivery : float
        Task reward per ball that came to rest on the platform.
    edge : float
        Task reward when a ball on the floor comes within ``edge_gap`` of the platform.
    edge_gap : float
        Gap (m, ball surface to the platform's side) that counts as "at the edge".
    low_battery : float
        Battery level below which running costs ``low_battery_cost`` per second (scaled).
    low_battery_cost : float
        Energy cost per second at an empty battery; linear up to 0 at ``low_battery``.
    empty_penalty : float
        Energy reward -``empty_penalty`` when the battery runs empty.
    edge_reach : float or None
        If set, a ball that comes to the edge earns the edge reward only if it is within
        this distance (m) of the robot: in a world of several robots, one robot's push is
        not everyone's reward (None: every ball at the edge counts, as with one robot).
    """

    delivery: float = 1.0
    edge: float = 0.5
    edge_gap: float = 0.3
    low_battery: float = 0.3
    low_battery_cost: float = 0.02
    empty_penalty: float = 1.0
    edge_reach: float | None = None

    def __post_init__(self) -> None:
        _check_numbers(self, ("delivery", "edge", "edge_gap", "low_battery_cost", "empty_penalty"),
                       lambda v: math.isfinite(v) and v >= 0, "a finite number >= 0")
        r = self.edge_reach
        if r is not None and not (isinstance(r, int | float) and math.isfinite(r) and r > 0):
            raise ValueError(f"RewardRule.edge_reach: expected None or metres > 0; got {r!r}")
        if not 0.0 < self.low_battery <= 1.0:
            raise ValueError(
                f"RewardRule.low_battery: expected a battery level in (0, 1]; "
                f"got {self.low_battery!r}"
            )

    def energy(self, before: float, after: float, dt: float, ran_empty: bool) -> float:
        """Energy reward of one step from the battery level ``before`` -> ``after``.

        Examples
        --------
        >>> r = RewardRule()
        >>> round(r.energy(0.5, 0.6, 1.0, False), 6)    # charging, no discomfort
        0.1
        >>> round(r.energy(0.151, 0.15, 1.0, False), 6)  # half-way below 0.3: -0.001 - 0.01
        -0.011
        """
        discomfort = max(0.0, 1.0 - after / self.low_battery)
        r = (after - before) - self.low_battery_cost * discomfort * dt
        return r - (self.empty_penalty if ran_empty else 0.0)


@dataclass(frozen=True)
class ExplorationRule:
    r"""Exploration while learning (see :meth:`Agent.choose`).

    With the agent's simulated age ``t`` (s):

        p_optimism(t) = optimism * exp(-t / optimism_time)
        epsilon(t)    = epsilon_min + (epsilon - epsilon_min) * exp(-t / epsilon_time)

    Attributes
    ----------
    epsilon, epsilon_min : float
        Start and floor of the probability of a uniformly random skill.
    epsilon_time : float
        Decay time (s) of epsilon.
    optimism : float
        Start of the probability of taking a skill tried fewer than ``optimism_visits``
        times in the current region, when there is one.
    optimism_time : float
        Decay time (s) of that probability.
    optimism_visits : float
        (Weighted) visits below which a (region, skill) pair counts as untried.
    new_skill_clock : bool
        Whether the optimism for an untried pair decays with the *skill's* age -- the
        agent's age since the skill was added (:meth:`Agent.add_skill`) -- instead of the
        agent's (the same for the skills it started with). A skill learned after hours of
        life is then tried where it is untried as a new skill would be; with the agent's
        clock its optimism has decayed to ``exp(-hours / optimism_time)`` and the habit's
        values decide (off by default; the society's learners use it).
    new_skill_reopens : bool
        With ``new_skill_clock``: the skills it began with, too, take their optimism for an
        untried pair from the clock of the newest skill. A new skill leads to states the
        old skills were never tried in (a ball held up, out of view: the carry onto the
        platform), and an agent hours old would not try them there; a fresh agent (the
        guided experiment's, age 0) does. Off by default; the society's learners use it.

    Examples
    --------
    >>> r = ExplorationRule(epsilon=0.3, epsilon_min=0.1, epsilon_time=100.0)
    >>> round(r.epsilon_at(0.0), 3), round(r.epsilon_at(100.0), 3)
    (0.3, 0.174)
    """

    epsilon: float = 0.2
    epsilon_min: float = 0.02
    epsilon_time: float = 1800.0
    optimism: float = 1.0
    optimism_time: float = 3600.0
    optimism_visits: float = 1.0
    new_skill_clock: bool = False
    new_skill_reopens: bool = False

    def __post_init__(self) -> None:
        _check_numbers(self, ("epsilon", "epsilon_min", "optimism"), lambda v: 0.0 <= v <= 1.0,
                       "a probability")
        if self.epsilon_min > self.epsilon:
            raise ValueError(
                f"ExplorationRule: epsilon_min ({self.epsilon_min}) must not exceed "
                f"epsilon ({self.epsilon})"
            )
        _check_numbers(self, ("epsilon_time", "optimism_time"),
                       lambda v: v > 0 and math.isfinite(v), "seconds > 0")
        if not self.optimism_visits >= 0:
            raise ValueError(
                f"ExplorationRule.optimism_visits: expected >= 0; got {self.optimism_visits!r}"
            )

    def epsilon_at(self, t: float) -> float:
        """Probability of a random skill at age ``t`` (s)."""
        return self.epsilon_min + (self.epsilon - self.epsilon_min) * math.exp(
            -t / self.epsilon_time
        )

    def optimism_at(self, t: float) -> float:
        """Probability of trying an untried skill of the region at age ``t`` (s)."""
        return self.optimism * math.exp(-t / self.optimism_time)

    def optimism_of(self, age: float, born: Sequence[float]) -> np.ndarray:
        """Per skill, :meth:`optimism_at` on its own clock (``new_skill_clock``).

        ``born`` holds the agent's age at which each skill was added; with
        ``new_skill_reopens`` every skill runs on the newest one's clock.
        """
        b = np.asarray(born, dtype=np.float64)
        if self.new_skill_reopens and b.size:
            b = np.full_like(b, b.max())
        return self.optimism * np.exp(-(age - b) / self.optimism_time)


#: How a skill was chosen (:attr:`~sporadic.strategy.SkillRun.chosen`).
CHOICE_KINDS = ("greedy", "fallback", "optimism", "epsilon", "given")

#: Why a skill run ended (:attr:`~sporadic.strategy.SkillRun.end`). ``done``/``timeout``
#: leave the episode going; the others are the :data:`EVENTS` that end it.
END_REASONS = ("done", "timeout", "edge", "delivered", "tipped", "empty", "resting", "diverged")

#: Events that can end a skill run (:attr:`Task.ends` chooses among them):
#:
#: * ``edge`` -- a ball on the floor came within ``RewardRule.edge_gap`` of the platform;
#: * ``delivered`` -- the world reports a ball delivered onto the platform by this robot;
#: * ``resting`` -- a ball lies at rest on the platform's top, not held (a delivery that the
#:   world's delivery rule has not counted yet; it earns the delivery reward);
#: * ``tipped`` -- the robot tipped over;
#: * ``empty`` -- its battery ran empty;
#: * ``diverged`` -- the simulation diverged (:class:`~sporadic.world.SimulationDiverged`):
#:   the run ends there, unlogged, instead of the error propagating.
EVENTS = ("edge", "delivered", "resting", "tipped", "empty", "diverged")

_CHECK_ORDER = ("tipped", "empty", "delivered", "resting", "edge")


@dataclass(frozen=True)
class Task:
    """Which events end a skill run (and the episode), and which are the task done.

    A run also ends when its skill is done (``"done"``) or after the agent's
    ``skill_timeout`` (``"timeout"``); those leave the episode going.

    Attributes
    ----------
    ends : tuple of str
        Events (from :data:`EVENTS`) that end a run and the episode. Checked after every
        control step in the order ``tipped, empty, delivered, resting, edge`` (a robot
        that tipped while delivering has tipped; a delivery is more than an edge).
    goals : tuple of str
        Those of ``ends`` that count as the task done (an episode's success).

    Examples
    --------
    >>> DELIVERY_TASK.ends
    ('delivered', 'resting', 'tipped', 'empty', 'diverged')
    >>> Task(ends=("edge",), goals=("delivered",))
    Traceback (most recent call last):
    ...
    ValueError: Task.goals: ('delivered',) must be among ends ('edge',)
    """

    ends: tuple[str, ...] = ("edge", "delivered", "tipped", "empty")
    goals: tuple[str, ...] = ("edge", "delivered")

    def __post_init__(self) -> None:
        for name in ("ends", "goals"):
            v = getattr(self, name)
            if isinstance(v, str) or not all(isinstance(e, str) for e in v):
                raise TypeError(f"Task.{name}: expected a tuple of event names; got {v!r}")
            object.__setattr__(self, name, tuple(v))
        bad = [e for e in self.ends if e not in EVENTS]
        if bad:
            raise ValueError(f"Task.ends: unknown events {bad}; expected names from {EVENTS}")
        if not set(self.goals) <= set(self.ends):
            raise ValueError(f"Task.goals: {self.goals} must be among ends {self.ends}")

    @property
    def order(self) -> tuple[str, ...]:
        """The events of :attr:`ends` that a control step can raise, in checking order."""
        return tuple(e for e in _CHECK_ORDER if e in self.ends)


#: The imitator's task while it cannot lift: a ball at the platform's edge (or delivered).
EDGE_TASK = Task()

#: The delivery task: a ball onto the platform (delivered or at rest there). The edge does
#: not end a run -- a carried ball crosses it on its way up -- and a diverged simulation
#: ends the episode instead of the experiment.
DELIVERY_TASK = Task(
    ends=("delivered", "resting", "tipped", "empty", "diverged"), goals=("delivered", "resting")
)
