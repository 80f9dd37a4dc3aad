"""PushBall off the wall: the old phase logic against the new one, on the same starts.

Episodes with a 1-robot, 1-ball world: the ball starts within 0.6 m (centre to the wall's
face) of a wall -- corners included -- or, separately, where the world's
``reset(seed=...)`` draws it (uniform); the robot at a random pose as ``reset`` draws it.
A scripted loop runs the handcrafted :class:`~sporadic.skills.ApproachBall` until it
succeeds (ball in the mouth), then ``PushBall`` until it ends, and again, until the ball
is within 0.3 m (surface to side) of the platform's footprint
(:func:`~sporadic.strategy.ball_edge_gaps`) or ``--time-limit`` simulated seconds pass.
``OldPushBall`` is a verbatim copy of ``PushBall`` before it learned to get a ball off a
wall; both run from the same starts in the same run.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/push_wall.py --episodes 30

Ends with ``wall_success_old=... wall_success_new=... random_success_old=...
random_success_new=...``.
"""

from __future__ import annotations

import argparse
import math
import multiprocessing as mp
import time
from collections.abc import Sequence

import numpy as np

from sporadic.skills.errors import GOAL_DISTANCE, NOT_HELD_PENALTY, approach_goal_error
from sporadic.skills.handcrafted import (
    STEP_TIMEOUT,
    ApproachBall,
    PushBall,
    _command,
    _steer_to,
    pose_from_landmarks,
)
from sporadic.strategy import ball_edge_gaps
from sporadic.world import (
    BALL_RADIUS,
    CHARGER_CENTER,
    FIELD_SIZE,
    PLATFORM_CENTER,
    PLATFORM_HEIGHT,
    Observation,
    World,
)


class OldPushBall:
    """Push a ball along the floor towards the platform (open paddles, lift down).

    Phases: ``retreat`` -- back off 1.2 s so the ball leaves the mouth; ``behind`` -- from
    the ball's estimated position ``b`` (image width and
    bearing, plus the triangulated pose) and the unit vector ``u`` from the ball to the
    platform, drive to the point ``b - 0.6 u`` behind the ball (via a side point if the
    ball is in the way); ``face`` -- turn to the ball; ``push`` -- drive at 0.25 m/s on
    arcs that keep the ball centred (``omega = theta_z - 1.5 x_b``, at most 0.5 rad/s;
    never on the spot, or the ball rolls out of the mouth). If the ball drifts off the
    line to the platform by more than 45 deg, or out of view, retreat and go behind it again. Done
    when the robot reaches the platform (``d_z`` < :data:`GOAL_DISTANCE` + 0.4), or timed
    out. The ball cannot climb the vertical side, so pushing never delivers.
    """

    name = "push_ball"

    def __init__(
        self,
        platform_center: Sequence[float] = PLATFORM_CENTER,
        charger_center: Sequence[float] = CHARGER_CENTER,
    ):
        self.platform_center = tuple(platform_center)
        self.charger_center = tuple(charger_center)
        self._eye = ApproachBall(platform_center, charger_center)
        self.start(None)

    def error(self, obs: Observation) -> float:
        """Approach-goal distance and bearing (no held-ball term: nothing is lifted)."""
        return float(
            approach_goal_error(obs) - NOT_HELD_PENALTY * (obs.h_b < 0.5 * PLATFORM_HEIGHT)
        )

    def start(self, obs: Observation | None) -> None:
        """Back to retreating from the ball, then getting behind it."""
        self.steps = 0
        self.arrived = False
        self._phase = "retreat"
        self._phase_steps = 0
        self._ball = None

    def _next(self, phase: str) -> None:
        self._phase = phase
        self._phase_steps = 0

    def act(self, obs: Observation, actuators: np.ndarray) -> np.ndarray:
        """Command (4,) of the current phase."""
        self.steps += 1
        self._phase_steps += 1
        pose = pose_from_landmarks(obs, self.platform_center, self.charger_center)
        if obs.ball_in_view:
            self._ball = self._eye._ball_estimate(obs, pose)
        if obs.d_z < GOAL_DISTANCE + 0.4:
            self.arrived = True
            return _command(0.0, 0.0, 1.0, 0.0)
        if self._ball is None:
            return _command(0.0, 0.8, 1.0, 0.0)
        b = self._ball
        u = np.asarray(self.platform_center, dtype=float) - b
        u /= max(float(np.linalg.norm(u)), 1e-6)
        if self._phase == "retreat":
            if self._phase_steps >= 12:
                self._next("behind")
            return _command(-0.3, 0.0, 1.0, 0.0)
        if self._phase == "behind":
            stage = b - 0.6 * u
            to_ball = b - pose[:2]
            # If the ball lies between robot and stage point, pass it on the near side.
            if float(np.dot(to_ball, u)) < 0.0 and float(np.linalg.norm(to_ball)) < 1.2:
                side = np.array([-u[1], u[0]])
                side = side if float(np.dot(pose[:2] - b, side)) > 0 else -side
                stage = b + 0.7 * side - 0.3 * u
            lim = 0.5 * FIELD_SIZE - 0.45
            stage = np.clip(stage, -lim, lim)
            v, omega, dist = _steer_to(pose, stage, v_max=0.5)
            if dist < 0.15 or self._phase_steps > 100:
                self._next("face")
            return _command(v, omega, 1.0, 0.0)
        if self._phase == "face":
            _, omega, _ = _steer_to(pose, b)
            heading = math.atan2(b[1] - pose[1], b[0] - pose[0]) - pose[2]
            heading = (heading + math.pi) % (2 * math.pi) - math.pi
            if abs(heading) < 0.08 or self._phase_steps > 60:
                self._next("push")
            return _command(0.0, omega, 1.0, 0.0)
        # push
        off_line = float(np.dot(np.array([math.cos(pose[2]), math.sin(pose[2])]), u))
        if not obs.ball_in_view or off_line < math.cos(math.radians(45.0)):
            self._next("retreat")
            return _command(0.0, 0.0, 1.0, 0.0)
        omega = float(np.clip(obs.theta_z - 1.5 * obs.x_b, -0.5, 0.5))
        return _command(0.25, omega, 1.0, 0.0)

    def done(self, obs: Observation) -> bool:
        """At the platform, or timed out."""
        return self.arrived or self.steps >= STEP_TIMEOUT


