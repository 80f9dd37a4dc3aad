"""A society: N robots living in one arena, all stepped by one ``World.step(commands)``.

One control step of :meth:`Society.step`:

1. every robot in the arena gets its command from its own perception and measured
   actuators (:meth:`Teacher.command`, :meth:`Learner.command`);
2. ``World.step(commands)``; a tipped robot is set upright (counted);
3. every robot takes the step report and its new perception (rewards, the end of a skill
   run and its learning, the phases of an exploration bout);
4. sight (if observation is on): :func:`~sporadic.society.sight_matrix`; every learner that
   cannot lift yet pushes what it sees into its sighting windows; a window whose seen
   well-being rose is recognised (:func:`~sporadic.society.recognize_window`) with the
   learner's current knowledge, and its missing links become hints
   (:func:`~sporadic.imitation.gap_hints`) in the learner's :class:`HintPool`;
5. the ball return (:class:`~sporadic.society.BallReturn`); in the ``teacher_leaves`` arm,
   the teachers leave after ``leave_after`` of their deliveries were seen by someone.

Every acquisition of a skill is an :class:`Acquisition` (provenance): the learner, the
time, the sightings whose hints its combined hint was made of, the robots seen and their
chain depths then; its own depth is one more than the shallowest of those.

The whole society -- the world (MuJoCo's state pickles exactly), every robot's knowledge,
buffers and random generators -- is one picklable object: :func:`dump_checkpoint` and
:func:`load_checkpoint` checkpoint it, and a loaded society steps on bit for bit as the
original.
"""

from __future__ import annotations

import dataclasses
import pickle
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from sporadic.imitation import gap_hints
from sporadic.society.arena import ArenaConfig, BallReturn, StuckRescue, park_robot, right_robot
from sporadic.society.recognition import HintPool, RecognitionSettings, Sighting, recognize_window
from sporadic.society.robots import REPERTOIRE, Learner, Teacher
from sporadic.society.sight import SightBuffers, SightConfig, sight_matrix

__all__ = ["Acquisition", "LifeConfig", "Society", "dump_checkpoint", "load_checkpoint"]

CHECKPOINT_VERSION = 1
"""Bumped when the pickled layout changes (older checkpoints are not resumed)."""


@dataclass(frozen=True)
class LifeConfig:
    """How the society lives (the arms differ in ``observe`` and ``leave_after``)."""

    observe: bool = True
    """Learners watch the others (False: the ``alone`` arm)."""
    leave_after: int = 0
    """The teachers leave after this many of their deliveries were seen (0: never)."""
    seen_within: float = 2.0
    """A delivery counts as seen if someone had its robot in sight within this many s."""
    sight: SightConfig = SightConfig()
    arena: ArenaConfig = ArenaConfig()
    recognition: RecognitionSettings = RecognitionSettings()


@dataclass
class Acquisition:
    """One robot acquired a skill (provenance)."""

    learner: int
    time: float
    sightings: list[int]
    targets: list[int]
    target_depths: list[int]
    depth: int
    kind: str
    explore_seconds: float


@dataclass
class _Counters:
    steps_seen: np.ndarray = None  # (N, N) control steps i had j in sight
    deliveries: np.ndarray = None  # (N,)
    deliveries_seen: np.ndarray = None  # (N, N) i saw a delivery of j
    recognize_calls: np.ndarray = None  # (N,)
    missing_links: np.ndarray = None
    false_links: np.ndarray = None
    tipped: np.ndarray = None
    battery_empty_steps: np.ndarray = None
    robot_seconds: np.ndarray = None  # seconds in the arena


