"""An agent that lives in the world and learns its strategy from its own skill runs (Sec. 3.1).

The loop, one *skill run* at a time:

1. **Perceive.** The world's :class:`~sporadic.world.Observation` becomes the *region
   vector* (:func:`region_vector`), by default the fields :data:`REGION_FIELDS`:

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
   them themselves.
2. **Region.** The nearest prototype's region. Before the first run the current vector
   becomes the first prototype.
3. **Choose** (:meth:`Agent.choose`, the exploration rule :class:`ExplorationRule`):
   with probability ``optimism(t)`` a skill that has been tried fewer than
   ``optimism_visits`` times in the current region (optimism for untried pairs); else
   with probability ``epsilon(t)`` a uniformly random skill; else the strategies' choice
   :meth:`~sporadic.strategy.DriveStrategies.choose` with the world's current
   motivations (``1 - satisfaction`` of the task and the energy drive). Both
   probabilities decay exponentially in the agent's simulated age ``t`` (seconds). If no
   skill has been tried in the region yet, the greedy choice of the nearest region that
   has experience is taken (by prototype distance). With ``explore=False`` (evaluation)
   only the strategies decide. In every case a skill whose last run was *unproductive*
   (it ended in the region it started from without any reward gain: a no-op, or stuck)
   is left out of the next choice, so that the agent does not repeat a stuck skill.
4. **Run** the skill (:meth:`Agent.run_skill`): ``start(obs)``, then per control step
   ``act`` -> ``World.step`` -> perceive -> ``done``, until the skill is done, the run
   times out (``skill_timeout`` s), or an *event* ends the episode: a ball reached the
   platform's edge or the platform, the robot tipped, or the battery ran empty. MuJoCo
   warnings raise :class:`~sporadic.world.SimulationDiverged` (not caught).
5. **Learn.** The run is logged as one SMDP experience (region vector at the start, skill
   id, region vector at the end, reward per drive summed over the run, duration in
   *seconds of simulated time*; the discount ``gamma`` is per second, so a run of
   ``tau`` s is discounted by ``gamma ** tau``). Novel vectors become prototypes of new
   regions; the model is updated and the strategies re-solved after every run (value
   iteration on the changed model). Every ``adapt_every`` runs the regions are split and
   merged (:meth:`~sporadic.strategy.StrategyLayer.adapt`), after which it replans again.

Rewards per drive (:class:`RewardRule`), summed over the control steps of a run:

* task: ``delivery`` (+1) for each ball that came to rest on the platform, and the shaping
  ``edge`` (+0.5) when a ball on the floor comes within ``edge_gap`` of the platform's
  side (its surface to the platform's footprint, horizontally): without a lift this is
  the best the imitator can do, and it is where a lift would be needed next.
* energy: the change of the battery in the step (charge gained minus energy spent, in
  full charges), minus ``low_battery_cost * max(0, 1 - b / low_battery)`` per second of
  running on a battery below ``low_battery`` (discomfort, so that the value of a low
  battery falls steadily rather than only at the brink), minus ``empty_penalty`` when the
  battery runs empty.

Every control step of every run is also kept (:meth:`Agent.step_arrays`): the skill, the
error of *every* skill before and after the step and the full observation, so that a
skill's :class:`~sporadic.skills.VoteModel` can be fitted on its own error changes
(:meth:`Agent.delta_errors`) and, for the ratio votes, on the changes of its error while
other skills acted (:meth:`Agent.null_delta_errors`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from sporadic.skills.base import Skill
from sporadic.strategy.abstraction import NearestNeighbourAbstraction
from sporadic.strategy.adapt import SplitMergeRules
from sporadic.strategy.strategies import StrategyLayer
from sporadic.world import DRIVE_NAMES, Observation, World
from sporadic.world._mjcf import BALL_RADIUS
from sporadic.world.perception import OBS_ALL_FIELDS

__all__ = [
    "CHOICE_KINDS",
    "END_REASONS",
    "REGION_FIELDS",
    "REGION_RANGES",
    "Agent",
    "ExplorationRule",
    "RewardRule",
    "SkillRun",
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

#: How a skill was chosen (:attr:`SkillRun.chosen`).
CHOICE_KINDS = ("greedy", "fallback", "optimism", "epsilon", "given")

#: Why a skill run ended (:attr:`SkillRun.end`). ``done``/``timeout`` leave the episode
#: going; the others are events that end it.
END_REASONS = ("done", "timeout", "edge", "delivered", "tipped", "empty")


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
    h = 0.5 * world.config.platform_size
    c = world.platform_center
    xy = world.ball_positions()[:, :2]
    q = np.maximum(np.abs(xy - c) - h, 0.0)
    return np.maximum(np.hypot(q[:, 0], q[:, 1]) - BALL_RADIUS, 0.0)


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
    """

    delivery: float = 1.0
    edge: float = 0.5
    edge_gap: float = 0.3
    low_battery: float = 0.3
    low_battery_cost: float = 0.02
    empty_penalty: float = 1.0

    def __post_init__(self) -> None:
        for name in ("delivery", "edge", "edge_gap", "low_battery_cost", "empty_penalty"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
                raise ValueError(f"RewardRule.{name}: expected a finite number >= 0; got {v!r}")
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

    def __post_init__(self) -> None:
        for name in ("epsilon", "epsilon_min", "optimism"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and 0.0 <= v <= 1.0):
                raise ValueError(f"ExplorationRule.{name}: expected a probability; got {v!r}")
        if self.epsilon_min > self.epsilon:
            raise ValueError(
                f"ExplorationRule: epsilon_min ({self.epsilon_min}) must not exceed "
                f"epsilon ({self.epsilon})"
            )
        for name in ("epsilon_time", "optimism_time"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and v > 0 and math.isfinite(v)):
                raise ValueError(f"ExplorationRule.{name}: expected seconds > 0; got {v!r}")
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


@dataclass(frozen=True)
class SkillRun:
    """One run of one skill, as the agent lived it.

    Attributes
    ----------
    skill : int
        Skill id (index into :attr:`Agent.skill_names`).
    chosen : str
        How it was chosen, one of :data:`CHOICE_KINDS`.
    obs_from, obs_to : Observation
        Perception at the start and at the end.
    vec_from, vec_to : ndarray of shape (d,)
        Their region vectors.
    region_from, region_to : int
        Regions at the time of the run (``region_to`` after the regions were extended).
    rewards : ndarray of shape (n_drives,)
        Reward per drive summed over the run.
    duration : float
        Simulated seconds (> 0).
    n_steps : int
        Control steps.
    end : str
        One of :data:`END_REASONS`.
    t_start : float
        The agent's age (simulated s of living) when the run started.
    continued : bool
        An event ended the run but :attr:`Agent.on_event` re-set the world to go on (e.g.
        a new ball); ``obs_to``/``vec_to``/``region_to`` are then taken after that.
    """

    skill: int
    chosen: str
    obs_from: Observation
    obs_to: Observation
    vec_from: np.ndarray
    vec_to: np.ndarray
    region_from: int
    region_to: int
    rewards: np.ndarray
    duration: float
    n_steps: int
    end: str
    t_start: float
    continued: bool = False

    @property
    def ends_episode(self) -> bool:
        """Whether an event (edge, delivery, tipping, empty battery) ended the episode."""
        return self.end not in ("done", "timeout") and not self.continued


def _as_rng(seed: int | np.random.Generator | None) -> np.random.Generator:
    if isinstance(seed, np.random.Generator):
        return seed
    if seed is None or (isinstance(seed, int | np.integer) and not isinstance(seed, bool)):
        return np.random.default_rng(seed)
    raise TypeError(f"seed: expected an int, a numpy Generator or None; got {type(seed).__name__}")


def _check_skill(skill: object, names: Sequence[str]) -> Skill:
    if not isinstance(skill, Skill):
        raise TypeError(
            f"skill: expected an object with the Skill protocol (name, error, start, act, "
            f"done); got {type(skill).__name__}"
        )
    if not isinstance(skill.name, str) or not skill.name:
        raise ValueError(f"skill: its name must be a non-empty str; got {skill.name!r}")
    if skill.name in names:
        raise ValueError(
            f"skill: a skill named {skill.name!r} is already in the agent's skill set "
            f"{list(names)}; skill names must be unique"
        )
    return skill


class Agent:
    """A robot that lives in a :class:`~sporadic.world.World`, runs skills and learns.

    See the module docstring for the loop, the region vector, the exploration rule and the
    rewards.

    Parameters
    ----------
    world : World
        The world it lives in (the caller resets it; call :meth:`begin_episode` after
        every reset).
    skills : sequence of Skill
        Its skill set; skill ``k`` is SMDP action ``k``.
    robot : int, default 0
        Which robot of the world it is. Other robots stand still with open paddles.
    layer : StrategyLayer, optional
        Continue with an existing (e.g. trained) strategy layer; its abstraction must have
        ``len(fields)`` dimensions and its model ``len(skills)`` skills. Default: a new
        layer over ``NearestNeighbourAbstraction.from_ranges`` of the fields' ranges.
    fields : sequence of str, default REGION_FIELDS
        Fields of the region vector.
    novelty_radius : float, default 0.35
        Novelty radius of a new abstraction (normalised units): a region vector farther
        than this from every prototype becomes a prototype.
    novel_regions : bool, default False
        Whether a novel vector opens a region of its own (True), or joins the region of its
        nearest prototype (False, the AMPS way: start with one region and let splits
        carve it where outcomes disagree, merges join what the policy cannot tell apart).
    gamma : float, default 0.99
        Discount per second of simulated time.
    choice : {"weighted", "dominant"}, default "weighted"
        Choice rule of the strategies. "weighted" (``argmax_b sum_d m_d Q_d``) because
        the imitator can never satisfy its task drive (it cannot deliver), whose
        motivation therefore stays near 1 and would always dominate.
    rules : SplitMergeRules, optional
        Split and merge rules of a new layer (default ``SplitMergeRules()``).
    rewards : RewardRule, optional
    exploration : ExplorationRule, optional
    adapt_every : int, default 25
        Split/merge after this many own runs (0: never).
    skill_timeout : float, default 120.0
        Simulated seconds after which a run is stopped.
    drives : sequence of str, default DRIVE_NAMES
        The drives the agent heeds when it chooses; the motivations of the others are
        taken as 0 (e.g. ``("task",)`` switches the energy drive off, a baseline). Rewards
        are still logged for every drive.
    seed : int, Generator or None
        Randomness of the exploration.

    Attributes
    ----------
    layer : StrategyLayer
    skills : list of Skill
    age : float
        Simulated seconds lived (sum of run durations).
    runs : list of SkillRun
        Every own run, in order.
    on_event : callable or None
        ``on_event(end) -> bool``, called when an event (``end`` one of ``"edge"``,
        ``"delivered"``, ``"tipped"``, ``"empty"``) ends a run. If it re-sets the world so
        that living goes on (a new ball after a delivery, a recharge) and returns True, the
        run's end observation is taken after that, so the SMDP sees the re-set as part of
        the world's dynamics (a continuing task); otherwise the episode ends. Default None.
    """

    def __init__(
        self,
        world: World,
        skills: Sequence[Skill],
        *,
        robot: int = 0,
        layer: StrategyLayer | None = None,
        fields: Sequence[str] = REGION_FIELDS,
        novelty_radius: float = 0.35,
        novel_regions: bool = False,
        gamma: float = 0.99,
        choice: str = "weighted",
        rules: SplitMergeRules | None = None,
        rewards: RewardRule | None = None,
        exploration: ExplorationRule | None = None,
        adapt_every: int = 25,
        skill_timeout: float = 120.0,
        drives: Sequence[str] = DRIVE_NAMES,
        seed: int | np.random.Generator | None = None,
    ) -> None:
        if not isinstance(world, World):
            raise TypeError(f"world: expected a sporadic.world.World; got {type(world).__name__}")
        if isinstance(robot, bool) or not isinstance(robot, int | np.integer):
            raise TypeError(f"robot: expected an int robot index; got {type(robot).__name__}")
        if not 0 <= robot < world.n_robots:
            raise ValueError(f"robot: expected 0..{world.n_robots - 1}; got {robot}")
        fields = tuple(fields)
        bad = [f for f in fields if f not in REGION_RANGES]
        if not fields or bad:
            raise ValueError(
                f"fields: expected names from {tuple(REGION_RANGES)}; got unknown {bad} "
                f"(or an empty list)"
            )
        if isinstance(skills, Skill) or len(skills) < 1:
            raise ValueError("skills: expected a non-empty sequence of skills")
        self.skills: list[Skill] = []
        for s in skills:
            self.skills.append(_check_skill(s, self.skill_names))
        if not (isinstance(skill_timeout, int | float) and skill_timeout > 0):
            raise ValueError(f"skill_timeout: expected seconds > 0; got {skill_timeout!r}")
        if isinstance(adapt_every, bool) or not isinstance(adapt_every, int) or adapt_every < 0:
            raise ValueError(f"adapt_every: expected an int >= 0; got {adapt_every!r}")
        self.world = world
        self.robot = int(robot)
        self.fields = fields
        self.rewards = RewardRule() if rewards is None else rewards
        self.exploration = ExplorationRule() if exploration is None else exploration
        if not isinstance(self.rewards, RewardRule):
            raise TypeError(f"rewards: expected a RewardRule; got {type(rewards).__name__}")
        if not isinstance(self.exploration, ExplorationRule):
            raise TypeError(
                f"exploration: expected an ExplorationRule; got {type(exploration).__name__}"
            )
        drives = tuple(drives)
        if any(d not in DRIVE_NAMES for d in drives):
            raise ValueError(f"drives: expected names from {DRIVE_NAMES}; got {drives}")
        self.drives = drives
        self.adapt_every = adapt_every
        self.skill_timeout = float(skill_timeout)
        self.rng = _as_rng(seed)
        if layer is None:
            lo = [REGION_RANGES[f][0] for f in fields]
            hi = [REGION_RANGES[f][1] for f in fields]
            ab = NearestNeighbourAbstraction.from_ranges(lo, hi, novelty_radius=novelty_radius)
            layer = StrategyLayer(
                ab,
                len(self.skills),
                DRIVE_NAMES,
                gamma=gamma,
                choice=choice,
                rules=rules,
                extend_on_record=False,
            )
        else:
            if not isinstance(layer, StrategyLayer):
                raise TypeError(f"layer: expected a StrategyLayer; got {type(layer).__name__}")
            if layer.abstraction.dim != len(fields):
                raise ValueError(
                    f"layer: its abstraction has {layer.abstraction.dim} dimensions but "
                    f"fields has {len(fields)} {fields}; use the fields it was trained with"
                )
            n_sk = getattr(layer.model, "n_actions_", layer.model.n_actions)
            if n_sk != len(self.skills):
                raise ValueError(
                    f"layer: it knows {n_sk} skills but {len(self.skills)} were given; "
                    f"give the same skill set in the same order"
                )
            if tuple(layer.strategies.drive_names) != tuple(DRIVE_NAMES):
                raise ValueError(
                    f"layer: drive names {tuple(layer.strategies.drive_names)} differ from "
                    f"the world's {DRIVE_NAMES}"
                )
        self.layer = layer
        self.on_event = None
        self._noop: int | None = None
        self.novel_regions = bool(novel_regions)
        self.age = 0.0
        self.runs: list[SkillRun] = []
        self._own_since_adapt = 0
        # per control step records (see step_arrays)
        self._st_exec: list[int] = []
        self._st_skill: list[int] = []
        self._st_err0: list[np.ndarray] = []
        self._st_err1: list[np.ndarray] = []
        self._st_obs0: list[np.ndarray] = []
        self._st_obs1: list[np.ndarray] = []
        self.begin_episode()

    # ------------------------------------------------------------------ basics
    @property
    def skill_names(self) -> list[str]:
        """Names of the skills, by id."""
        return [s.name for s in getattr(self, "skills", [])]

    @property
    def n_skills(self) -> int:
        """Number of skills."""
        return len(self.skills)

    @property
    def dt(self) -> float:
        """The world's control step (s)."""
        return float(self.world.config.control_dt)

    def begin_episode(self) -> None:
        """Forget per-episode state after the world was reset (edge and delivery flags)."""
        self._at_edge = ball_edge_gaps(self.world) <= self.rewards.edge_gap
        self.episode_end: str | None = None
        self._noop = None

    def observe(self) -> Observation:
        """The robot's current perception."""
        return self.world.perceive(self.robot)

    def vector(self, obs: Observation) -> np.ndarray:
        """Region vector of ``obs`` (:func:`region_vector` over :attr:`fields`)."""
        return region_vector(obs, self.fields)

    def motivations(self) -> np.ndarray:
        """Motivation of each drive, ``1 - satisfaction``, in DRIVE_NAMES order, shape (2,).

        Drives not in :attr:`drives` get 0.
        """
        m = np.asarray(self.world.wellbeing(self.robot).motivation, dtype=np.float64)
        on = np.array([d in self.drives for d in DRIVE_NAMES])
        return np.where(on, np.clip(m, 0.0, None), 0.0)

    def region(self, obs: Observation | None = None) -> int:
        """Region of ``obs`` (default: the current perception)."""
        vec = self.vector(self.observe() if obs is None else obs)
        self._ensure_prototype(vec)
        return int(self.layer.region_of(vec))

    def _ensure_prototype(self, vec: np.ndarray) -> None:
        if self.layer.abstraction.n_prototypes_ == 0:
            self.layer.abstraction.extend(vec)

    def _replan_if_stale(self) -> None:
        if self.layer.abstraction.n_prototypes_ == 0:
            self._ensure_prototype(self.vector(self.observe()))
        if self.layer.strategies_stale():
            self.layer.replan()

    # ------------------------------------------------------------------ choice
    def choose(self, obs: Observation | None = None, *, explore: bool = True) -> tuple[int, str]:
        """Choose a skill for ``obs`` (default: the current perception).

        A skill whose last run was *unproductive* -- it ended (done or timed out) in the
        region it started from and gained no reward in any drive, e.g. approach charger on
        the charger with a full battery, or a skill stuck against an obstacle -- is not
        chosen again right after it, unless it is the only skill.

        Returns
        -------
        (skill id, how)
            ``how`` is one of :data:`CHOICE_KINDS` (see the module docstring).
        """
        obs = self.observe() if obs is None else obs
        vec = self.vector(obs)
        self._ensure_prototype(vec)
        self._replan_if_stale()
        region = int(self.layer.region_of(vec))
        allowed = np.ones(self.n_skills, dtype=bool)
        if self._noop is not None and self.n_skills > 1:
            allowed[self._noop] = False
        if explore:
            visits = self.layer.model.visits_[region]
            untried = np.flatnonzero((visits < self.exploration.optimism_visits) & allowed)
            if untried.size and self.rng.random() < self.exploration.optimism_at(self.age):
                return int(self.rng.choice(untried)), "optimism"
            if self.rng.random() < self.exploration.epsilon_at(self.age):
                return int(self.rng.choice(np.flatnonzero(allowed))), "epsilon"
        m = self.motivations()
        b = self._greedy(region, m, allowed)
        if b >= 0:
            return b, "greedy"
        return self._fallback(vec, m, allowed), "fallback"

    def _greedy(self, region: int, m: np.ndarray, allowed: np.ndarray) -> int:
        """The strategies' choice in ``region`` among the allowed skills (-1: none tried)."""
        st = self.layer.strategies
        if allowed.all():
            return int(st.choose(region, m))
        q = st.q_[:, region, :]  # (D, A)
        ok = np.isfinite(q[0]) & allowed
        if not ok.any():
            return -1
        if st.choice == "dominant":
            score = q[int(np.argmax(m))]
        else:
            score = (m[:, None] * np.where(np.isfinite(q), q, 0.0)).sum(0)
        return int(np.argmax(np.where(ok, score, -np.inf)))

    def _fallback(self, vec: np.ndarray, motivations: np.ndarray, allowed: np.ndarray) -> int:
        """Greedy skill of the nearest region with experience; else the first allowed skill."""
        ab, st = self.layer.abstraction, self.layer.strategies
        tried = (np.isfinite(st.q_[0]) & allowed[None, :]).any(axis=1)  # (S,)
        first = int(np.flatnonzero(allowed)[0])
        if not tried.any():
            return first
        d = ((ab.normalise(ab.prototypes_) - ab.normalise(vec)) ** 2).sum(axis=1)
        for p in np.argsort(d, kind="stable"):
            r = int(ab.labels_[p])
            if tried[r]:
                return self._greedy(r, motivations, allowed)
        return first

    # ------------------------------------------------------------------ running
    def run_skill(self, skill: int, *, chosen: str = "given", learn: bool = True) -> SkillRun:
        """Run skill ``skill`` from the current state until it ends (see the module docstring).

        Parameters
        ----------
        skill : int
            Skill id.
        chosen : str
            Recorded in :attr:`SkillRun.chosen`.
        learn : bool, default True
            Log the run as an experience, update the model and replan (and split/merge at
            the cadence).

        Returns
        -------
        SkillRun
        """
        b = self._check_skill_id(skill)
        if chosen not in CHOICE_KINDS:
            raise ValueError(f"chosen: expected one of {CHOICE_KINDS}; got {chosen!r}")
        if self.episode_end is not None:
            raise ValueError(
                f"the episode ended ({self.episode_end}); reset the world and call "
                f"begin_episode() before running another skill"
            )
        w, i, rule, dt = self.world, self.robot, self.rewards, self.dt
        sk = self.skills[b]
        obs0 = obs = self.observe()
        vec0 = self.vector(obs0)
        self._ensure_prototype(vec0)
        region0 = int(self.layer.region_of(vec0))
        sk.start(obs)
        cmd = np.zeros((w.n_robots, 4))
        cmd[:, 2] = 1.0
        rewards = np.zeros(len(DRIVE_NAMES))
        n_exec = len(self.runs)
        max_steps = max(1, int(math.ceil(self.skill_timeout / dt - 1e-9)))
        errs0 = self._errors(obs)
        end = "timeout"
        n = 0
        n_rec = len(self._st_exec)
        try:
            while n < max_steps:
                cmd[i] = sk.act(obs, w.actuator_values(i))
                battery0 = w.energy_drives[i].battery
                report = w.step(cmd)
                n += 1
                obs1 = self.observe()
                battery1 = w.energy_drives[i].battery
                ran_empty = battery1 <= 0.0 < battery0
                rewards[1] += rule.energy(battery0, battery1, dt, ran_empty)
                delivered = sum(1 for (_, r) in report.deliveries if r == i)
                rewards[0] += rule.delivery * delivered
                gaps = ball_edge_gaps(w)
                on_floor = np.array([not w.ball_on_platform(j) for j in range(w.n_balls)], bool)
                at_edge = (gaps <= rule.edge_gap) & on_floor
                new_edge = int((at_edge & ~self._at_edge).sum())
                self._at_edge = at_edge
                rewards[0] += rule.edge * new_edge
                errs1 = self._errors(obs1)
                self._st_exec.append(n_exec)
                self._st_skill.append(b)
                self._st_err0.append(errs0)
                self._st_err1.append(errs1)
                self._st_obs0.append(obs.full_vector())
                self._st_obs1.append(obs1.full_vector())
                obs, errs0 = obs1, errs1
                if report.tipped[i]:
                    end = "tipped"
                elif ran_empty:
                    end = "empty"
                elif delivered:
                    end = "delivered"
                elif new_edge:
                    end = "edge"
                elif sk.done(obs):
                    end = "done"
                    break
                else:
                    continue
                self.episode_end = end
                break
        except BaseException:
            # a diverged simulation or a bad command leaves no half-recorded run behind
            for rec in (self._st_exec, self._st_skill, self._st_err0, self._st_err1):
                del rec[n_rec:]
            for rec in (self._st_obs0, self._st_obs1):
                del rec[n_rec:]
            raise
        continued = False
        if self.episode_end is not None and self.on_event is not None:
            if self.on_event(self.episode_end):
                continued = True
                self.begin_episode()
                obs = self.observe()
        duration = n * dt
        vec1 = self.vector(obs)
        self.age += duration
        if learn:
            self.layer.record(vec0, b, vec1, rewards, duration)
            if not self.layer.extend_on_record:
                self.layer.abstraction.extend(np.stack([vec0, vec1]), new_region=self.novel_regions)
        self._ensure_prototype(vec1)
        region1 = int(self.layer.region_of(vec1))
        run = SkillRun(
            skill=b,
            chosen=chosen,
            obs_from=obs0,
            obs_to=obs,
            vec_from=vec0,
            vec_to=vec1,
            region_from=region0,
            region_to=region1,
            rewards=rewards.copy(),
            duration=duration,
            n_steps=n,
            end=end,
            t_start=self.age - duration,
            continued=continued,
        )
        self.runs.append(run)
        idle = end in ("done", "timeout") and region1 == region0 and bool(np.all(rewards <= 0))
        self._noop = b if idle else None
        if learn:
            self._own_since_adapt += 1
            if self.adapt_every and self._own_since_adapt >= self.adapt_every:
                self._own_since_adapt = 0
                self.layer.adapt()
            self._replan_if_stale()
        return run

    def step(self, *, explore: bool = True, learn: bool = True) -> SkillRun:
        """Choose a skill for the current perception and run it (choose, then run_skill)."""
        b, how = self.choose(explore=explore)
        return self.run_skill(b, chosen=how, learn=learn)

    def _errors(self, obs: Observation) -> np.ndarray:
        return np.array([float(s.error(obs)) for s in self.skills])

    def _check_skill_id(self, skill: object) -> int:
        if isinstance(skill, bool) or not isinstance(skill, int | np.integer):
            raise TypeError(f"skill: expected an int skill id; got {type(skill).__name__}")
        if not 0 <= skill < self.n_skills:
            raise ValueError(
                f"skill: unknown skill id {skill}; the agent has {self.n_skills} skills "
                f"{self.skill_names} (ids 0..{self.n_skills - 1}); add_skill() adds one"
            )
        return int(skill)

    # ------------------------------------------------------------------ growing
    def add_skill(self, skill: Skill) -> int:
        """Add a skill (e.g. one just learned by guided exploration); returns its id.

        The new skill is a new SMDP action, untried everywhere, so the exploration rule's
        optimism tries it in each region the agent visits; its per-step errors are recorded
        from now on (NaN in the earlier rows of :meth:`step_arrays`).
        """
        sk = _check_skill(skill, self.skill_names)
        b = self.layer.add_skill()
        if b != self.n_skills:
            raise RuntimeError(
                f"the strategy layer gave the new skill id {b}, but the agent has "
                f"{self.n_skills} skills; the layer and the agent are out of step"
            )
        self.skills.append(sk)
        self._replan_if_stale()
        return b

    def credit(
        self,
        transitions: Iterable[object],
        *,
        observations: np.ndarray | Sequence[Observation] | None = None,
        rewards: np.ndarray | None = None,
        dt: float | None = None,
        weight: float = 0.5,
    ) -> int:
        """Credit transitions understood by imitation to the model (source "imitation").

        Parameters
        ----------
        transitions : iterable
            Objects with attributes ``s_from, skill, s_to, t_start, t_end`` (such as
            :class:`sporadic.imitation.Transition`) or tuples in that order: skill
            ``skill`` ran from region ``s_from`` over observation steps
            ``t_start .. t_end`` and ended in region ``s_to``.
        observations : ndarray of shape (T, d) or sequence of Observation, optional
            The (subjective) observations of the episode, as region vectors or
            Observations. If given, each transition is logged between
            ``observations[t_start]`` and ``observations[t_end]`` (which then decide its
            regions, also after later splits and merges); else between the regions'
            representative prototypes.
        rewards : ndarray of shape (n, n_drives), optional
            Reward per drive of each transition; default 0 (what the demonstrator got is
            not observed; its well-being is a summary, not a reward).
        dt : float, optional
            Seconds per observation step; default the world's control step.
        weight : float, default 0.5
            Weight of each credited transition relative to one own run.

        Returns
        -------
        int
            Number of transitions credited.
        """
        rows = []
        for k, t in enumerate(transitions):
            if hasattr(t, "s_from"):
                row = (t.s_from, t.skill, t.s_to, t.t_start, t.t_end)
            else:
                row = tuple(t)
                if len(row) != 5:
                    raise ValueError(
                        f"transitions[{k}]: expected (s_from, skill, s_to, t_start, t_end); "
                        f"got {row!r}"
                    )
            for name, v in zip(("s_from", "skill", "s_to", "t_start", "t_end"), row, strict=True):
                if isinstance(v, bool) or not isinstance(v, int | np.integer):
                    raise TypeError(
                        f"transitions[{k}].{name}: expected an int; got {type(v).__name__}"
                    )
            self._check_skill_id(row[1])
            if row[4] <= row[3]:
                raise ValueError(
                    f"transitions[{k}]: t_end ({row[4]}) must be after t_start ({row[3]})"
                )
            rows.append(tuple(int(v) for v in row))
        n, D = len(rows), len(DRIVE_NAMES)
        R = np.zeros((n, D)) if rewards is None else np.asarray(rewards, dtype=np.float64)
        if R.shape != (n, D) or not np.all(np.isfinite(R)):
            raise ValueError(
                f"rewards: expected a finite array of shape ({n}, {D}) (one row per "
                f"transition, one column per drive {DRIVE_NAMES}); got shape {R.shape}"
            )
        step = self.dt if dt is None else float(dt)
        if not (math.isfinite(step) and step > 0):
            raise ValueError(f"dt: expected seconds > 0; got {dt!r}")
        if not (isinstance(weight, int | float) and math.isfinite(weight) and weight > 0):
            raise ValueError(f"weight: expected a finite number > 0; got {weight!r}")
        if observations is not None:
            if len(observations) and isinstance(observations[0], Observation):
                O = np.stack([self.vector(o) for o in observations])  # noqa: E741
            else:
                O = np.asarray(observations, dtype=np.float64)  # noqa: E741
            if O.ndim != 2 or O.shape[1] != len(self.fields) or not np.all(np.isfinite(O)):
                raise ValueError(
                    f"observations: expected finite region vectors of shape (T, "
                    f"{len(self.fields)}) (fields {self.fields}); got shape {O.shape}"
                )
            for k, (_, _, _, _, t1) in enumerate(rows):
                if t1 >= O.shape[0]:
                    raise ValueError(
                        f"transitions[{k}]: t_end {t1} is past the {O.shape[0]} observations"
                    )
        if n == 0:
            return 0
        self._replan_if_stale()
        S = self.layer.abstraction.n_regions_
        for k, (s0, _, s1, _, _) in enumerate(rows):
            for name, r in (("s_from", s0), ("s_to", s1)):
                if not 0 <= r < S:
                    raise ValueError(
                        f"transitions[{k}].{name}: unknown region {r}; the agent has {S} "
                        f"regions (0..{S - 1})"
                    )
        for k, (s0, b, s1, t0, t1) in enumerate(rows):
            tau = (t1 - t0) * step
            if observations is None:
                self.layer.model.credit(s0, b, s1, rewards=R[k], duration=tau, weight=weight)
            else:
                self.layer.log.append(O[t0], b, O[t1], R[k], tau, weight=weight, source="imitation")
        self.layer.replan()
        return n

    # ------------------------------------------------------------------ records
    def step_arrays(self) -> dict[str, np.ndarray]:
        """Every control step of every run, as arrays.

        Returns
        -------
        dict with
            ``run`` (N,) index into :attr:`runs`; ``skill`` (N,) the acting skill;
            ``error_before``, ``error_after`` (N, n_skills) every skill's error before and
            after the step (NaN for skills added after it); ``obs_before``, ``obs_after``
            (N, 10) full observations (:data:`~sporadic.world.perception.OBS_ALL_FIELDS`).
        """
        K = self.n_skills

        def pad(rows: list[np.ndarray]) -> np.ndarray:
            out = np.full((len(rows), K), np.nan)
            for k, r in enumerate(rows):
                out[k, : r.size] = r
            return out

        nf = len(OBS_ALL_FIELDS)
        return {
            "run": np.asarray(self._st_exec, dtype=np.int64),
            "skill": np.asarray(self._st_skill, dtype=np.int64),
            "error_before": pad(self._st_err0),
            "error_after": pad(self._st_err1),
            "obs_before": np.asarray(self._st_obs0, dtype=np.float64).reshape(-1, nf),
            "obs_after": np.asarray(self._st_obs1, dtype=np.float64).reshape(-1, nf),
        }

    def delta_errors(self, skill: int) -> np.ndarray:
        """Per-step changes of ``skill``'s error while it acted, shape (n,).

        What :meth:`sporadic.skills.VoteModel.fit` calibrates its votes on.
        """
        b = self._check_skill_id(skill)
        a = self.step_arrays()
        m = a["skill"] == b
        return a["error_after"][m, b] - a["error_before"][m, b]

    def error_traces(self, skill: int) -> tuple[np.ndarray, np.ndarray]:
        """``skill``'s error over each of its own runs, concatenated (HMM style).

        Returns
        -------
        errors : ndarray of shape (sum(lengths),)
            Per run: the error before its first step, then after every step.
        lengths : ndarray of shape (n_runs,)
            Length of each run's error sequence (its steps + 1).

        Examples
        --------
        ``sporadic.skills.delta_errors(*agent.error_traces(b))`` equals
        ``agent.delta_errors(b)``.
        """
        b = self._check_skill_id(skill)
        a = self.step_arrays()
        errs, lengths = [], []
        mine = a["skill"] == b
        for r in np.unique(a["run"][mine]):
            m = a["run"] == r
            errs.append(np.r_[a["error_before"][m, b][:1], a["error_after"][m, b]])
            lengths.append(errs[-1].size)
        if not errs:
            return np.empty(0), np.empty(0, dtype=np.int64)
        return np.concatenate(errs), np.asarray(lengths, dtype=np.int64)

    def null_delta_errors(self, skill: int) -> np.ndarray:
        """Per-step changes of ``skill``'s error while *other* skills acted, shape (m,).

        The null distribution of :class:`sporadic.skills.VoteModel` with ``method="ratio"``.
        """
        b = self._check_skill_id(skill)
        a = self.step_arrays()
        m = (a["skill"] != b) & np.isfinite(a["error_before"][:, b])
        return a["error_after"][m, b] - a["error_before"][m, b]

    def run_arrays(self) -> dict[str, np.ndarray]:
        """The runs as arrays.

        ``skill, region_from, region_to, duration, n_steps, t_start`` (N,), ``rewards``
        (N, n_drives), ``end`` (N,) index into :data:`END_REASONS`, ``chosen`` (N,) index
        into :data:`CHOICE_KINDS`.
        """
        R = self.runs
        return {
            "skill": np.array([r.skill for r in R], dtype=np.int64),
            "region_from": np.array([r.region_from for r in R], dtype=np.int64),
            "region_to": np.array([r.region_to for r in R], dtype=np.int64),
            "duration": np.array([r.duration for r in R], dtype=np.float64),
            "n_steps": np.array([r.n_steps for r in R], dtype=np.int64),
            "t_start": np.array([r.t_start for r in R], dtype=np.float64),
            "rewards": np.array([r.rewards for r in R], dtype=np.float64).reshape(
                -1, len(DRIVE_NAMES)
            ),
            "end": np.array([END_REASONS.index(r.end) for r in R], dtype=np.int64),
            "chosen": np.array([CHOICE_KINDS.index(r.chosen) for r in R], dtype=np.int64),
        }