VARIANTS = {"old": OldPushBall, "new": PushBall}
EDGE_GAP = 0.3
"""Gap (m, ball surface to the platform's side) that counts as at the edge (issue 4)."""
WALL_BAND = 0.6
"""Wall starts: largest distance (m) of the ball's centre from a wall's face."""

_WORLD: World | None = None


def _world() -> World:
    global _WORLD
    if _WORLD is None:
        _WORLD = World()
    return _WORLD


def draw_start(kind: str, seed: int, index: int) -> tuple[np.ndarray, np.ndarray]:
    """(robot pose (3,), ball centre (2,)) of start ``index`` of ``kind`` ("wall"/"random")."""
    w = _world()
    rng = np.random.default_rng([seed, index, 0 if kind == "wall" else 1])
    w.reset(seed=rng)
    pose = w.robot_pose(0)
    if kind == "random":
        return pose, w.ball_positions()[0, :2].copy()
    half = 0.5 * FIELD_SIZE
    c = np.asarray(PLATFORM_CENTER, dtype=float)
    for _ in range(10000):
        off = rng.uniform(BALL_RADIUS + 0.02, WALL_BAND)
        along = rng.uniform(-half + BALL_RADIUS + 0.02, half - BALL_RADIUS - 0.02)
        side = int(rng.integers(4))
        xy = [
            np.array([along, half - off]),
            np.array([along, -half + off]),
            np.array([half - off, along]),
            np.array([-half + off, along]),
        ][side]
        if np.max(np.abs(xy - c)) < 0.5 + 0.35:
            continue
        if np.hypot(*(xy - pose[:2])) < 0.7:
            continue
        return pose, xy
    raise RuntimeError("could not draw a wall start")