class Society:
    """Robots in one world (see the module docstring).

    Parameters
    ----------
    world : World
        Already reset to the start poses.
    robots : list of Teacher or Learner
        ``robots[i]`` is robot ``i`` of the world.
    config : LifeConfig
    seed : int
        Root of the society's own random streams (observation noise per observer,
        recognition bootstrap per observer, the ball return).
    moved : tuple of str
        Fields the learners' own skills move (for :func:`~sporadic.imitation.gap_hints`).
    """

    def __init__(self, world: Any, robots: list, config: LifeConfig, seed: int,
                 moved: tuple[str, ...] = ()) -> None:
        if len(robots) != world.n_robots:
            raise ValueError(f"got {len(robots)} robots for a world of {world.n_robots}")
        self.world = world
        self.robots = robots
        self.config = config
        self.moved = tuple(moved)
        n = world.n_robots
        ss = np.random.SeedSequence([int(seed), 14])
        s_sight, s_rec, s_ball = ss.spawn(3)
        self.rng_ball = np.random.default_rng(s_ball)
        self._rng_rec = [np.random.default_rng(s) for s in s_rec.spawn(n)]
        dt = world.config.control_dt
        self.buffers = [SightBuffers(i, n, world.n_balls, config.sight, dt,
                                     np.random.default_rng(s))
                        for i, s in enumerate(s_sight.spawn(n))]
        self.ball_return = BallReturn(config.arena, world.n_balls)
        self.rescue = StuckRescue(config.arena, n)
        self.rng_rescue = np.random.default_rng(ss.spawn(1)[0])
        self.active = np.ones(n, dtype=bool)
        self.sightings: list[Sighting] = []
        self.acquisitions: list[Acquisition] = []
        self.c = _Counters(
            steps_seen=np.zeros((n, n), np.int64), deliveries=np.zeros(n, np.int64),
            deliveries_seen=np.zeros((n, n), np.int64), recognize_calls=np.zeros(n, np.int64),
            missing_links=np.zeros(n, np.int64), false_links=np.zeros(n, np.int64),
            tipped=np.zeros(n, np.int64), battery_empty_steps=np.zeros(n, np.int64),
            robot_seconds=np.zeros(n))
        self._last_seen = np.full(n, -np.inf)  # when anyone last had robot j in sight
        self.seen_teacher_deliveries = 0
        self.left_at: float | None = None
        self.steps = 0
        self.recognize_wall = 0.0
        self.wall = dict.fromkeys(
            ("robots", "physics", "perception", "sight", "recognition", "arena"), 0.0)
        for r in robots:
            if isinstance(r, Learner):
                r.hints = HintPool()
                r.on_acquire = self._acquired
        self._obs = [world.perceive(i) for i in range(n)]

    def __setstate__(self, state: dict) -> None:
        # checkpoints written before the wall-time accounting existed
        state.setdefault("wall", dict.fromkeys(
            ("robots", "physics", "perception", "sight", "recognition", "arena"), 0.0))
        if "rescue" not in state:  # before the stuck rescue: none (their arena has no
            n = len(state["robots"])  # rescue_after, which reads as 0: never)
            state["rescue"] = StuckRescue(state["config"].arena, n)
            state["rng_rescue"] = np.random.default_rng(0)
        self.__dict__.update(state)

    # ---------------------------------------------------------------- stepping
    @property
    def time(self) -> float:
        """Simulated seconds."""
        return self.world.time

    def step(self) -> None:
        """One control step of everything (see the module docstring).

        CPU time of this process per part accumulates in :attr:`wall` (seconds of
        ``time.process_time``, which a loaded shared machine distorts far less than the
        wall clock; ``robots``: commands and the robots' own step handling, skill runs and
        learning included; ``physics``: ``World.step``; ``perception``; ``sight``: sight and
        the windows; ``recognition``; ``arena``: the ball return).
        """
        w, n = self.world, self.world.n_robots
        clock, wall = time.process_time, self.wall
        t0 = clock()
        cmds = np.zeros((n, 4))
        cmds[:, 2] = 1.0
        for i in np.flatnonzero(self.active):
            cmds[i] = self.robots[i].command(self._obs[i], w.actuator_values(int(i)))
        t1 = clock()
        rep = w.step(cmds)
        for i in np.flatnonzero(rep.tipped & self.active):
            right_robot(w, int(i))
            self.c.tipped[i] += 1
        t2 = clock()
        self._obs = [w.perceive(i) for i in range(n)]
        t3 = clock()
        for i in np.flatnonzero(self.active):
            r = self.robots[i]
            if isinstance(r, Learner):
                r.after_step(rep, self._obs[i], w)
        self.c.battery_empty_steps += rep.battery_empty & self.active
        self.c.robot_seconds += self.active * w.config.control_dt
        for _, r in rep.deliveries:
            if r >= 0:
                self.c.deliveries[r] += 1
        t4 = clock()
        rec0 = self.recognize_wall
        self._sight(rep)
        t5 = clock()
        self.ball_return.update(w, self.rng_ball)
        self.rescue.update(w, cmds, self.active, rep.battery_empty, self.rng_rescue)
        t6 = clock()
        rec = self.recognize_wall - rec0
        wall["robots"] += (t1 - t0) + (t4 - t3)
        wall["physics"] += t2 - t1
        wall["perception"] += t3 - t2
        wall["sight"] += (t5 - t4) - rec
        wall["recognition"] += rec
        wall["arena"] += t6 - t5
        self.steps += 1

    def run_until(self, t_end: float, *, callback: Any = None, every: float = 0.0) -> None:
        """Step until the simulated time reaches ``t_end``; ``callback(self)`` every ``every`` s.

        The callback runs when the time crosses a multiple of ``every`` (checkpoints,
        diffusion tests); it is not part of the society's time.
        """
        dt = self.world.config.control_dt
        k_end = round(t_end / dt)  # in control steps: MuJoCo's time drifts by rounding
        while round(self.time / dt) < k_end:
            self.step()
            if callback is not None and every > 0:
                k = round(self.time / dt)
                if k % round(every / dt) == 0:
                    callback(self)

    # ---------------------------------------------------------------- observation
    def _sight(self, rep: Any) -> None:
        w, cfg = self.world, self.config
        S = sight_matrix(w, cfg.sight.observer, self.active)
        self.c.steps_seen += S
        t = w.time
        self._last_seen[S.any(axis=0)] = t
        for _, r in rep.deliveries:
            if r < 0:
                continue
            self.c.deliveries_seen[:, r] += S[:, r]
            if isinstance(self.robots[r], Teacher) and t - self._last_seen[r] <= cfg.seen_within:
                self.seen_teacher_deliveries += 1
                if cfg.leave_after and self.left_at is None \
                        and self.seen_teacher_deliveries >= cfg.leave_after:
                    self._teachers_leave()
        if not cfg.observe:
            return
        watchers = [i for i, r in enumerate(self.robots)
                    if isinstance(r, Learner) and self.active[i] and r.skill_id is None]
        if not watchers:
            return
        poses = w.robot_poses()
        balls = w.ball_positions().copy()
        wb = np.array([w.wellbeing(i).value for i in range(w.n_robots)])
        labels = [r.label for r in self.robots]
        for i in watchers:
            for j, ep, truth in self.buffers[i].push(t, S[i], poses, balls, wb, labels):
                self._recognize(i, j, ep, truth)

    def _recognize(self, i: int, j: int, ep: Any, truth: list[str]) -> None:
        learner: Learner = self.robots[i]
        k = learner.knowledge
        if learner.agent.n_skills != len(k.skill_names):
            return
        t0 = time.process_time()
        target = self.robots[j]
        s = Sighting(observer=i, target=j, time=self.time, seen_fraction=ep.visible_fraction,
                     n_steps=len(ep), target_depth=int(target.depth),
                     target_lifted="lift_ball" in truth or "explore" in truth)
        knowledge = dataclasses.replace(k, layer=learner.agent.layer)
        out = recognize_window(knowledge, ep, self.world.config, self.config.recognition,
                               self._rng_rec[i])
        self.c.recognize_calls[i] += 1
        if out is not None:
            rec, sub = out
            s.n_links = len(rec.missing_links)
            if rec.log_likelihood is not None:
                s.score = float(rec.log_likelihood) / max(1, len(sub))
            if s.n_links and set(truth) <= REPERTOIRE:
                s.false_links = s.n_links
            hints = gap_hints(rec, sub, moved=self.moved) if s.n_links else ()
            s.hints = len(hints)
            vectors = np.column_stack([np.ones(len(sub)) if f == "battery" else sub.field(f)
                                       for f in learner.agent.fields])
            for h in hints:
                learner.hints.add(h, rec, sub.wellbeing, vectors, len(self.sightings))
            self.c.missing_links[i] += s.n_links
            self.c.false_links[i] += s.false_links
        self.sightings.append(s)
        self.recognize_wall += time.process_time() - t0

    def _acquired(self, learner: Learner, kind: tuple | None) -> None:
        # kind None: learned without a hint (the alone arm's unguided bouts)
        idx = learner.hints.sightings(kind) if kind is not None else []
        targets = [self.sightings[k].target for k in idx]
        depths = [self.sightings[k].target_depth for k in idx]
        known = [d for d in depths if d >= 0]
        learner.depth = 1 + min(known) if known else -1
        self.acquisitions.append(Acquisition(
            learner=learner.robot, time=self.time, sightings=idx, targets=targets,
            target_depths=depths, depth=learner.depth,
            kind=",".join(kind[0]) if kind is not None else "unguided",
            explore_seconds=learner.explore_seconds))

    def _teachers_leave(self) -> None:
        self.left_at = self.time
        for i, r in enumerate(self.robots):
            if isinstance(r, Teacher):
                self.active[i] = False
                park_robot(self.world, i)
        self._obs = [self.world.perceive(i) for i in range(self.world.n_robots)]

    # ---------------------------------------------------------------- records
    def provenance(self) -> list[dict]:
        """Every acquisition as a dict."""
        return [dataclasses.asdict(a) for a in self.acquisitions]

    def sighting_rows(self) -> list[dict]:
        """Every recognised window as a dict."""
        return [dataclasses.asdict(s) for s in self.sightings]

    def learners(self) -> list[Learner]:
        """The robots that started without a lift."""
        return [r for r in self.robots if isinstance(r, Learner)]


def dump_checkpoint(payload: Any) -> bytes:
    """Pickle ``payload`` (a :class:`Society`, or a dict holding one) as a checkpoint."""
    return pickle.dumps({"version": CHECKPOINT_VERSION, "payload": payload},
                        protocol=pickle.HIGHEST_PROTOCOL)


def load_checkpoint(data: bytes) -> Any:
    """What :func:`dump_checkpoint` pickled; ValueError for another version or format."""
    obj = pickle.loads(data)
    if not isinstance(obj, dict) or obj.get("version") != CHECKPOINT_VERSION:
        raise ValueError(
            f"not a society checkpoint of version {CHECKPOINT_VERSION} (got "
            f"{obj.get('version') if isinstance(obj, dict) else type(obj).__name__})")
    return obj["payload"]
