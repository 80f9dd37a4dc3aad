"""Episodes of an agent: one way of living them, for training, testing and living on.

:func:`run_episode` is the one loop over episodes: the agent chooses and runs skills
(:meth:`~sporadic.strategy.Agent.step`, over :meth:`~sporadic.strategy.Agent.run_skill`)
until a run's event ends the episode, or the time limit, or the caller's ``on_run`` says
stop. Its users differ only in the starts, the task and what they count:

* :func:`train_agent` -- episodes with random starts (robot pose, ball, battery level)
  until a budget of simulated seconds is spent; the agent explores and learns;
* :func:`edge_trials` -- test episodes from random starts with a full battery: does the
  agent bring the ball to the platform's edge within a time limit?
* :func:`live` -- continuous living with both drives for a stretch of simulated time:
  balls that reach the edge are replaced by a new one elsewhere; how often does the
  battery run empty?
* :func:`delivery_trials` -- test episodes of the delivery task (a ball onto the platform),
  from starts the caller makes;
* :func:`practice` -- exploring and learning in delivery episodes for a stretch of time.

Agents of several robots of one world live together through :func:`step_agents` (one
control step of all of them: every agent's :meth:`~sporadic.strategy.Agent.act`, one
``world.step(commands)``, every agent's :meth:`~sporadic.strategy.Agent.observe_step`) and
:func:`live_together` (that, for a stretch of simulated time).

A *respawn* (after a ball reached the edge while living) is a world reset with every
robot kept at its pose and a new random ball; the drives' levels are carried over. A
training episode's battery level is drawn after the reset; both write the drives' public
``battery`` / ``satisfaction`` attributes, since ``World.reset`` only knows the
configured initial level.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from sporadic.rng import check_random_state
from sporadic.skills.base import Skill, Trials
from sporadic.strategy._steplog import run_arrays
from sporadic.strategy.agent import Agent, idle_commands
from sporadic.strategy.rules import DELIVERY_TASK, EDGE_TASK, END_REASONS, Task
from sporadic.strategy.runs import SkillRun
from sporadic.strategy.strategies import StrategyLayer
from sporadic.world import StepReport, World, WorldConfig

__all__ = [
    "DeliveryTrials",
    "EdgeTrials",
    "Episode",
    "LearningLog",
    "LivingReport",
    "delivery_trials",
    "edge_trials",
    "live",
    "live_together",
    "practice",
    "run_episode",
    "step_agents",
    "train_agent",
]

#: ``reset(world, rng)``: make an episode's start.
Reset = Callable[[World, np.random.Generator], None]

# a run cut at the episode's limit ends on it up to rounding
_CUT_TOL = 1e-9


@dataclass(frozen=True)
class Episode:
    """One episode of an agent (:func:`run_episode`).

    Attributes
    ----------
    runs : list of SkillRun
        Its skill runs, in order.
    seconds : float
        Simulated seconds it lasted.
    end : str
        The event that ended it (:data:`~sporadic.strategy.rules.END_REASONS`), ``"time"``
        (the time limit) or ``"stopped"`` (``on_run`` said stop).
    success : bool
        Whether ``end`` is one of the task's goals.
    """

    runs: list[SkillRun]
    seconds: float
    end: str
    success: bool

    @property
    def skills(self) -> list[int]:
        """The skill ids run, in order."""
        return [r.skill for r in self.runs]


def run_episode(
    agent: Agent,
    time_limit: float,
    *,
    explore: bool = True,
    learn: bool = True,
    task: Task | None = None,
    cut_runs: bool = False,
    on_run: Callable[[SkillRun], bool | None] | None = None,
    on_step: Callable[[World], None] | None = None,
) -> Episode:
    """Live one episode from the world's current state: choose and run skills until it ends.

    The caller has reset the world and called ``agent.begin_episode()``.

    Parameters
    ----------
    agent : Agent
        The agent; it lives in its own world.
    time_limit : float
        Simulated seconds; no run starts after them.
    explore, learn : bool, default True
        Passed to :meth:`~sporadic.strategy.Agent.step`.
    task : Task, optional
        The events that end a run and the episode, and the goals (default ``agent.task``).
    cut_runs : bool, default False
        Cut the last run at the time limit (``max_time``); else it runs to its own end.
    on_run : callable, optional
        ``on_run(run)`` after every run; a true return ends the episode (``"stopped"``)
        unless the run's event or the time limit ended it first.
    on_step : callable, optional
        ``on_step(world)`` after every control step.

    Returns
    -------
    Episode
    """
    task = agent.task if task is None else task
    tol = _CUT_TOL if cut_runs else 0.0
    start, runs, end = agent.age, [], "time"
    if time_limit <= tol:
        return Episode(runs, 0.0, end, False)
    while True:
        left = time_limit - (agent.age - start)
        run = agent.step(explore=explore, learn=learn, task=task,
                         max_time=left if cut_runs else None, on_step=on_step)
        runs.append(run)
        stop = bool(on_run(run)) if on_run is not None else False
        if run.ends_episode:
            end = run.end
            break
        if agent.age - start >= time_limit - tol:
            break
        if stop:
            end = "stopped"
            break
    return Episode(runs, agent.age - start, end, end in task.goals)


# ---------------------------------------------------------------------- many agents, one world
def step_agents(
    agents: Sequence[Agent], *, explore: bool = True, learn: bool = True
) -> tuple[StepReport, list[SkillRun | None]]:
    """One control step of every agent of one world: act, ``world.step``, observe_step.

    Robots without an agent stand still with open paddles (:func:`idle_commands`). Each
    agent starts a new skill run when its last one ended (``explore``, ``learn``).

    Returns
    -------
    report : StepReport
        The world's report of the step.
    finished : list of (SkillRun or None)
        Per agent, the run that ended at this step.
    """
    if not agents:
        raise ValueError("agents: expected at least one agent")
    world = agents[0].world
    robots = [a.robot for a in agents]
    if any(a.world is not world for a in agents) or len(set(robots)) != len(robots):
        raise ValueError(
            f"agents: expected agents of one world, one per robot; got robots {robots}"
        )
    cmd = idle_commands(world)
    for a in agents:
        # a running skill acts on the perception its last step observed
        cmd[a.robot] = a.act(explore=explore, learn=learn)
    report = world.step(cmd)
    return report, [a.observe_step(report) for a in agents]


def live_together(
    agents: Sequence[Agent], seconds: float, *, explore: bool = True, learn: bool = True
) -> list[list[SkillRun]]:
    """Live ``seconds`` of simulated time together (:func:`step_agents` per control step).

    The caller has reset the world and called every agent's ``begin_episode()``; an agent
    whose run ends its episode must have an ``on_event`` that goes on (else the next step
    raises). Returns, per agent, the runs that ended meanwhile.
    """
    if not agents:
        raise ValueError("agents: expected at least one agent")
    world = agents[0].world
    n = max(1, int(math.ceil(seconds / world.config.control_dt - 1e-9)))
    done: list[list[SkillRun]] = [[] for _ in agents]
    for _ in range(n):
        _, finished = step_agents(agents, explore=explore, learn=learn)
        for k, run in enumerate(finished):
            if run is not None:
                done[k].append(run)
    return done


# ---------------------------------------------------------------------- starts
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


# ---------------------------------------------------------------------- training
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
        return np.array([e in EDGE_TASK.goals for e in self.episode_end], dtype=bool)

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
    rng = check_random_state(seed)
    if agent is None:
        world = World(world_config)
        agent = Agent(
            world, skills, seed=np.random.default_rng(rng.integers(2**63)), **agent_kwargs
        )
    world = agent.world
    goals = EDGE_TASK.goals

    def respawn(end: str) -> bool:
        if end in goals:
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
                edges = [0]

                def on_run(run: SkillRun, edges: list[int] = edges) -> bool:
                    edges[0] += run.end in goals
                    t_end.append(agent.age - age0)
                    n_reg.append(agent.layer.abstraction.n_regions_)
                    bar.advance(run.duration, agent, sum(ep_edges) + edges[0], len(ep_end) + 1)
                    return agent.age - age0 >= budget_s

                ep = run_episode(agent, episode_s, task=EDGE_TASK, on_run=on_run)
                ep_dur.append(agent.age - start)
                ep_end.append("budget" if ep.end == "stopped" else ep.end)
                ep_edges.append(edges[0])
    finally:
        agent.on_event = saved_hook
    ra = run_arrays(agent.runs[n_runs0:])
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
class EdgeTrials(Trials):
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

    end: list[str]
    skills: list[list[str]] = field(default_factory=list)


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
    rng = check_random_state(seed)
    w = agent.world
    succ, times, ends, sks = [], [], [], []
    for _ in range(int(n)):
        w.reset(seed=rng)
        _set_levels(w, battery=battery)
        agent.begin_episode()
        ep = run_episode(agent, time_limit, explore=False, learn=learn, task=EDGE_TASK)
        succ.append(ep.success and ep.seconds <= time_limit + 1e-9)
        times.append(ep.seconds)
        ends.append(ep.end)
        sks.append([agent.skill_names[b] for b in ep.skills])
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
    rng = check_random_state(seed)
    w = agent.world
    w.reset(seed=rng)
    _set_levels(w, battery=battery)
    counts = dict.fromkeys(END_REASONS, 0)
    goals = EDGE_TASK.goals

    def go_on(end: str) -> bool:
        counts[end] += 1
        if end in goals:
            _respawn(w, rng)
        elif end == "empty":
            _set_levels(w, battery=battery)
        else:  # tipped
            lv = w.energy_drives[agent.robot].battery
            w.reset(seed=rng)
            _set_levels(w, battery=lv)
        return True

    levels, ts = [], []
    per_skill = dict.fromkeys(agent.skill_names, 0.0)
    start = agent.age

    def on_run(run: SkillRun) -> None:
        per_skill[agent.skill_names[run.skill]] += run.duration
        levels.append(w.energy_drives[agent.robot].battery)
        ts.append(agent.age - start)

    saved_hook = agent.on_event
    agent.on_event = go_on
    agent.begin_episode()
    try:
        run_episode(agent, seconds, explore=explore, learn=learn, task=EDGE_TASK, on_run=on_run)
    finally:
        agent.on_event = saved_hook
    empty, tipped = counts["empty"], counts["tipped"]
    edges = sum(counts[e] for e in goals)
    return LivingReport(
        battery_empty=empty,
        edges=edges,
        tipped=tipped,
        seconds=agent.age - start,
        battery=np.asarray(levels),
        t=np.asarray(ts),
        skill_seconds=per_skill,
    )


# ---------------------------------------------------------------------- the delivery task
@dataclass(frozen=True)
class DeliveryTrials(Trials):
    """Outcome of :func:`delivery_trials`.

    Attributes
    ----------
    success : ndarray of bool, shape (n,)
        A ball was delivered onto the platform within the time limit.
    time : ndarray of shape (n,)
        Simulated seconds until then, or until the episode stopped.
    skills : list of list of str
        The skills run in each episode, in order.
    """

    skills: list[list[str]]


def delivery_trials(
    agent: Agent,
    n: int,
    seed: int | np.random.Generator | None = None,
    *,
    time_limit: float = 60.0,
    reset: Reset | None = None,
    on_step: Callable[[World], None] | None = None,
    stop_after_failures: int | None = None,
) -> DeliveryTrials:
    """Test episodes: from random starts (full battery), put the ball onto the platform.

    The agent follows its strategy without exploring and without learning, in the delivery
    task (:data:`~sporadic.strategy.rules.DELIVERY_TASK`; the last run is cut at the time
    limit). An episode succeeds when a ball is delivered (or lies at rest on the platform)
    within ``time_limit``. ``reset(world, rng)`` makes the starts (default
    ``world.reset(seed=rng)``);
    ``on_step(world)`` is called after every control step. With ``stop_after_failures``
    the trials stop after that many failures (a sequential test: e.g. 5 failures of 20
    decide that the success is below 80 %); the result then holds the episodes run.
    """
    if isinstance(n, bool) or not isinstance(n, numbers.Integral) or n < 1:
        raise ValueError(f"n must be an int >= 1 (test episodes); got {n!r}")
    rng = check_random_state(seed)
    out, failures = [], 0
    for _ in range(int(n)):
        ep = _delivery_episode(agent, rng, time_limit, explore=False, learn=False, reset=reset,
                               on_step=on_step)
        out.append(ep)
        failures += not ep.success
        if stop_after_failures is not None and failures >= stop_after_failures:
            break
    return DeliveryTrials(
        np.array([ep.success for ep in out], dtype=bool),
        np.array([ep.seconds for ep in out]),
        [[agent.skill_names[b] for b in ep.skills] for ep in out],
    )


def practice(
    agent: Agent,
    seconds: float,
    seed: int | np.random.Generator | None = None,
    *,
    episode_time: float = 60.0,
    reset: Reset | None = None,
) -> float:
    """Live for ``seconds`` (simulated) exploring and learning, episodes from random starts.

    The agent's own exploration rule chooses (optimism for skills untried in a region,
    epsilon-random, else greedy), every run is logged and the strategy re-solved, in the
    delivery task (:data:`~sporadic.strategy.rules.DELIVERY_TASK`). Returns the simulated
    seconds spent (at least ``seconds`` unless 0 was asked). ``reset(world, rng)`` makes the
    starts (default ``world.reset(seed=rng)``).
    """
    rng = check_random_state(seed)
    spent = 0.0
    while spent < seconds - 1e-9:
        ep = _delivery_episode(agent, rng, min(episode_time, seconds - spent + agent.dt),
                               explore=True, learn=True, reset=reset)
        spent += max(ep.seconds, agent.dt)
    return spent


def _delivery_episode(agent: Agent, rng: np.random.Generator, time_limit: float, *,
                      explore: bool, learn: bool, reset: Reset | None,
                      on_step: Callable[[World], None] | None = None) -> Episode:
    if reset is None:
        agent.world.reset(seed=rng)
    else:
        reset(agent.world, rng)
    agent.begin_episode()
    return run_episode(agent, time_limit, explore=explore, learn=learn, task=DELIVERY_TASK,
                       cut_runs=True, on_step=on_step)
