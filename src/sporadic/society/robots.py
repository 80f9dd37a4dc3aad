"""The society's robots, one control step at a time: teachers and learners.

Every robot answers :meth:`command` (its command for this control step, from its own
perception and measured actuators) and :meth:`after_step` (the world's step report and its
new perception); :class:`~sporadic.society.life.Society` steps all of them with one
``World.step(commands)``.

Teacher (:class:`Teacher`)
    The scripted demonstrator's rule (:class:`~sporadic.skills.ScriptedDemonstrator`:
    approach ball -> lift -> approach goal, again after each delivery) with the energy drive
    added as a rule: below ``low_battery`` it drives to the charger and stays until full
    (:class:`~sporadic.skills.ApproachCharger`). Not learned: the guided experiment's
    ablation shows that a strategy rarely finds lift -> approach goal -> delivery by itself.

Learner (:class:`Learner`)
    The paper's imitator (its trained :class:`~sporadic.strategy.Agent`: learned approach
    ball, approach goal to the platform's edge, its strategy; a copy per robot) living on.
    Its skill runs are the agent's own step-wise runs (:meth:`~sporadic.strategy.Agent.act`
    / :meth:`~sporadic.strategy.Agent.observe_step`, the one loop's interface: the run
    logged as one SMDP experience and the strategy re-solved when it ends) with the task
    :data:`LIFE_TASK` (a delivery, a tip or an empty battery ends a run; a ball at the edge
    does not, and living goes on after each), rewards :func:`life_rewards` (a ball at the
    edge rewards only a robot within ``edge_reach`` of it) and no per-step records
    (``record_steps=False``: a life of hours is not used to fit votes).
    The approach ball searches while no ball is in view (:class:`~sporadic.skills.SearchFirst`).
    The energy drive is served by the same charger rule as the teacher's, outside the
    strategy (a reflex, not an SMDP action: the imitator's trained knowledge has two skills,
    and its votes and SMDP must stay those of the skills it recognises with).

    With a hint queued it spends *bouts* of guided exploration in the shared world
    (:class:`_Bout`, the step-wise form of :class:`~sporadic.imitation.GapExplorer`, in its
    order): rest with the gripper open (before the first try too, unlike the staged
    explorer whose episodes begin at rest: ``LearnerSettings.rest_first``), reach the gap's
    start condition with its own skills (the one whose error is lowest at o_a first, then the
    hint's path), then at once one random held action over all actuators recorded as a
    trace; ``tries_per_bout`` tries, or until the start
    was missed twice in a row (it is out of reach from where the robot is: no ball near).
    After each bout it fits :func:`~sporadic.imitation.learn_gap_skill` on all its traces
    of that gap; the first fit joins its skills and strategy with Gamma credited
    (:func:`~sporadic.strategy.integrate_skill`), later fits with more improving traces
    replace it. Others keep living around it; nothing is reset.

    Without observation (the ``alone`` arm, ``LearnerSettings.unguided``) the bouts are the
    guided experiment's unguided learner in life (:class:`~sporadic.imitation.UnguidedExplorer`'s
    tries: its life between bouts is the "follow its own strategy" part): no hint, no
    reach, the random held actions from wherever it is, a trace improving only if the robot
    delivered a ball during it; :func:`~sporadic.imitation.learn_unguided_skill` on all its
    traces after each bout, the first fit added to its skills (nothing to credit).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from sporadic.imitation import GapExplorationConfig, learn_gap_skill, learn_unguided_skill
from sporadic.skills import ScriptedDemonstrator, Traces
from sporadic.skills.charger import ApproachCharger
from sporadic.skills.handcrafted import STAGE_DISTANCE, ApproachGoal
from sporadic.skills.wrappers import gripper_at_rest
from sporadic.strategy.agent import Agent
from sporadic.strategy.credit import integrate_skill, to_delivery_task
from sporadic.strategy.rules import RewardRule, Task
from sporadic.world import ACTUATOR_NAMES, Observation
from sporadic.world.arena import segment_samples_in_square
from sporadic.world.perception import OBS_ALL_FIELDS

__all__ = ["LIFE_TASK", "FreeFaceGoal", "LearnerSettings", "Learner", "Teacher", "REPERTOIRE",
           "life_rewards"]

REST = np.array([0.0, 0.0, 1.0, 0.0])
"""Standing, paddles open, lift down."""

HOLDING_H_B = 0.05
"""``h_b`` (m) from which a robot holds a ball up: it neither goes to charge, nor backs off,
nor begins a bout (whose rest would drop the ball) before it has carried it."""

LIFE_TASK = Task(ends=("delivered", "tipped", "empty"), goals=("delivered",))
"""What ends a learner's skill run in the society; after each such event it lives on."""

