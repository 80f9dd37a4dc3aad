"""The society's arena: the paper's field with N robots and M balls, kept going.

Two things keep a long life in one arena going that the staged experiments reset away:

* **Ball return** (a departure from the paper, where the experimenter put the ball back):
  a ball that has rested on the platform (:meth:`~sporadic.world.World.ball_resting_on_platform`)
  for ``return_delay`` s is taken off and put on the floor at a random free spot -- at
  least ``clearance`` from every robot and three ball radii from every other ball, clear of
  the walls and the platform -- at rest.
* **Wall return** (a departure too): a ball that has stayed within ``wall_margin`` of a wall
  (its centre) for ``wall_delay`` s on end is put back the same way. Robots push balls
  to the walls, and a ball lodged against a wall or in a corner cannot be gripped: on
  seed 103 the teacher pushed one in the north-west corner for hours (601 yields, no
  delivery after 3,900 s) while a second lay in the south-east corner.
* **Rescuing a stuck robot** (the experimenter's hand again, counted): a robot that for
  ``rescue_after`` s commanded motion (on average at least 0.1 m/s or rad/s) but never left
  a disc of 0.15 m nor turned more than 0.5 rad away, and whose battery is not empty,
  is lifted and set down 0.6 m towards the field's centre (or the nearest free spot around
  that), facing the centre, at rest. The stall reflexes free most jams (two robots face to
  face, a robot along a wall); a robot wedged in a corner -- front at one wall, side at the
  other, e.g. (-4.52, 4.73) heading -2.86 rad, where no held command moved it more than
  0.11 m in 2 s -- they do not.
* **Righting a tipped robot** (never carrying on silently, DESIGN.md Sec. 2a): a robot whose
  roll or pitch passed :data:`~sporadic.world.world.TIP_ANGLE` is set back upright where
  it is, standing; every righting is counted.

A robot that *leaves* (the ``teacher_leaves`` arm) is parked outside the walls, where no
one can see it (the walls are higher than its camera) and its commands are ignored.

Chargers: one charging spot charges a full battery in a minute (1/60 per s) while a
robot's drain is 0.0002-0.001 per s; ten robots need about 0.005 per s, a third of what one
spot delivers, so one spot serves N = 10 when they queue; N = 20 needs about 60 % of it
(see docs/results.md for what was measured). The world has one spot; this module adds none.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from sporadic.world import BALL_RADIUS, World

__all__ = ["ArenaConfig", "BallReturn", "StuckRescue", "free_floor_spot", "park_robot",
           "right_robot"]


@dataclass(frozen=True)
class ArenaConfig:
    """The ball return and the righting of tipped robots."""

    return_delay: float = 5.0
    """Seconds a ball rests on the platform before it is put back on the floor."""
    clearance: float = 1.0
    """Least distance (m) of a returned ball from every robot."""
    wall_delay: float = 60.0
    """Seconds a ball stays at a wall before it is put back on the floor (0: never)."""
    wall_margin: float = 0.2
    """Distance (m) of a ball's centre from a wall's inner face within which it is at the
    wall (a ball touching it: its radius, 0.11)."""
    rescue_after: float = 120.0
    """Seconds of commanded motion without moving after which a robot is set down nearby
    (:class:`StuckRescue`; 0: never)."""

    def __post_init__(self) -> None:
        if not (self.return_delay >= 0 and self.clearance >= 0):
            raise ValueError(f"return_delay and clearance must be >= 0; got "
                             f"{self.return_delay}, {self.clearance}")
        if not self.rescue_after >= 0:
            raise ValueError(f"rescue_after must be >= 0 s; got {self.rescue_after}")
        if not (self.wall_delay >= 0 and self.wall_margin > 0):
            raise ValueError(f"wall_delay must be >= 0 and wall_margin > 0; got "
                             f"{self.wall_delay}, {self.wall_margin}")


def free_floor_spot(world: World, rng: np.random.Generator, *, ball: int | None = None,
                    clearance: float = 1.0, max_tries: int = 10000) -> np.ndarray:
    """A random (x, y) on the floor clear of robots, balls (but ``ball``), walls, platform."""
    half = 0.5 * world.config.field_size - 0.3
    robots = world.robot_poses()[:, :2]
    balls = world.ball_positions()[:, :2]
    others = np.delete(balls, ball, axis=0) if ball is not None else balls
    for _ in range(max_tries):
        xy = rng.uniform(-half, half, size=2)
        if world.arena.platform_gap(xy) < 0.35:
            continue
        if robots.size and np.min(np.hypot(*(robots - xy).T)) < clearance:
            continue
        if others.size and np.min(np.hypot(*(others - xy).T)) < 3 * BALL_RADIUS:
            continue
        return xy
    raise RuntimeError(f"no free floor spot found in {max_tries} tries; the arena is full")


def _set_free_body(world: World, joint: str, pos, quat) -> None:
    j = world.model.joint(joint)
    qadr, vadr = int(j.qposadr[0]), int(j.dofadr[0])
    d = world.data
    d.qpos[qadr : qadr + 3] = pos
    d.qpos[qadr + 3 : qadr + 7] = quat
    d.qvel[vadr : vadr + 6] = 0.0


def _refresh(world: World) -> None:
    mujoco.mj_kinematics(world.model, world.data)
    mujoco.mj_camlight(world.model, world.data)


class BallReturn:
    """Put balls that rest on the platform back on the floor after a delay.

    Parameters
    ----------
    config : ArenaConfig
    n_balls : int
    """

    def __init__(self, config: ArenaConfig, n_balls: int) -> None:
        self.config = config
        self.rest_since = np.full(n_balls, np.nan)
        self.wall_since = np.full(n_balls, np.nan)
        self.n_returned = 0
        self.n_wall_returned = 0

    def __setstate__(self, state: dict) -> None:
        # checkpoints written before the wall return
        if "wall_since" not in state:
            state.update(wall_since=np.full(len(state["rest_since"]), np.nan),
                         n_wall_returned=0)
        self.__dict__.update(state)

    def _put_back(self, world: World, rng: np.random.Generator, j: int) -> None:
        xy = free_floor_spot(world, rng, ball=j, clearance=self.config.clearance)
        _set_free_body(world, f"ball{j}_root", (xy[0], xy[1], BALL_RADIUS),
                       (1.0, 0.0, 0.0, 0.0))
        self.rest_since[j] = self.wall_since[j] = np.nan

    def update(self, world: World, rng: np.random.Generator) -> list[int]:
        """Call after every control step; returns the balls put back in this step."""
        wall_delay = getattr(self.config, "wall_delay", 0.0)  # older checkpoints: none
        t = world.time
        half = 0.5 * world.config.field_size
        at_wall = (half - np.abs(world.ball_positions()[:, :2]).max(axis=1)
                   < getattr(self.config, "wall_margin", 0.2))
        out = []
        for j in range(world.n_balls):
            if world.ball_resting_on_platform(j):
                if np.isnan(self.rest_since[j]):
                    self.rest_since[j] = t
                elif t - self.rest_since[j] >= self.config.return_delay - 1e-9:
                    self._put_back(world, rng, j)
                    out.append(j)
                    continue
            else:
                self.rest_since[j] = np.nan
            if wall_delay > 0 and at_wall[j]:
                if np.isnan(self.wall_since[j]):
                    self.wall_since[j] = t
                elif t - self.wall_since[j] >= wall_delay - 1e-9:
                    self._put_back(world, rng, j)
                    self.n_wall_returned += 1
                    out.append(j)
            else:
                self.wall_since[j] = np.nan
        if out:
            self.n_returned += len(out)
            _refresh(world)
        return out


class StuckRescue:
    """Set down robots that try to move but do not (see the module docstring).

    Sampled once a simulated second: the robot's position and its commanded speed and turn
    (their absolute values averaged over the second's control steps).

    Parameters
    ----------
    config : ArenaConfig
    n_robots : int
    """

    RADIUS = 0.15
    """A robot that stayed within this distance (m) of where it was has not moved..."""
    TURN = 0.5
    """... if its heading also stayed within this (rad) of where it is now (a sum of the
    turns would count the jitter of a robot scraping in a corner: on seed 100 one ran its
    battery empty there, 670 back-offs, never rescued by that rule)."""
    ACTIVITY = 0.1
    """Mean commanded |v| + |omega| above which it was trying to move."""
    STEP = 0.6
    """How far (m) it is set down towards the centre."""

    def __init__(self, config: ArenaConfig, n_robots: int) -> None:
        self.config = config
        self.n_rescued = np.zeros(n_robots, dtype=np.int64)
        self._track: list[list[tuple[float, ...]]] = [[] for _ in range(n_robots)]
        self._acc = np.zeros(n_robots)
        self._k = 0

    def update(self, world: World, commands: np.ndarray, active: np.ndarray,
               empty: np.ndarray, rng: np.random.Generator) -> list[int]:
        """Call after every control step with its commands; returns the robots set down."""
        after = float(getattr(self.config, "rescue_after", 0.0))
        if after <= 0:
            return []
        dt = world.config.control_dt
        per = max(1, int(round(1.0 / dt)))
        self._acc += np.abs(commands[:, 0]) + np.abs(commands[:, 1])
        self._k += 1
        if self._k < per:
            return []
        activity, self._acc, self._k = self._acc / self._k, np.zeros_like(self._acc), 0
        n_keep = max(2, int(round(after)))
        out = []
        poses = world.robot_poses()
        for i in range(world.n_robots):
            tr = self._track[i]
            if not active[i] or empty[i]:
                tr.clear()
                continue
            tr.append((float(poses[i, 0]), float(poses[i, 1]), float(activity[i]),
                       float(poses[i, 2])))
            if len(tr) > n_keep:
                del tr[0]
            if len(tr) < n_keep:
                continue
            a = np.array(tr)
            if a[:, 2].mean() < self.ACTIVITY:
                continue
            if np.max(np.hypot(*(a[:, :2] - a[-1, :2]).T)) >= self.RADIUS:
                continue
            if np.max(np.abs(np.angle(np.exp(1j * (a[:, 3] - a[-1, 3]))))) >= self.TURN:
                continue
            self._set_down(world, i, rng)
            self.n_rescued[i] += 1
            tr.clear()
            out.append(i)
        if out:
            _refresh(world)
        return out

    def _set_down(self, world: World, i: int, rng: np.random.Generator) -> None:
        xy = world.robot_pose(i)[:2]
        toward = -xy / max(float(np.hypot(*xy)), 1e-9)
        others = np.delete(world.robot_poses()[:, :2], i, axis=0)
        half = 0.5 * world.config.field_size - 0.4
        target = xy + self.STEP * toward
        for k in range(200):
            cand = target if k == 0 else target + rng.uniform(-0.5, 0.5, size=2) * (1 + k / 50)
            cand = np.clip(cand, -half, half)
            if world.arena.platform_gap(cand) < 0.4:
                continue
            if others.size and np.min(np.hypot(*(others - cand).T)) < 0.6:
                continue
            target = cand
            break
        yaw = math.atan2(-target[1], -target[0])
        _set_free_body(world, f"robot{i}_root", (target[0], target[1], 0.0),
                       (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)))


def right_robot(world: World, i: int) -> None:
    """Set robot ``i`` upright where it stands (same x, y, heading), at rest."""
    x, y, yaw = world.robot_pose(i)
    _set_free_body(world, f"robot{i}_root", (x, y, 0.0),
                   (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)))
    _refresh(world)


def park_robot(world: World, i: int) -> None:
    """Take robot ``i`` out of the arena: outside the walls, beyond anyone's sight."""
    half = 0.5 * world.config.field_size
    x = -half + 1.0 + 1.2 * i
    _set_free_body(world, f"robot{i}_root", (x, half + 3.0, 0.0), (1.0, 0.0, 0.0, 0.0))
    _refresh(world)
