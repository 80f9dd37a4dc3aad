"""Living in the world: training an :class:`~sporadic.strategy.agent.Agent`, and evaluating it.

* :func:`train_agent` -- episodes with random starts (robot pose, ball, battery level)
  until a budget of simulated seconds is spent; the agent explores and learns.
* :func:`edge_trials` -- test episodes from random starts with a full battery: does the
  agent bring the ball to the platform's edge within a time limit?
* :func:`live` -- continuous living with both drives for a stretch of simulated time:
  balls that reach the edge are replaced by a new one elsewhere; how often does the
  battery run empty?
* :func:`imitator_skills`, the imitator's skill set, with the learned approach-charger
  skill (:func:`learned_charger`, wrapped by :class:`ChargeOnArrival` to wait on the spot
  until charged) or its handcrafted stand-in :class:`ApproachCharger`.

A *respawn* (after a ball reached the edge while living) is a world reset with every
robot kept at its pose and a new random ball; the drives' levels are carried over. A
training episode's battery level is drawn after the reset; both write the drives' public
``battery`` / ``satisfaction`` attributes, since ``World.reset`` only knows the
configured initial level.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from sporadic.skills.base import Skill
from sporadic.skills.errors import approach_charger_error
from sporadic.skills.handcrafted import ApproachBall, PushBall, pose_from_landmarks
from sporadic.skills.wrappers import SearchFirst, Unstick
from sporadic.strategy.agent import END_REASONS, Agent, SkillRun
from sporadic.strategy.strategies import StrategyLayer
from sporadic.world import CONTROL_DT, DRIVE_NAMES, Observation, World, WorldConfig
from sporadic.world._mjcf import CHARGER_CENTER, PLATFORM_CENTER, PLATFORM_SIZE

__all__ = [
    "CHARGER_SEED",
    "CHARGER_TRACES",
    "ApproachCharger",
    "ChargeOnArrival",
    "EdgeTrials",
    "LearningLog",
    "LivingReport",
    "edge_trials",
    "imitator_skills",
    "learned_charger",
    "live",
    "train_agent",
]

TASK_ENDS = ("edge", "delivered")
"""Run ends that count as the task done (the imitator's best is the edge)."""


# ---------------------------------------------------------------------- the charger stand-in
def _segment_hits_square(p: np.ndarray, q: np.ndarray, c: np.ndarray, half: float) -> bool:
    t = np.linspace(0.0, 1.0, 41)[:, None]
    pts = p[None, :] + t * (q - p)[None, :]
    return bool(np.any(np.all(np.abs(pts - c[None, :]) < half, axis=1)))


class ApproachCharger:
    """Drive to the charging spot and stay on it until the battery is full (stand-in).

    A handcrafted stand-in for the imitator's *learned* approach-charger skill (error
    :func:`~sporadic.skills.errors.approach_charger_way_error` over the way round the
    platform): it steers
    by the charger's bearing (``omega = 2 theta_c``, ``v = 0.5 cos^3(theta_c) min(1, d_c)``
    m/s), going round the platform by its nearest free corner when the platform is in the
    way (the pose comes from the two landmarks), stops within ``dock_radius`` of the
    spot's centre, and waits there while charging.

    Done when the battery reaches ``full`` while on the spot, or after ``timeout`` s.

    Parameters
    ----------
    full : float, default 0.98
    dock_radius : float, default 0.15
    timeout : float, default 150.0
    platform_center, charger_center, platform_size :
        The map.
    """

    name = "approach_charger"

    def __init__(
        self,
        full: float = 0.98,
        dock_radius: float = 0.15,
        timeout: float = 150.0,
        platform_center: Sequence[float] = PLATFORM_CENTER,
        charger_center: Sequence[float] = CHARGER_CENTER,
        platform_size: float = PLATFORM_SIZE,
    ) -> None:
        self.full = full
        self.dock_radius = dock_radius
        self.timeout = timeout
        self.platform_center = tuple(platform_center)
        self.charger_center = tuple(charger_center)
        self.platform_size = platform_size
        self.start(None)

    def error(self, obs: Observation) -> float:
        """:func:`~sporadic.skills.errors.approach_charger_error`."""
        return float(approach_charger_error(obs))

    def start(self, obs: Observation | None) -> None:
        """Reset the step counter and the detour."""
        self.steps = 0
        self._corner: np.ndarray | None = None

    def _via(self, pose: np.ndarray) -> np.ndarray:
        c = np.asarray(self.platform_center, dtype=float)
        goal = np.asarray(self.charger_center, dtype=float)
        half = 0.5 * self.platform_size
        if self._corner is not None:
            if float(np.linalg.norm(self._corner - pose[:2])) > 0.3:
                return self._corner
            self._corner = None
        if not _segment_hits_square(pose[:2], goal, c, half + 0.4):
            return goal
        best, best_len = goal, math.inf
        for sx in (-1.0, 1.0):
            for sy in (-1.0, 1.0):
                q = c + (half + 0.75) * np.array([sx, sy])
                if _segment_hits_square(pose[:2], q, c, half + 0.3):
                    continue
                length = float(np.linalg.norm(q - pose[:2]) + np.linalg.norm(goal - q))
                if length < best_len:
                    best, best_len = q, length
        self._corner = None if best is goal else best
        return best

    def act(self, obs: Observation, actuators: np.ndarray) -> np.ndarray:
        """Command (4,): drive to the spot with open paddles and the lift down, then wait."""
        self.steps += 1
        if obs.d_c <= self.dock_radius:
            return np.array([0.0, 0.0, 1.0, 0.0])
        pose = pose_from_landmarks(obs, self.platform_center, self.charger_center)
        target = self._via(pose)
        dx, dy = target[0] - pose[0], target[1] - pose[1]
        dist = math.hypot(dx, dy)
        bearing = (math.atan2(dy, dx) - pose[2] + math.pi) % (2 * math.pi) - math.pi
        omega = float(np.clip(2.0 * bearing, -1.5, 1.5))
        v = 0.5 * max(0.0, math.cos(bearing)) ** 3 * min(1.0, dist)
        return np.array([v, omega, 1.0, 0.0])

    def done(self, obs: Observation) -> bool:
        """Charged on the spot, or timed out."""
        if obs.d_c <= self.dock_radius + 0.1 and obs.battery >= self.full:
            return True
        return self.steps * CONTROL_DT >= self.timeout - 1e-9


class ChargeOnArrival:
    """Run an approach-charger skill, stop on the spot and wait there until charged.

    A learned approach-charger skill steers by the charger's error; it does not know that
    a battery has to fill on the spot, and its stopping rule (no improvement for
    ``patience`` steps) also fires when it was knocked off course (a ball in the way, a
    turn on the spot that first raises the error). This wrapper adds only *when* to stop,
    never how to steer:

    * it runs the wrapped skill; the first time the robot is within ``dock_radius`` of
      the charger's centre (or the skill is done there) it stands still while the battery
      rises, until ``full`` (or until the battery has not risen for ``patience`` s: not
      on the spot after all);
    * if the wrapped skill ends away from the spot, it is started again from where the
      robot is, until ``retry`` s have passed since the run began (0: never).

    Same name and error as the wrapped skill.

    Parameters
    ----------
    skill : Skill
        The approach-charger skill.
    full : float, default 0.98
    dock_radius : float, default 0.35
        The charging spot's radius is 0.4 m (of the robot's axle centre).
    patience : float, default 2.0
    retry : float, default 30.0
        Seconds since the start within which a skill that ended off the spot is restarted.

    Attributes
    ----------
    restarts : int
        Restarts of the wrapped skill in the current run.
    """

    def __init__(
        self,
        skill: Skill,
        full: float = 0.98,
        dock_radius: float = 0.35,
        patience: float = 2.0,
        retry: float = 30.0,
    ) -> None:
        self.skill = skill
        self.name = skill.name
        self.full = full
        self.dock_radius = dock_radius
        self.patience = patience
        self.retry = retry
        self.start(None)

    def error(self, obs: Observation) -> float:
        """The wrapped skill's error."""
        return float(self.skill.error(obs))

    def start(self, obs: Observation | None) -> None:
        """Start the wrapped skill."""
        self._waiting = False
        self._best = -1.0
        self._since = 0
        self._steps = 0
        self.restarts = 0
        if obs is not None:
            self.skill.start(obs)

    def act(self, obs: Observation, actuators: np.ndarray) -> np.ndarray:
        """The wrapped skill's command, then standing still with open paddles."""
        if self._waiting:
            return np.array([0.0, 0.0, 1.0, 0.0])
        return np.asarray(self.skill.act(obs, actuators), dtype=float)

    def done(self, obs: Observation) -> bool:
        """Charged, or the wrapped skill ended away from the spot and no retry is left."""
        self._steps += 1
        if not self._waiting:
            arrived = obs.d_c <= self.dock_radius
            if not arrived and not self.skill.done(obs):
                return False
            if not arrived:
                if self._steps * CONTROL_DT < self.retry - 1e-9:
                    self.skill.start(obs)
                    self.restarts += 1
                    return False
                return True
            if obs.battery >= self.full:
                return True
            self._waiting = True
            self._best, self._since = obs.battery, 0
            return False
        if obs.battery >= self.full:
            return True
        if obs.battery > self._best + 1e-9:
            self._best, self._since = obs.battery, 0
        else:
            self._since += 1
        return self._since * CONTROL_DT >= self.patience


CHARGER_TRACES = 2000
"""Exploration traces of the approach-charger skill that :func:`imitator_skills` learns."""
CHARGER_SEED = 1
"""Seed of that exploration and learning (``learn_approach_charger(rng=CHARGER_SEED)``)."""

_LEARNED_CHARGERS: dict[tuple[int, int], Skill] = {}


def learned_charger(n_traces: int = CHARGER_TRACES, seed: int = CHARGER_SEED) -> Skill:
    """The learned approach-charger skill, explored and learned once per process.

    ``learn_approach_charger(None, n_traces, rng=seed).skill`` (about 30 s wall for 2,000
    traces), kept for later calls with the same arguments; every call returns its own
    copy (a skill keeps its stopping rule's state).
    """
    import copy

    from sporadic.skills.explore import learn_approach_charger

    key = (int(n_traces), int(seed))
    if key not in _LEARNED_CHARGERS:
        _LEARNED_CHARGERS[key] = learn_approach_charger(None, key[0], rng=key[1]).skill
    return copy.deepcopy(_LEARNED_CHARGERS[key])


def imitator_skills(
    approach_ball: Skill | None = None,
    approach_charger: Skill | None = None,
    *,
    handcrafted_charger: bool = False,
    charger_traces: int = CHARGER_TRACES,
    charger_seed: int = CHARGER_SEED,
    reflexes: bool = True,
) -> list[Skill]:
    """The imitator's skill set: approach ball, approach goal (no lift), approach charger.

    Parameters
    ----------
    approach_ball : Skill, optional
        The learned approach-ball skill (``sporadic.skills.explore.learn_approach_ball``);
        default the handcrafted :class:`~sporadic.skills.handcrafted.ApproachBall`.
    approach_charger : Skill, optional
        The learned approach-charger skill (wrapped in :class:`ChargeOnArrival`); default
        the one :func:`learned_charger` learns (``charger_traces``, ``charger_seed``), or
        with ``handcrafted_charger`` the stand-in :class:`ApproachCharger`.
    handcrafted_charger : bool, default False
        Use the handcrafted stand-in instead of a learned charger (for comparison, and for
        fast tests: it needs no exploration).
    charger_traces, charger_seed : int
        Exploration of the default learned charger.
    reflexes : bool, default True
        What a robot that lives on its own needs besides its laws
        (:mod:`sporadic.skills.wrappers`): a given (learned) approach ball searches while no
        ball is in view (:class:`~sporadic.skills.wrappers.SearchFirst`), and every skill
        backs off when it drives but the robot does not move
        (:class:`~sporadic.skills.wrappers.Unstick`). False: the bare skills.

    Returns
    -------
    list of Skill
        ``[approach_ball, PushBall(), approach_charger]``. The approach goal without a lift
        is the handcrafted :class:`~sporadic.skills.handcrafted.PushBall` (get behind the
        ball, push it to the platform's side): the handcrafted ``ApproachGoal`` needs a
        lifted ball and gives up at once without one.
    """
    if approach_charger is not None and handcrafted_charger:
        raise ValueError(
            "approach_charger is given and handcrafted_charger=True; give one of them"
        )
    if handcrafted_charger:
        charger: Skill = ApproachCharger()
    else:
        inner = learned_charger(charger_traces, charger_seed) if approach_charger is None else (
            approach_charger
        )
        charger = ChargeOnArrival(inner)
    ball: Skill = ApproachBall() if approach_ball is None else approach_ball
    skills = [ball, PushBall(), charger]
    if reflexes:
        if approach_ball is not None:  # the handcrafted ApproachBall searches already
            skills[0] = SearchFirst(ball)
        skills = [Unstick(s) for s in skills]
    return skills


# ---------------------------------------------------------------------- episodes
def _set_levels(world: World, battery: float | None = None, task: float | None = None) -> None:
    for i in range(world.n_robots):
        if battery is not None:
            world.energy_drives[i].battery = float(battery)
        if task is not None:
            world.task_drives[i].satisfaction = float(task)


def _respawn(world: World, rng: np.random.Generator) -> None:
    """New random ball(s), robots kept where they are, drive levels carried over."""
    levels = [
        (e.battery, t.satisfaction)
        for e, t in zip(world.energy_drives, world.task_drives, strict=True)
    ]
    world.reset(seed=rng, robot_poses=world.robot_poses())
    for i, (b, s) in enumerate(levels):
        world.energy_drives[i].battery = b
        world.task_drives[i].satisfaction = s


@dataclass
class LearningLog:
    """What happened while learning, one row per run and per episode.

    Attributes
    ----------
    t : ndarray (n_runs,)
        The agent's age (s) at the end of each run.
    n_regions : ndarray (n_runs,)
        Number of regions after it (and after any split/merge it triggered).
    rewards : ndarray (n_runs, n_drives)
    skill, end, chosen : ndarray (n_runs,)
        Skill id, end (index into END_REASONS), how chosen (index into CHOICE_KINDS).
    episode_start, episode_duration : ndarray (n_episodes,)
    episode_end : list of str
        END_REASONS of the run that ended it, or ``"time"`` (episode limit) / ``"budget"``.
    episode_edges : ndarray (n_episodes,)
        Balls brought to the edge (or delivered) in each episode (at most 1 unless
        training was ``continuing``).
    skill_names : list of str
    wall_seconds : float
    """

    t: np.ndarray
    n_regions: np.ndarray
    rewards: np.ndarray
    skill: np.ndarray
    end: np.ndarray
    chosen: np.ndarray
    episode_start: np.ndarray
    episode_duration: np.ndarray
    episode_end: list[str]
    skill_names: list[str]
    wall_seconds: float = 0.0
    episode_edges: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    @property
    def episode_success(self) -> np.ndarray:
        """Whether a ball reached the edge (or was delivered) in each episode, (n_episodes,)."""
        if self.episode_edges.size == len(self.episode_end):
            return self.episode_edges > 0
        return np.array([e in TASK_ENDS for e in self.episode_end], dtype=bool)

    def regions_at(self, times: Sequence[float]) -> np.ndarray:
        """Number of regions at the given ages (s) (0 before the first run)."""
        idx = np.searchsorted(self.t, np.asarray(times, dtype=float), side="right") - 1
        return np.where(idx >= 0, self.n_regions[np.clip(idx, 0, None)], 0)


def train_agent(
    world_config: WorldConfig | None,
    skills: Sequence[Skill],
    budget_s: float,
    seed: int | np.random.Generator | None = None,
    progress: bool = True,
    *,
    episode_s: float = 180.0,
    battery_range: tuple[float, float] = (0.05, 1.0),
    continuing: bool = False,
    agent: Agent | None = None,
    **agent_kwargs,
) -> tuple[StrategyLayer, LearningLog]:
    """Live in a world for ``budget_s`` simulated seconds, exploring and learning.

    Episodes start from a world reset with random starts (robot pose, ball) and a battery
    level drawn uniformly from ``battery_range``; one ends when a run ends it (the ball at
    the edge or delivered, the robot tipped, the battery empty) or after ``episode_s``.
    With ``continuing`` a ball at the edge (or delivered) is instead replaced by a new one
    (respawn) and the episode goes on; the SMDP then sees the respawn as part of the
    world's dynamics, as in :func:`live`.

    Parameters
    ----------
    world_config : WorldConfig or None
        The world to live in (default ``WorldConfig()``).
    skills : sequence of Skill
        The skill set (see :func:`imitator_skills`).
    budget_s : float
        Simulated seconds of living.
    seed : int, Generator or None
        Drives the starts and the agent's exploration; same seed, same log.
    progress : bool, default True
        Show a rich progress bar.
    episode_s : float, default 180.0
        Longest episode (simulated s).
    battery_range : (float, float), default (0.05, 1.0)
        Range of the battery level drawn at the start of every episode.
    continuing : bool, default False
        Respawn the ball after the task is done instead of ending the episode.
    agent : Agent, optional
        Continue training this agent (its world is used; ``world_config`` is ignored).
    **agent_kwargs :
        Passed to :class:`~sporadic.strategy.agent.Agent`.

    Returns
    -------
    (StrategyLayer, LearningLog)
    """
    import time as _time

    if not (isinstance(budget_s, int | float) and math.isfinite(budget_s) and budget_s > 0):
        raise ValueError(f"budget_s: expected simulated seconds > 0; got {budget_s!r}")
    lo, hi = battery_range
    if not 0.0 < lo <= hi <= 1.0:
        raise ValueError(f"battery_range: expected 0 < low <= high <= 1; got {battery_range!r}")
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    if agent is None:
        world = World(world_config)
        agent = Agent(
            world, skills, seed=np.random.default_rng(rng.integers(2**63)), **agent_kwargs
        )
    world = agent.world

    def respawn(end: str) -> bool:
        if end in TASK_ENDS:
            _respawn(world, rng)
            return True
        return False

    saved_hook = agent.on_event
    agent.on_event = respawn if continuing else None
    t0_wall = _time.perf_counter()
    age0 = agent.age
    n_runs0 = len(agent.runs)
    t_end: list[float] = []
    n_reg: list[int] = []
    ep_start: list[float] = []
    ep_dur: list[float] = []
    ep_end: list[str] = []
    ep_edges: list[int] = []
    try:
        bar = _Progress(budget_s, enabled=progress)
        with bar:
            while agent.age - age0 < budget_s:
                world.reset(seed=rng)
                _set_levels(world, battery=rng.uniform(lo, hi))
                agent.begin_episode()
                start = agent.age
                ep_start.append(start - age0)
                end = "time"
                edges = 0
                while True:
                    run = agent.step()
                    edges += run.end in TASK_ENDS
                    t_end.append(agent.age - age0)
                    n_reg.append(agent.layer.abstraction.n_regions_)
                    bar.advance(run.duration, agent, sum(ep_edges) + edges, len(ep_end) + 1)
                    if run.ends_episode:
                        end = run.end
                        break
                    if agent.age - start >= episode_s:
                        break
                    if agent.age - age0 >= budget_s:
                        end = "budget"
                        break
                ep_dur.append(agent.age - start)
                ep_end.append(end)
                ep_edges.append(edges)
    finally:
        agent.on_event = saved_hook
    runs = agent.runs[n_runs0:]
    ra = _run_arrays(runs)
    log = LearningLog(
        t=np.asarray(t_end),
        n_regions=np.asarray(n_reg, dtype=np.int64),
        rewards=ra["rewards"],
        skill=ra["skill"],
        end=ra["end"],
        chosen=ra["chosen"],
        episode_start=np.asarray(ep_start),
        episode_duration=np.asarray(ep_dur),
        episode_end=ep_end,
        skill_names=agent.skill_names,
        wall_seconds=_time.perf_counter() - t0_wall,
        episode_edges=np.asarray(ep_edges, dtype=np.int64),
    )
    return agent.layer, log


def _run_arrays(runs: Sequence[SkillRun]) -> dict[str, np.ndarray]:
    from sporadic.strategy.agent import CHOICE_KINDS

    return {
        "skill": np.array([r.skill for r in runs], dtype=np.int64),
        "end": np.array([END_REASONS.index(r.end) for r in runs], dtype=np.int64),
        "chosen": np.array([CHOICE_KINDS.index(r.chosen) for r in runs], dtype=np.int64),
        "rewards": np.array([r.rewards for r in runs], dtype=np.float64).reshape(
            -1, len(DRIVE_NAMES)
        ),
    }


class _Progress:
    """A rich progress bar over simulated seconds (a no-op when disabled)."""

    def __init__(self, total: float, enabled: bool) -> None:
        self.total, self.enabled = total, enabled
        self._p = None

    def __enter__(self) -> _Progress:
        if self.enabled:
            from rich.console import Console
            from rich.progress import (
                BarColumn,
                Progress,
                TextColumn,
                TimeElapsedColumn,
                TimeRemainingColumn,
            )

            self._p = Progress(
                TextColumn("living"),
                BarColumn(),
                TextColumn("{task.completed:>7.0f}/{task.total:.0f} s sim"),
                TextColumn("{task.fields[info]}"),
                TimeElapsedColumn(),
                TimeRemainingColumn(),
                console=Console(stderr=True),  # stdout stays for results
            )
            self._p.__enter__()
            self._task = self._p.add_task("living", total=self.total, info="")
        return self

    def advance(self, seconds: float, agent: Agent, edges: int, episodes: int) -> None:
        if self._p is None:
            return
        info = f"regions={agent.layer.abstraction.n_regions_} edges={edges} episode={episodes}"
        self._p.update(self._task, advance=seconds, info=info)

    def __exit__(self, *exc: object) -> None:
        if self._p is not None:
            self._p.__exit__(*exc)


# ---------------------------------------------------------------------- evaluation
@dataclass(frozen=True)
class EdgeTrials:
    """Outcome of :func:`edge_trials`.

    Attributes
    ----------
    success : ndarray of bool (n,)
        The ball reached the platform's edge (or the platform) within the time limit.
    time : ndarray (n,)
        Simulated seconds until then, or until the episode stopped.
    end : list of str
        Why each episode stopped: a run end (END_REASONS) or ``"time"``.
    skills : list of list of str
        The skills run in each episode, in order.
    """

    success: np.ndarray
    time: np.ndarray
    end: list[str]
    skills: list[list[str]] = field(default_factory=list)

    @property
    def rate(self) -> float:
        """Fraction of successful episodes."""
        return float(self.success.mean()) if self.success.size else 0.0


def edge_trials(
    agent: Agent,
    n: int,
    seed: int | np.random.Generator | None = None,
    *,
    time_limit: float = 120.0,
    battery: float = 1.0,
    learn: bool = False,
) -> EdgeTrials:
    """Test episodes: from random starts, bring the ball to the platform's edge.

    The agent follows its strategies without exploring (``explore=False``) and, by
    default, without learning.
    """
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    w = agent.world
    succ, times, ends, sks = [], [], [], []
    for _ in range(int(n)):
        w.reset(seed=rng)
        _set_levels(w, battery=battery)
        agent.begin_episode()
        start = agent.age
        end, names = "time", []
        while agent.age - start < time_limit:
            run = agent.step(explore=False, learn=learn)
            names.append(agent.skill_names[run.skill])
            if run.ends_episode:
                end = run.end
                break
        t = agent.age - start
        ok = end in TASK_ENDS and t <= time_limit + 1e-9
        succ.append(ok)
        times.append(t)
        ends.append(end)
        sks.append(names)
    return EdgeTrials(np.array(succ, dtype=bool), np.array(times), ends, sks)


@dataclass(frozen=True)
class LivingReport:
    """Outcome of :func:`live`.

    Attributes
    ----------
    battery_empty : int
        Times the battery ran empty (each time it was then recharged to the start level).
    edges : int
        Balls brought to the platform's edge (each then replaced by a new one).
    tipped : int
        Times the robot tipped (the world was then reset).
    seconds : float
        Simulated seconds lived.
    battery : ndarray (n_runs,)
        Battery level at the end of each run.
    t : ndarray (n_runs,)
        Time (s since the start) at the end of each run.
    skill_seconds : dict of str to float
        Time spent in each skill.
    """

    battery_empty: int
    edges: int
    tipped: int
    seconds: float
    battery: np.ndarray
    t: np.ndarray
    skill_seconds: dict[str, float]


def live(
    agent: Agent,
    seconds: float,
    seed: int | np.random.Generator | None = None,
    *,
    battery: float = 0.5,
    learn: bool = False,
    explore: bool = False,
) -> LivingReport:
    """Live continuously for ``seconds`` with both drives (by default no learning).

    Starts from a random world reset with the battery at ``battery``. A ball at the edge is
    replaced by a new one (respawn); an empty battery is counted and recharged to
    ``battery``; a tipped robot is counted and the world reset.
    """
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    w = agent.world
    w.reset(seed=rng)
    _set_levels(w, battery=battery)
    counts = dict.fromkeys(END_REASONS, 0)

    def go_on(end: str) -> bool:
        counts[end] += 1
        if end in TASK_ENDS:
            _respawn(w, rng)
        elif end == "empty":
            _set_levels(w, battery=battery)
        else:  # tipped
            lv = w.energy_drives[agent.robot].battery
            w.reset(seed=rng)
            _set_levels(w, battery=lv)
        return True

    saved_hook = agent.on_event
    agent.on_event = go_on
    agent.begin_episode()
    start = agent.age
    levels, ts = [], []
    per_skill = dict.fromkeys(agent.skill_names, 0.0)
    try:
        while agent.age - start < seconds:
            run = agent.step(explore=explore, learn=learn)
            per_skill[agent.skill_names[run.skill]] += run.duration
            levels.append(w.energy_drives[agent.robot].battery)
            ts.append(agent.age - start)
    finally:
        agent.on_event = saved_hook
    empty, tipped = counts["empty"], counts["tipped"]
    edges = sum(counts[e] for e in TASK_ENDS)
    return LivingReport(
        battery_empty=empty,
        edges=edges,
        tipped=tipped,
        seconds=agent.age - start,
        battery=np.asarray(levels),
        t=np.asarray(ts),
        skill_seconds=per_skill,
    )
