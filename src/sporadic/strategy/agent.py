"""An agent that lives in the world and learns its strategy from its own skill runs (Sec. 3.1).

The agent acts one control step at a time, so that any number of agents can live in one
:class:`~sporadic.world.World` and be stepped by one ``world.step(commands)``:

.. code-block:: python

    for agent in agents:                       # agents of one world, one robot each
        agent.begin_episode()                  # after world.reset
    while living:
        commands = idle_commands(world)        # a robot without an agent stands still
        for agent in agents:
            i = agent.robot
            commands[i] = agent.act(world.perceive(i), world.actuator_values(i))
        report = world.step(commands)
        for agent in agents:
            finished = agent.observe_step(report)   # a SkillRun when a run ended, else None

:meth:`Agent.act` starts a skill run when none is going (it chooses the skill, step 3
below) and returns the running skill's command; :meth:`Agent.observe_step` takes the
world's :class:`~sporadic.world.StepReport`, perceives, adds the step's rewards, records the
step and decides whether the run ended (step 4); a run that ended is learned from (step 5)
and returned. The run in progress is :attr:`Agent.current`, a :class:`RunningSkill` with
``.done`` and ``.reason``. :meth:`Agent.run_skill` -- the one loop that runs a skill -- is
this interface driven for one agent with every other robot idle; :meth:`Agent.step` chooses
and runs one skill that way. :attr:`Agent.task` (a :class:`~sporadic.strategy.rules.Task`)
says which events end a run (a ball at the edge, delivered, at rest on the platform, a tipped
robot, an empty battery, a diverged simulation); :mod:`sporadic.strategy.episodes` runs
episodes of an agent.

A skill run, step by step:

1. **Perceive.** The world's :class:`~sporadic.world.Observation` becomes the *region
   vector* (:func:`~sporadic.strategy.rules.region_vector`; the fields and their ranges are
   in :mod:`sporadic.strategy.rules`).
2. **Region.** The nearest prototype's region. Before the first run the current vector
   becomes the first prototype.
3. **Choose** (:meth:`Agent.choose`, the exploration rule
   :class:`~sporadic.strategy.rules.ExplorationRule`): with probability ``optimism(t)`` a
   skill that has been tried fewer than ``optimism_visits`` times in the current region
   (optimism for untried pairs); else with probability ``epsilon(t)`` a uniformly random
   skill; else the strategies' choice :meth:`~sporadic.strategy.DriveStrategies.choose`
   with the world's current motivations (``1 - satisfaction`` of the task and the energy
   drive). Both probabilities decay exponentially in the agent's simulated age ``t``
   (seconds). If no skill has been tried in the region yet, the greedy choice of the
   nearest region that has experience is taken (by prototype distance). With
   ``explore=False`` (evaluation) only the strategies decide. In every case a skill whose
   last run was *unproductive* (it ended in the region it started from without any reward
   gain: a no-op, or stuck) is left out of the next choice, so that the agent does not
   repeat a stuck skill.
4. **Run** the skill: ``start(obs)``, then per control step ``act`` -> ``World.step`` ->
   perceive -> ``done``, until the skill is done, the run times out (``skill_timeout`` s,
   or a shorter ``max_time``), or an event of the task ends the episode. MuJoCo warnings
   raise :class:`~sporadic.world.SimulationDiverged` unless the task ends on
   ``"diverged"``.
5. **Learn.** The run is logged as one SMDP experience (region vector at the start, skill
   id, region vector at the end, reward per drive summed over the run, duration in
   *seconds of simulated time*; the discount ``gamma`` is per second, so a run of
   ``tau`` s is discounted by ``gamma ** tau``). Novel vectors become prototypes of new
   regions; the model is updated and the strategies re-solved after every run (value
   iteration on the changed model). Every ``adapt_every`` runs the regions are split and
   merged (:meth:`~sporadic.strategy.StrategyLayer.adapt`), after which it replans again.

Rewards per drive are :class:`~sporadic.strategy.rules.RewardRule`'s (see
:mod:`sporadic.strategy.rules`), summed over the control steps of a run.

Every control step of every run is also kept (:meth:`Agent.step_arrays`): the skill, the
error of *every* skill before and after the step and the full observation, so that a
skill's :class:`~sporadic.skills.VoteModel` can be fitted on its own error changes
(:meth:`Agent.delta_errors`) and, for the ratio votes, on the changes of its error while
other skills acted (:meth:`Agent.null_delta_errors`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from typing import Any

import numpy as np

from sporadic._checks import check_id
from sporadic.rng import check_random_state
from sporadic.skills.base import Skill
from sporadic.strategy import _steplog
from sporadic.strategy.abstraction import NearestNeighbourAbstraction
from sporadic.strategy.adapt import SplitMergeRules
from sporadic.strategy.rules import (
    CHOICE_KINDS,
    EDGE_TASK,
    END_REASONS,
    REGION_FIELDS,
    REGION_RANGES,
    ExplorationRule,
    RewardRule,
    Task,
    ball_edge_gaps,
    region_vector,
)
from sporadic.strategy.runs import RunningSkill, SkillRun
from sporadic.strategy.strategies import StrategyLayer
from sporadic.world import DRIVE_NAMES, Observation, SimulationDiverged, StepReport, World

__all__ = [
    "CHOICE_KINDS",
    "END_REASONS",
    "REGION_FIELDS",
    "REGION_RANGES",
    "Agent",
    "ExplorationRule",
    "RewardRule",
    "RunningSkill",
    "SkillRun",
    "ball_edge_gaps",
    "idle_commands",
    "region_vector",
]


def idle_commands(world: World) -> np.ndarray:
    """Commands of robots that no agent drives: stand still, paddles open; shape (n_robots, 4)."""
    cmd = np.zeros((world.n_robots, 4))
    cmd[:, 2] = 1.0
    return cmd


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
        Which robot of the world it is. While :meth:`run_skill` runs, the other robots
        stand still with open paddles; agents of several robots of one world act through
        :meth:`act` and :meth:`observe_step` (the module docstring).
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
    task : Task, default EDGE_TASK
        Which events end a skill run (and the episode) unless a run is given its own.
    seed : int, Generator or None
        Randomness of the exploration.
    record_steps : bool, default True
        Keep every control step (:meth:`step_arrays`) for the vote models; off for a long
        life not used to fit votes (the society's: a few hundred bytes a step).

    Attributes
    ----------
    layer : StrategyLayer
    skills : list of Skill
    age : float
        Simulated seconds lived (sum of run durations).
    runs : list of SkillRun
        Every own run, in order.
    current : RunningSkill or None
        The run in progress (between :meth:`start_skill` / :meth:`act` and its end).
    task : Task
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
        task: Task = EDGE_TASK,
        seed: int | np.random.Generator | None = None,
        record_steps: bool = True,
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
        self.rng = check_random_state(seed)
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
        if not isinstance(task, Task):
            raise TypeError(f"task: expected a sporadic.strategy.rules.Task; got {task!r}")
        self.task = task
        self.on_event: Callable[[str], bool] | None = None
        self.current: RunningSkill | None = None
        self._noop: int | None = None
        self.novel_regions = bool(novel_regions)
        self.age = 0.0
        self.runs: list[SkillRun] = []
        self._own_since_adapt = 0
        self.steps = _steplog.StepLog()  # per control step records (see step_arrays)
        self.record_steps = bool(record_steps)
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
            if untried.size and self.exploration.new_skill_clock:
                p = self.exploration.optimism_of(self.age, self.skill_born)[untried]
                pick = untried[p > self.rng.random()]
                if pick.size:
                    return int(self.rng.choice(pick)), "optimism"
            elif untried.size and self.rng.random() < self.exploration.optimism_at(self.age):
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
    def start_skill(
        self,
        skill: int,
        *,
        chosen: str = "given",
        learn: bool = True,
        task: Task | None = None,
        max_time: float | None = None,
        obs: Observation | None = None,
    ) -> RunningSkill:
        """Start a run of skill ``skill`` from the current state; it becomes :attr:`current`.

        Parameters
        ----------
        skill : int
            Skill id.
        chosen : str
            Recorded in :attr:`SkillRun.chosen`.
        learn : bool, default True
            Log the run as an experience when it ends, update the model and replan (and
            split/merge at the cadence).
        task : Task, optional
            The events that end the run (default :attr:`task`).
        max_time : float, optional
            Stop the run after this many simulated seconds if the skill timeout is longer
            (e.g. the time left in an episode).
        obs : Observation, optional
            The current perception (default: perceive).

        Returns
        -------
        RunningSkill
        """
        b = self._check_skill_id(skill)
        if chosen not in CHOICE_KINDS:
            raise ValueError(f"chosen: expected one of {CHOICE_KINDS}; got {chosen!r}")
        if self.episode_end is not None:
            raise ValueError(
                f"the episode ended ({self.episode_end}); reset the world and call "
                f"begin_episode() before running another skill"
            )
        if self.current is not None:
            raise RuntimeError(
                f"a run is going ({self.current!r}); finish it (observe_step) or "
                f"cancel_run() before starting another"
            )
        task = self.task if task is None else task
        if not isinstance(task, Task):
            raise TypeError(f"task: expected a sporadic.strategy.rules.Task; got {task!r}")
        limit = self.skill_timeout
        if max_time is not None:
            if not (isinstance(max_time, int | float) and max_time > 0):
                raise ValueError(f"max_time: expected seconds > 0; got {max_time!r}")
            limit = min(limit, float(max_time))
        obs = self.observe() if obs is None else obs
        vec = self.vector(obs)
        self._ensure_prototype(vec)
        region = int(self.layer.region_of(vec))
        self.skills[b].start(obs)
        self.current = RunningSkill(
            b, chosen, bool(learn), task, obs, vec, region,
            self._errors(obs) if self.record_steps else None,
            max_steps=max(1, int(math.ceil(limit / self.dt - 1e-9))),
            first_record=len(self.steps),
        )
        return self.current

    def act(
        self,
        obs: Observation | None = None,
        actuators: np.ndarray | None = None,
        *,
        explore: bool = True,
        learn: bool = True,
    ) -> np.ndarray:
        """The robot's command for this control step; call :meth:`observe_step` after the step.

        With no run going, a skill is chosen first (:meth:`choose` with ``explore``) and a
        run of it started (:meth:`start_skill` with ``learn``).

        Parameters
        ----------
        obs : Observation, optional
            The robot's perception now (default: perceive).
        actuators : ndarray of shape (4,), optional
            Its actuator values now (default: the world's).
        explore, learn : bool, default True
            How a new run is chosen and whether it will be learned from.

        Returns
        -------
        ndarray of shape (4,)
            Translation velocity, rotation velocity, paddle and lift command: the row of
            this robot in ``world.step(commands)``.
        """
        run = self.current
        if run is None:
            obs = self.observe() if obs is None else obs
            b, how = self.choose(obs, explore=explore)
            run = self.start_skill(b, chosen=how, learn=learn, obs=obs)
        elif run.awaiting_step:
            raise RuntimeError(
                "act() was called twice without observe_step(report) after the world's step"
            )
        elif obs is not None:
            run.obs = obs
        w, i = self.world, self.robot
        a = w.actuator_values(i) if actuators is None else actuators
        cmd = np.asarray(self.skills[run.skill].act(run.obs, a), dtype=np.float64)
        run.battery_before = float(w.energy_drives[i].battery)
        return cmd

    def observe_step(self, report: StepReport, obs: Observation | None = None) -> SkillRun | None:
        """Take the world's report of the step after :meth:`act`; the finished run, if it ended.

        Adds the step's rewards, records the step (:meth:`step_arrays`), and ends the run
        when an event of its task happened, the skill is done or the run timed out; an
        ended run is learned from (if its ``learn``) and returned, and :attr:`current`
        becomes None.

        Parameters
        ----------
        report : StepReport
            What ``world.step`` returned.
        obs : Observation, optional
            The robot's perception after the step (default: perceive).

        Returns
        -------
        SkillRun or None
        """
        run = self.current
        if run is None or not run.awaiting_step:
            raise RuntimeError("observe_step() without act(): no command of this agent was stepped")
        if not isinstance(report, StepReport):
            raise TypeError(f"report: expected the StepReport of world.step; got {report!r}")
        w, i, rule = self.world, self.robot, self.rewards
        battery0, run.battery_before = run.battery_before, None
        run.n_steps += 1
        obs1 = self.observe() if obs is None else obs
        battery1 = w.energy_drives[i].battery
        ran_empty = battery1 <= 0.0 < battery0
        run.rewards[1] += rule.energy(battery0, battery1, self.dt, ran_empty)
        delivered = sum(1 for (_, r) in report.deliveries if r == i)
        ends = run.task.ends
        resting = bool(
            "resting" in ends
            and not delivered
            and any(w.ball_resting_on_platform(j) for j in range(w.n_balls))
        )
        run.rewards[0] += rule.delivery * (delivered + resting)
        gaps = ball_edge_gaps(w)
        on_floor = ~w.balls_on_platform()
        at_edge = (gaps <= rule.edge_gap) & on_floor
        arrived = at_edge & ~self._at_edge
        self._at_edge = at_edge
        if rule.edge_reach is not None and arrived.any():
            d = np.hypot(*(w.ball_positions()[:, :2] - w.robot_pose(i)[:2]).T)
            arrived &= d <= rule.edge_reach
        new_edge = int(arrived.sum())
        run.rewards[0] += rule.edge * new_edge
        if self.record_steps:
            errs1 = self._errors(obs1)
            self.steps.append(len(self.runs), run.skill, run.errors, errs1,
                              run.obs.full_vector(), obs1.full_vector())
            run.errors = errs1
        run.obs = obs1
        happened = {
            "tipped": bool(report.tipped[i]),
            "empty": ran_empty,
            "delivered": delivered > 0,
            "resting": resting,
            "edge": new_edge > 0,
        }
        event = next((e for e in run.task.order if happened[e]), None)
        if event is not None:
            self.episode_end = event
            return self._finish(event)
        if self.skills[run.skill].done(obs1):
            return self._finish("done")
        if run.n_steps >= run.max_steps:
            return self._finish("timeout")
        return None

    def end_run(self, reason: str = "diverged") -> SkillRun:
        """End the current run because the world could not go on (default: it diverged).

        The run is not learned from (its last step never happened); an event ``reason``
        ends the episode. Returns the finished run.
        """
        run = self.current
        if run is None:
            raise RuntimeError("end_run(): no run is going")
        if reason not in END_REASONS:
            raise ValueError(f"reason: expected one of {END_REASONS}; got {reason!r}")
        run.battery_before = None
        run.learn = False
        if reason not in ("done", "timeout"):
            self.episode_end = reason
        return self._finish(reason)

    def interrupt(self) -> SkillRun | None:
        """End the current run now (a reflex takes over): a ``"timeout"``, learned from.

        A run that has not stepped yet is cancelled (:meth:`cancel_run`); returns the
        finished run, or None.
        """
        run = self.current
        if run is None:
            return None
        if run.awaiting_step:
            raise RuntimeError("interrupt() between act() and observe_step(): step the world first")
        if run.n_steps == 0:
            self.cancel_run()
            return None
        return self._finish("timeout")

    def cancel_run(self) -> None:
        """Forget the current run as if it had not started (its step records too)."""
        run = self.current
        if run is None:
            return
        self.steps.truncate(run.first_record)
        self.current = None

    def _finish(self, end: str) -> SkillRun:
        """The run ended with ``end``: learn from it, record it, replan (step 5)."""
        run = self.current
        assert run is not None
        run.reason = end
        self.current = None
        b, obs, rewards = run.skill, run.obs, run.rewards
        continued = False
        if self.episode_end is not None and self.on_event is not None:
            if self.on_event(self.episode_end):
                continued = True
                self.begin_episode()
                obs = self.observe()
        duration = max(run.n_steps, 1) * self.dt
        vec0, vec1 = run.vec_from, self.vector(obs)
        self.age += duration
        if run.learn:
            self.layer.record(vec0, b, vec1, rewards, duration)
            if not self.layer.extend_on_record:
                self.layer.abstraction.extend(np.stack([vec0, vec1]), new_region=self.novel_regions)
        self._ensure_prototype(vec1)
        region1 = int(self.layer.region_of(vec1))
        rec = SkillRun(
            skill=b,
            chosen=run.chosen,
            obs_from=run.obs_from,
            obs_to=obs,
            vec_from=vec0,
            vec_to=vec1,
            region_from=run.region_from,
            region_to=region1,
            rewards=rewards.copy(),
            duration=duration,
            n_steps=run.n_steps,
            end=end,
            t_start=self.age - duration,
            continued=continued,
        )
        run.record = rec
        self.runs.append(rec)
        idle = (end in ("done", "timeout") and region1 == run.region_from
                and bool(np.all(rewards <= 0)))
        self._noop = b if idle else None
        if run.learn:
            self._own_since_adapt += 1
            if self.adapt_every and self._own_since_adapt >= self.adapt_every:
                self._own_since_adapt = 0
                self.layer.adapt()
            self._replan_if_stale()
        return rec

    def run_skill(
        self,
        skill: int,
        *,
        chosen: str = "given",
        learn: bool = True,
        task: Task | None = None,
        max_time: float | None = None,
        on_step: Callable[[World], None] | None = None,
    ) -> SkillRun:
        """Run skill ``skill`` from the current state until it ends: THE loop that runs a skill.

        :meth:`start_skill`, then per control step :meth:`act` -> ``world.step`` (every
        other robot idle: :func:`idle_commands`) -> :meth:`observe_step`, until the run
        ends (see the module docstring). If the task ends on ``"diverged"``, a diverged
        simulation ends the run (:meth:`end_run`); else it raises, and a run cut short by
        any error leaves no half-recorded run behind.

        Parameters
        ----------
        skill : int
            Skill id.
        chosen : str
            Recorded in :attr:`SkillRun.chosen`.
        learn : bool, default True
            Log the run as an experience, update the model and replan (and split/merge at
            the cadence).
        task : Task, optional
            The events that end the run (default :attr:`task`).
        max_time : float, optional
            Stop the run after this many simulated seconds (at most ``skill_timeout``).
        on_step : callable, optional
            ``on_step(world)`` after every ``world.step`` (e.g. to film it).

        Returns
        -------
        SkillRun
        """
        run = self.start_skill(skill, chosen=chosen, learn=learn, task=task, max_time=max_time)
        return self._drive(run, on_step)

    def _drive(self, run: RunningSkill, on_step: Callable[[World], None] | None) -> SkillRun:
        w = self.world
        cmd = idle_commands(w)
        catch = SimulationDiverged if "diverged" in run.task.ends else ()
        try:
            while True:
                cmd[self.robot] = self.act()
                try:
                    report = w.step(cmd)
                except catch:
                    return self.end_run("diverged")
                if on_step is not None:
                    on_step(w)
                done = self.observe_step(report)
                if done is not None:
                    return done
        except BaseException:
            # a diverged simulation or a bad command leaves no half-recorded run behind
            self.cancel_run()
            raise

    def step(
        self,
        *,
        explore: bool = True,
        learn: bool = True,
        task: Task | None = None,
        max_time: float | None = None,
        on_step: Callable[[World], None] | None = None,
    ) -> SkillRun:
        """Choose a skill for the current perception and run it (choose, then run_skill)."""
        obs = self.observe()
        b, how = self.choose(obs, explore=explore)
        run = self.start_skill(b, chosen=how, learn=learn, task=task, max_time=max_time, obs=obs)
        return self._drive(run, on_step)

    def _errors(self, obs: Observation) -> np.ndarray:
        return np.array([float(s.error(obs)) for s in self.skills])

    def _check_skill_id(self, skill: object) -> int:
        n = self.n_skills
        return check_id("skill", skill, n, "skill", lambda: (
            f"unknown skill id {skill}; the agent has {n} skills {self.skill_names} (ids "
            f"0..{n - 1}); add_skill() adds one"))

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
        self.__dict__.setdefault("_added_at", {})[b] = self.age  # older checkpoints: none
        self._replan_if_stale()
        return b

    @property
    def skill_born(self) -> list[float]:
        """The agent's age (s) at which each skill was added (0 for those it began with)."""
        added = self.__dict__.get("_added_at", {})
        return [added.get(b, 0.0) for b in range(self.n_skills)]

    def credit(self, transitions: Iterable[object], **kwargs: Any) -> int:  # noqa: D417
        """Credit transitions understood by imitation (:func:`.credit.credit_transitions`)."""
        from sporadic.strategy.credit import credit_transitions

        return credit_transitions(self, transitions, **kwargs)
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
        return self.steps.arrays(self.n_skills)

    def delta_errors(self, skill: int) -> np.ndarray:
        """Per-step changes of ``skill``'s error while it acted, shape (n,).

        What :meth:`sporadic.skills.VoteModel.fit` calibrates its votes on.
        """
        return _steplog.delta_errors(self.step_arrays(), self._check_skill_id(skill))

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
        return _steplog.error_traces(self.step_arrays(), self._check_skill_id(skill))

    def null_delta_errors(self, skill: int) -> np.ndarray:
        """Per-step changes of ``skill``'s error while *other* skills acted, shape (m,).

        The null distribution of :class:`sporadic.skills.VoteModel` with ``method="ratio"``.
        """
        return _steplog.null_delta_errors(self.step_arrays(), self._check_skill_id(skill))

    def run_arrays(self) -> dict[str, np.ndarray]:
        """The runs as arrays (:func:`sporadic.strategy._steplog.run_arrays`).

        ``skill, region_from, region_to, duration, n_steps, t_start`` (N,), ``rewards``
        (N, n_drives), ``end`` (N,) index into :data:`END_REASONS`, ``chosen`` (N,) index
        into :data:`CHOICE_KINDS`.
        """
        return _steplog.run_arrays(self.runs)