REPERTOIRE = frozenset({"approach_ball", "approach_goal", "charge", "idle", "rest",
                        "back_off"})
"""What every naive robot can do: a window whose true labels are all in it has nothing to
learn (its missing links are false links)."""


class FreeFaceGoal(ApproachGoal):
    """The demonstrator's approach goal at the free face of the platform nearest to it.

    :class:`~sporadic.skills.ApproachGoal` approaches the face the robot is on the side of;
    in a society, that is the face the others crowd. This one (the teacher is scripted on a
    map, and knows where the others are) picks, whenever it stages -- at its start, and
    again after a stalled creep -- the face whose staging point costs least: the distance
    to it plus ``crowd_cost`` m per other robot within ``crowd_radius`` of its staging point
    or its lane; a face whose straight path crosses the platform (with a margin) is out.
    """

    def __init__(self, world: Any, robot: int, *args: Any, crowd_radius: float = 1.0,
                 crowd_cost: float = 3.0, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.world, self.robot = world, int(robot)
        self.crowd_radius, self.crowd_cost = float(crowd_radius), float(crowd_cost)
        self.faces_chosen = 0

    def _choose_face(self, obs: Observation) -> None:
        from sporadic.skills.handcrafted import pose_from_landmarks

        pose = pose_from_landmarks(obs, self.platform_center, self.charger_center)
        centre = np.asarray(self.platform_center, dtype=float)
        half = 0.5 * self.platform_size
        others = np.delete(self.world.robot_poses()[:, :2], self.robot, axis=0)
        best, best_cost = None, math.inf
        for k in (0, 1):
            for sign in (-1.0, 1.0):
                n = np.zeros(2)
                n[k] = sign
                stage = centre + n * (half + STAGE_DISTANCE)
                lane = centre + n * (half + 0.4)
                if segment_samples_in_square(pose[:2], stage, centre, half + 0.3):
                    continue
                near = np.minimum(np.hypot(*(others - stage).T), np.hypot(*(others - lane).T))
                seg = stage - pose[:2]
                u = np.clip((others - pose[:2]) @ seg / max(float(seg @ seg), 1e-9), 0.0, 1.0)
                on_way = np.hypot(*(others - (pose[:2] + u[:, None] * seg)).T)
                crowd = int(np.sum((near < self.crowd_radius) | (on_way < 0.5)))
                cost = float(np.hypot(*seg)) + self.crowd_cost * crowd
                if cost < best_cost:
                    best, best_cost = n, cost
        self._normal = best  # None: the face it is on the side of (ApproachGoal's rule)
        self.faces_chosen += 1

    def act(self, obs: Observation, actuators: np.ndarray) -> np.ndarray:
        """As :meth:`ApproachGoal.act`, with the face chosen when it stages."""
        if self._phase == "stage" and self._normal is None:
            self._choose_face(obs)
        return super().act(obs, actuators)


class Teacher:
    """A robot with a lift, living by the scripted demonstrator's rule plus the energy drive.

    Parameters
    ----------
    world : World
    robot : int
    low_battery : float
        Battery level below which it goes to charge.
    yield_after, yield_wait, rng :
        The yield when it pushes without moving (see :meth:`_yielding`; 0: never).
    free_face : bool
        Deliver at the free face nearest to it (:class:`FreeFaceGoal`).
    charger : skill, optional
        Its charger approach (default :class:`~sporadic.skills.charger.ApproachCharger`).
    """

    kind = "teacher"

    def __init__(self, world: Any, robot: int, low_battery: float = 0.3,
                 yield_after: float = 0.0, yield_wait: tuple[float, float] = (1.0, 4.0),
                 rng: np.random.Generator | None = None, free_face: bool = False,
                 charger: Any = None) -> None:
        self.robot = int(robot)
        self.low_battery = float(low_battery)
        if yield_after < 0 or not 0 <= yield_wait[0] <= yield_wait[1]:
            raise ValueError(f"yield_after must be >= 0 and yield_wait a range 0 <= low <= "
                             f"high; got {yield_after}, {yield_wait}")
        if yield_after > 0 and rng is None:
            raise ValueError("a teacher that yields needs an rng (its waits are random)")
        self.yield_after = float(yield_after)
        self.yield_wait = (float(yield_wait[0]), float(yield_wait[1]))
        self.rng = rng
        self.world = world
        self.demo = ScriptedDemonstrator.from_world(world)
        if free_face:
            a = world.config.arena
            self.demo.skills["approach_goal"] = FreeFaceGoal(
                world, robot, a.platform_center, a.charger_center, a.platform_size,
                field_size=a.field_size, platform_height=a.platform_height)
        self.charger = ApproachCharger() if charger is None else charger
        self.mode = "task"
        self.depth = 0
        self.can_lift = True
        self.demo.reset(None)
        self._yield_reset()
        self.n_yields = 0

    def __setstate__(self, state: dict) -> None:
        # checkpoints written before the yield existed
        if "yield_after" not in state:
            state.update(yield_after=0.0, yield_wait=(1.0, 4.0), rng=None, world=None,
                         n_yields=0)
        self.__dict__.update(state)
        if "_moves" not in state:
            self._yield_reset()

    def _yield_reset(self) -> None:
        self._moves: list[tuple[float, float, float]] = []  # (x, y, commanded |v|) per step
        self._yield_steps = 0  # steps of the yield left (backing, then waiting)
        self._wait_steps = 0
        self._yield_cmd = REST.copy()

    @property
    def label(self) -> str:
        """What it is doing (ground truth, for scoring)."""
        if self.mode == "charge":
            return "charge"
        return "idle" if self.demo.current_skill == "idle" else self.demo.current_skill

    def command(self, obs: Observation, actuators: np.ndarray) -> np.ndarray:
        """The command (4,) for this control step."""
        if self.mode == "task" and obs.battery < self.low_battery and obs.h_b < HOLDING_H_B:
            self.mode = "charge"
            self.charger.start(obs)
        if self.mode == "charge":
            if not self.charger.done(obs):
                return self.charger.act(obs, actuators)
            self.mode = "task"
            self.demo.reset(obs)
        if self.demo.finished:
            self.demo.reset(obs)
        if self.yield_after > 0:
            return self._yielding(obs, actuators)
        return self.demo.act(obs, actuators)

    def _yielding(self, obs: Observation, actuators: np.ndarray) -> np.ndarray:
        """The rule's command, or the yield when it pushed without moving for a while.

        Stalled: over the last ``yield_after`` s it commanded at least 0.1 m/s on average
        and moved less than 5 cm (its true position: the teacher is scripted). It then
        reverses for 1 s at 0.2 m/s and stands for a random ``yield_wait`` s (paddles and
        lift as commanded, so a held ball stays held) -- letting whoever blocks it go by --
        and starts its current skill again.
        """
        dt = self.world.config.control_dt
        if self._yield_steps > 0:
            self._yield_steps -= 1
            cmd = self._yield_cmd.copy()
            if self._yield_steps < self._wait_steps:  # the wait, after reversing
                cmd[:2] = 0.0
            if self._yield_steps == 0:
                name = self.demo.current_skill
                if name in self.demo.skills:
                    self.demo.skills[name].start(obs)
                self._moves = []
            return cmd
        cmd = self.demo.act(obs, actuators)
        x, y, _ = self.world.robot_pose(self.robot)
        self._moves.append((x, y, abs(float(cmd[0]))))
        n = max(2, int(round(self.yield_after / dt)))
        if len(self._moves) > n:
            del self._moves[0]
        if len(self._moves) == n:
            m = np.array(self._moves)
            if m[:, 2].mean() >= 0.1 and math.hypot(*(m[-1, :2] - m[0, :2])) < 0.05:
                wait = self.rng.uniform(*self.yield_wait)
                back = int(round(1.0 / dt))
                self._wait_steps = int(round(wait / dt))
                self._yield_steps = back + self._wait_steps
                self._yield_cmd = np.array([-0.2, 0.0, cmd[2], cmd[3]])
                self.n_yields += 1
        return cmd

    def after_step(self, report: Any, obs: Observation, world: Any) -> None:
        """Nothing to learn: the teacher's rule is fixed."""


@dataclass(frozen=True)
class LearnerSettings:
    """How a learner lives and explores."""

    low_battery: float = 0.3
    """Battery level below which it goes to charge (at the end of a skill run)."""
    critical_battery: float = 0.1
    """Battery level at which it breaks off whatever it does to charge."""
    edge_reach: float = 1.0
    """A ball at the platform's edge earns the edge reward only within this distance (m)
    of the robot (so that one robot's push is not everyone's reward)."""
    tries_per_bout: int = 8
    """Tries (reach the start, rest, one random action) per bout of guided exploration."""
    bout_every: float = 20.0
    """Simulated seconds of ordinary living between two bouts."""
    reach_time: float = 30.0
    """Seconds one skill may run to reach the start condition (the ball may be across the
    field, or out of view)."""
    explore_budget: float = 3600.0
    """Simulated seconds of exploration after which it stops exploring a gap."""
    give_up_after: int = 3
    """Bouts in a row in which it never reached the hint's start after which it gives that
    gap's hints up and waits for another sighting (0: never). A window seen in part can put
    the start where the robot cannot be: the ball already half raised (its own skills never
    raise it), or far at the image's edge where its approach ball never ends."""
    stop_after_deliveries: int = 3
    """Own deliveries with the learned skill after which it stops exploring."""
    credit_weight: float = 0.5
    """Weight of a credited transition relative to one own run."""
    min_improvement: float = 0.5
    """Goal-error decrease a trace must reach to be kept."""
    goal_error: float = 0.1
    """Goal error at which a learned skill is done."""
    rest_first: bool = True
    """Rest (gripper open, lift down) before the first try of a guided bout too. The staged
    explorer skips it (its episodes begin at rest); in a life the gripper is as the last
    skill left it, and on seed 103 the improving traces of learner 7's lift had all begun
    with the paddles closed on the ball (0.43): their constant (close and raise) lifted
    from there, but never from the open gripper its learned skill starts from
    (:class:`~sporadic.skills.FromRest`): 3 of its 299 runs in life raised a ball above 0.1 m,
    and none from a ball placed in its mouth (False: as the staged one)."""
    fit_constant: str = "median"
    """How a gap skill's constant actions (degree 0, below 8 improving traces) are fitted:
    the improving traces' ``"median"`` (since session 10) or ``"mean"`` (the guided
    experiment's). On seed 101 one of six improving traces had improved the ball's height
    with the paddles opening, and the mean closed the paddles too slowly: above the ball."""
    delivery_task: bool = True
    """Once it has acquired a skill, it is an agent of the delivery task, as the guided
    experiment's imitator is: a ball at the platform's edge no longer rewards it, neither
    from then on (``RewardRule(edge=0)``) nor in what it did before
    (:func:`~sporadic.strategy.to_delivery_task`: until it could lift, every task reward
    of its life was an edge reward), and its regions are no longer split or merged
    (``adapt_every=0``, as the guided agent's while it practises: with the task values flat
    until its first own delivery, the merge rule folded the held-ball region into others on
    reported seed 106). False: the edge rewards stay and the regions adapt (before session
    11)."""
    exploration: GapExplorationConfig = GapExplorationConfig()
    """Action ranges and hold times of the random actions."""
    unguided: bool = False
    """Explore without hints (the ``alone`` arm): bouts of random actions from wherever it
    is, learned from its own deliveries only."""
    back_off: float = 0.0
    """Seconds it reverses (turning) after a run of its approach goal ended without a ball
    held -- at the platform's edge, where it would otherwise stay and block the others; a
    reflex outside its SMDP, like the charger rule (0: it stays, as the robot alone does)."""
    back_speed: float = 0.3
    """Reversing speed (m/s) of the back-off."""
    back_turn: float = 0.8
    """Turn rate (rad/s) of the back-off (its side drawn at random each time)."""


def life_rewards(settings: LearnerSettings) -> RewardRule:
    """The reward rule of a learner's agent in the society (edge rewards within reach)."""
    return RewardRule(edge_reach=settings.edge_reach)


def _closest_skill(skills: list, start: Any, now: Observation) -> int:
    """Index of the skill with the lowest error at the start's o_a (ties: the first)."""
    o = start.obs
    o_a = Observation(
        x_b=float(o[0]), y_b=float(o[1]), w_b=float(o[2]), h_b=float(o[3]), d_z=float(o[4]),
        theta_z=float(o[5]), ball_in_view=bool(o[2] > 0), d_c=float(now.d_c),
        theta_c=float(now.theta_c), battery=float(now.battery),
    )
    return int(np.argmin([float(sk.error(o_a)) for sk in skills]))


class _Bout:
    """One bout of guided exploration, step-wise (see the module docstring)."""

    def __init__(self, learner: Learner, hint: Any, obs: Observation) -> None:
        self.l, self.hint = learner, hint
        own = learner.own_skills
        if hint is None:  # unguided: act from wherever it is
            self.reach_order: list[int] = []
        else:
            first = _closest_skill([learner.agent.skills[b] for b in own], hint.start, obs)
            path = [b for b in hint.path if b in own] or [own[0]]
            self.reach_order = [own[first], *path]
        self.tries = 0
        self.failed_reaches = 0
        self.phase = ""
        self.steps = 0
        self.seconds = 0.0
        self.n_reached = 0
        self.traces: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self.delivered: list[np.ndarray] = []  # per trace: its deliveries so far, per step
        rest_first = hint is not None and getattr(learner.settings, "rest_first", False)
        self._begin_try(obs, first=not rest_first)

    # -- phases, in GapExplorer's order: rest (not before the first try), reach, act
    def _begin_try(self, obs: Observation, first: bool = False) -> None:
        self.reach_k = 0
        if first:
            self._after_rest(obs)
        else:
            self._begin_rest()

    def _after_rest(self, obs: Observation) -> None:
        if self.hint is None or self.hint.start.matches(obs):
            self.phase = ""  # act from the next step on
        else:
            self._begin_reach(obs)

    def _begin_reach(self, obs: Observation) -> None:
        self.phase = "reach"
        self.skill = self.l.agent.skills[self.reach_order[self.reach_k]]
        self.skill.start(obs)
        self.steps = 0

    def _begin_rest(self) -> None:
        self.phase, self.steps = "rest", 0

    def _begin_act(self, obs: Observation, actuators: np.ndarray) -> None:
        cfg, rng = self.l.settings.exploration, self.l.rng
        self.phase, self.steps = "act", 0
        self.A = rng.uniform(np.asarray(cfg.delta_low), np.asarray(cfg.delta_high))
        self.n_act = max(1, int(round(rng.uniform(*cfg.hold) / self.l.agent.dt)))
        self.I = [np.asarray(actuators, dtype=float).copy()]
        self.O = [obs.full_vector()]
        self.got = [0]

    def command(self, obs: Observation, actuators: np.ndarray) -> np.ndarray:
        if self.phase == "reach":
            return self.skill.act(obs, actuators)
        if self.phase == "rest":
            return REST.copy()
        if self.phase == "":  # at the start: the action begins from this step's state
            self._begin_act(obs, actuators)
        return np.asarray(actuators, dtype=float) + self.A

    def after_step(self, report: Any, obs: Observation, actuators: np.ndarray) -> bool:
        """Advance; returns True when the bout is over."""
        dt = self.l.agent.dt
        self.seconds += dt
        self.steps += 1
        i = self.l.robot
        if report.tipped[i]:
            return True
        if self.phase == "reach":
            if self.skill.done(obs) or self.steps * dt >= self.l.settings.reach_time:
                if self.hint.start.matches(obs):
                    # act at once: stopping first lets the ball roll out of the open paddles
                    self.n_reached += 1
                    self.failed_reaches = 0
                    self.phase = ""
                elif self.reach_k + 1 < min(3, len(self.reach_order)):
                    self.reach_k += 1
                    self._begin_reach(obs)
                else:
                    self.failed_reaches += 1
                    if self.failed_reaches >= 2:  # the start is out of reach from here
                        return True
                    return self._try_done(obs)
            return False
        if self.phase == "rest":
            cfg = self.l.settings.exploration
            n_min = int(round(cfg.rest_time / dt))
            rested = gripper_at_rest(actuators) and abs(actuators[0]) < 0.05
            if self.steps >= n_min and (rested or self.steps * dt >= 3.0):
                self._after_rest(obs)
            return False
        # acting: record the step
        self.I.append(np.asarray(actuators, dtype=float).copy())
        self.O.append(obs.full_vector())
        self.got.append(self.got[-1] + sum(1 for _, r in report.deliveries if r == i))
        if len(self.I) - 1 >= self.n_act:
            self.traces.append((self.A.copy(), np.array(self.I), np.array(self.O)))
            self.delivered.append(np.array(self.got))
            return self._try_done(obs)
        return False

    def _try_done(self, obs: Observation) -> bool:
        self.tries += 1
        if self.tries >= self.l.settings.tries_per_bout:
            return True
        self._begin_try(obs)
        return False

    def take(self) -> tuple[Traces, np.ndarray] | None:
        """The bout's traces and, per step, the unguided learner's error (1, 0 once delivered)."""
        if not self.traces:
            return None
        tr = Traces.from_list(self.traces, act_names=ACTUATOR_NAMES, obs_names=OBS_ALL_FIELDS,
                              action_kind="delta")
        return tr, np.where(np.concatenate(self.delivered) > 0, 0.0, 1.0)


class Learner:
    """A naive robot: the trained imitator's agent living on, observing, exploring gaps.

    Parameters
    ----------
    agent : Agent
        Its own agent in the shared world (a copy of its kind's trained one).
    knowledge : ImitatorKnowledge
        What it recognises with (its layer is the agent's, as it lives).
    settings : LearnerSettings
    rng : numpy Generator
        Its exploration's randomness.
    seed : int
        Seed of its skill fits' held-out splits.
    charger : skill, optional
        Its charger approach (default :class:`~sporadic.skills.charger.ApproachCharger`).
    """

    kind = "learner"

    def __init__(self, agent: Agent, knowledge: Any, settings: LearnerSettings,
                 rng: np.random.Generator, seed: int = 0, charger: Any = None) -> None:
        if agent.task != LIFE_TASK or agent.record_steps:
            raise ValueError("a learner's agent lives with task=LIFE_TASK and "
                             "record_steps=False (see build_society)")
        self.agent = agent
        self.robot = int(agent.robot)
        self.knowledge = knowledge
        self.settings = settings
        self.rng = rng
        self.seed = int(seed)
        self.own_skills = list(range(agent.n_skills))
        self.charger = ApproachCharger() if charger is None else charger
        self.mode = "live"
        self.bout: _Bout | None = None
        self.hints: Any = None  # a HintPool, set by the society
        self.kind_explored: tuple | None = None
        self.parts: list[Traces] = []
        self.part_errors: list[np.ndarray] = []
        self.fit: Any = None
        self.skill_id: int | None = None
        self.explore_seconds = 0.0
        self.last_bout_end = -math.inf
        self.deliveries_with_skill = 0
        self.depth = -1
        self.can_lift = False
        self.last_obs: Observation | None = None
        self.n_runs = 0
        self.n_bouts = 0
        self.acquired_at: float | None = None
        self.on_acquire = None  # callable(learner, hint_kind) set by the society
        self.back_steps = 0  # control steps of back-off left
        self.back_cmd = REST.copy()
        self.n_back_offs = 0
        self.unreached_bouts = 0  # bouts in a row that never reached the hint's start
        self.given_up: list[dict] = []  # hints given up: time, kind, sightings

    def __setstate__(self, state: dict) -> None:
        # checkpoints written before the back-off and the giving up existed
        state.setdefault("back_steps", 0)
        state.setdefault("back_cmd", REST.copy())
        state.setdefault("n_back_offs", 0)
        state.setdefault("unreached_bouts", 0)
        state.setdefault("given_up", [])
        self.__dict__.update(state)

    @property
    def label(self) -> str:
        """What it is doing (ground truth, for scoring)."""
        if self.mode == "charge":
            return "charge"
        if self.mode == "bout":
            return "explore"
        if self.mode == "back":
            return "back_off"
        run = self.agent.current
        if run is None:
            return "idle"
        return self.agent.skill_names[run.skill]

    def wants_to_explore(self, now: float) -> bool:
        """Whether its next choice is a bout: a hint queued, budget left, rested long enough."""
        s = self.settings
        if not s.unguided and (self.hints is None or self.hints.best_kind() is None):
            return False
        if self.explore_seconds >= s.explore_budget:
            return False
        if self.deliveries_with_skill >= s.stop_after_deliveries:
            return False
        return now - self.last_bout_end >= s.bout_every

    def command(self, obs: Observation, actuators: np.ndarray) -> np.ndarray:
        """The command (4,) for this control step."""
        self.last_obs = obs
        if self.mode != "charge" and obs.battery <= self.settings.critical_battery \
                and obs.h_b < HOLDING_H_B:
            self._to_charge(obs)
        if self.mode == "charge":
            if not self.charger.done(obs):
                return self.charger.act(obs, actuators)
            self.mode = "live"
        if self.mode == "bout":
            return self.bout.command(obs, actuators)
        if self.mode == "back":
            if self.back_steps > 0:
                self.back_steps -= 1
                return self.back_cmd.copy()
            self.mode = "live"
        if self.agent.current is None:
            self._next(obs)
            if self.mode != "live":
                return self.command(obs, actuators)
        return self.agent.act(obs, actuators)

    def _to_charge(self, obs: Observation) -> None:
        self.agent.interrupt()  # the run so far is an experience (a timeout)
        if self.bout is not None:
            self._end_bout()
        self.mode = "charge"
        self.charger.start(obs)

    def _next(self, obs: Observation) -> None:
        now = self.agent.world.time
        if obs.battery < self.settings.low_battery and obs.h_b < HOLDING_H_B:
            self.mode = "charge"
            self.charger.start(obs)
            return
        # a ball held up is carried first: a bout would begin with a rest (the gripper open)
        # and drop it, and the run that raised it would never be followed by its carry
        explore = obs.h_b < HOLDING_H_B and self.wants_to_explore(now)
        if explore and self.settings.unguided:
            self.mode = "bout"
            self.bout = _Bout(self, None, obs)
            self.n_bouts += 1
            return
        if explore:
            kind = self.hints.best_kind()
            hint, _ = self.hints.combined(kind)
            if self.kind_explored != kind:
                self.kind_explored, self.parts = kind, []
            self.mode = "bout"
            self.bout = _Bout(self, hint, obs)
            self.n_bouts += 1
            return
        b, how = self.agent.choose(obs, explore=True)
        self.agent.start_skill(b, chosen=how, obs=obs)
        self.n_runs += 1

    def after_step(self, report: Any, obs: Observation, world: Any) -> None:
        """Take the world's step report and the new perception."""
        self.last_obs = obs
        if self.mode == "bout":
            if self.bout.after_step(report, obs, world.actuator_values(self.robot)):
                self._end_bout()
            return
        a = self.agent
        if self.mode == "live" and a.current is not None:
            done = a.observe_step(report, obs)
            if done is not None:
                if done.end == "delivered" and self.skill_id is not None:
                    self.deliveries_with_skill += 1
                if a.episode_end is not None:  # no episodes in a life: it lives on
                    a.begin_episode()
                if (self.settings.back_off > 0 and done.end in ("done", "timeout")
                        and a.skill_names[done.skill] == "approach_goal" and obs.h_b < HOLDING_H_B):
                    self._begin_back_off()

    def _begin_back_off(self) -> None:
        s = self.settings
        side = 1.0 if self.rng.random() < 0.5 else -1.0
        self.mode = "back"
        self.back_steps = max(1, int(round(s.back_off / self.agent.dt)))
        self.back_cmd = np.array([-s.back_speed, side * s.back_turn, 1.0, 0.0])
        self.n_back_offs += 1

    def _end_bout(self) -> None:
        bout, self.bout = self.bout, None
        self.mode = "live"
        self.explore_seconds += bout.seconds
        self.agent.age += bout.seconds
        self.last_bout_end = self.agent.world.time
        got = bout.take()
        if got is not None:
            self.parts.append(got[0])
            self.part_errors.append(got[1])
        if bout.hint is None:
            self._learn_unguided()
            return
        self._learn(bout.hint)
        self.unreached_bouts = 0 if bout.n_reached else self.unreached_bouts + 1
        give_up = self.settings.give_up_after
        if give_up and self.unreached_bouts >= give_up and self.kind_explored is not None:
            self._give_up(self.kind_explored)

    def _give_up(self, kind: tuple) -> None:
        """Drop the hints of ``kind`` (their start was out of reach); keep its traces."""
        entries = self.hints.entries.pop(kind, [])
        self.given_up.append({"time": self.agent.world.time, "kind": kind,
                              "sightings": [e.sighting for e in entries]})
        self.unreached_bouts = 0

    def _learn_unguided(self) -> None:
        if not self.parts:
            return
        fit = learn_unguided_skill(Traces.concatenate(self.parts),
                                   np.concatenate(self.part_errors),
                                   config=self.settings.exploration, random_state=self.seed)
        self._take(fit, None, lambda: self.agent.add_skill(fit.skill))

    def _learn(self, hint: Any) -> None:
        s = self.settings
        if not self.parts:
            return
        fit = learn_gap_skill(Traces.concatenate(self.parts), hint.goal, config=s.exploration,
                              min_improvement=s.min_improvement, goal_error=s.goal_error,
                              random_state=self.seed, constant=s.fit_constant)
        kind = self.kind_explored

        def integrate() -> int:
            _, entry = self.hints.combined(kind)
            return integrate_skill(
                self.agent, fit.skill, hint, entry.recognition, credit=True,
                wellbeing=entry.wellbeing, region_vectors=entry.region_vectors,
                weight=s.credit_weight)

        self._take(fit, kind, integrate)

    def _take(self, fit: Any, kind: tuple | None, integrate: Any) -> None:
        """Keep ``fit`` if it has more improving traces than the last one kept.

        The first kept joins the agent (``integrate()`` returns its skill id) and is an
        acquisition; later ones replace its skill.
        """
        if fit is None or (self.fit is not None and fit.n_improving <= self.fit.n_improving):
            return
        self.fit = fit
        if self.skill_id is not None:
            self.agent.skills[self.skill_id] = fit.skill
            return
        if getattr(self.settings, "delivery_task", False):  # older checkpoints: none
            to_delivery_task(self.agent)
        self.skill_id = integrate()
        self.can_lift = True
        self.acquired_at = self.agent.world.time
        if self.on_acquire is not None:
            self.on_acquire(self, kind)