def run_episode(job: tuple[str, str, int, int, float]) -> dict:
    """One episode: approach ball until it succeeds, then push; repeat until the edge."""
    kind, variant, seed, index, time_limit = job
    w = _world()
    pose, ball = draw_start(kind, seed, index)
    w.reset(robot_poses=pose[None], ball_positions=ball[None])
    approach, push = ApproachBall(), VARIANTS[variant]()
    skill = approach
    obs = w.perceive(0)
    skill.start(obs)
    n_steps = int(round(time_limit / w.config.control_dt))
    success, end, pushes, push_timeouts = False, "time", 0, 0
    for _ in range(n_steps):
        report = w.step(skill.act(obs, w.actuator_values(0))[None])
        obs = w.perceive(0)
        if report.tipped[0]:
            end = "tipped"
            break
        if ball_edge_gaps(w)[0] <= EDGE_GAP and not w.ball_on_platform(0):
            success, end = True, "edge"
            break
        if skill.done(obs):
            if skill is approach and approach.succeeded:
                skill, pushes = push, pushes + 1
            else:
                if skill is push and push.steps >= STEP_TIMEOUT:
                    push_timeouts += 1
                skill = approach
            skill.start(obs)
    return {
        "kind": kind,
        "variant": variant,
        "index": index,
        "success": success,
        "time": w.time,
        "end": end,
        "pushes": pushes,
        "push_timeouts": push_timeouts,
        "gap": float(ball_edge_gaps(w)[0]),
        "start": (pose.tolist(), ball.tolist()),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--episodes", type=int, default=30, help="episodes per kind of start")
    ap.add_argument("--time-limit", type=float, default=180.0, help="simulated s per episode")
    ap.add_argument("--workers", type=int, default=2, help="processes (at most 2)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--kinds", default="wall,random", help="comma list of wall, random")
    args = ap.parse_args()
    if not 1 <= args.workers <= 2:
        raise SystemExit(f"--workers must be 1 or 2; got {args.workers}")
    kinds = [k for k in args.kinds.split(",") if k]
    jobs = [
        (k, v, args.seed, i, args.time_limit)
        for k in kinds
        for i in range(args.episodes)
        for v in VARIANTS
    ]
    t0 = time.perf_counter()
    if args.workers == 1:
        results = [run_episode(j) for j in jobs]
    else:
        with mp.get_context("spawn").Pool(args.workers) as pool:
            results = pool.map(run_episode, jobs, chunksize=1)
    wall = time.perf_counter() - t0
    print(
        f"{args.episodes} episodes per start kind, <= {args.time_limit:g} s each, "
        f"seed {args.seed}, {args.workers} workers, wall {wall:.0f} s"
    )
    print(
        f"{'start':>7} {'push':>4} {'success':>8} {'median s':>9} {'pushes':>7} "
        f"{'push t/o':>8} {'tipped':>6}"
    )
    rates = {}
    for k in kinds:
        for v in VARIANTS:
            rs = [r for r in results if r["kind"] == k and r["variant"] == v]
            ok = [r for r in rs if r["success"]]
            rates[(k, v)] = len(ok) / max(len(rs), 1)
            med = np.median([r["time"] for r in ok]) if ok else float("nan")
            print(
                f"{k:>7} {v:>4} {rates[(k, v)]:8.2f} {med:9.1f} "
                f"{np.mean([r['pushes'] for r in rs]):7.1f} "
                f"{sum(r['push_timeouts'] for r in rs):8d} "
                f"{sum(r['end'] == 'tipped' for r in rs):6d}"
            )
        for v in VARIANTS:
            failed = [
                r["index"]
                for r in results
                if r["kind"] == k and r["variant"] == v and not r["success"]
            ]
            print(f"  {k} {v} failed starts: {failed}")
        if rates[(k, "old")] > 0:
            print(f"  {k} new/old success ratio {rates[(k, 'new')] / rates[(k, 'old')]:.2f}")
    print(
        " ".join(
            f"{k}_success_{v}={rates.get((k, v), float('nan')):.2f}"
            for k in ("wall", "random")
            for v in VARIANTS
        )
    )


if __name__ == "__main__":
    main()
