"""The handcrafted skills: the demonstrator's, and the imitator's approach goal (Sec. 5).

Controllers see only what a real robot sees: its :class:`~sporadic.world.Observation` and
its measured actuator values I. They know the map (where the platform and charging spot
are), as the paper's robot is "given" the platform's coordinates; from the ranges and
bearings of these two landmarks a controller can triangulate its own pose
(:func:`pose_from_landmarks`), which the ball search uses to wander.

Skills (each implements :class:`~sporadic.skills.base.Skill`):

* :class:`ApproachBall` -- turn to and drive at the nearest visible ball until it sits
  between the open paddles (error: Eq. 1, :func:`~sporadic.skills.errors.approach_ball_error`);
  with no ball in view, turn on the spot, then wander to the next search waypoint.
* :class:`LiftBall` -- close the paddles, then raise the lift until the ball is above the
  platform's height (error: :func:`~sporadic.skills.errors.lift_error`).
* :class:`ApproachGoal` -- carry the lifted ball to the platform, stop at its edge (or when
  the bumper stalls against it), open the paddles over it, back off, lower the lift
  (error: :func:`~sporadic.skills.errors.approach_goal_error`).
* :class:`PushBall` -- with open paddles and the lift down, steer a captured ball towards
  the platform (the control variant: it can never get the ball up); a ball pinned at a
  wall is first gripped and pulled off it, the lift still down.

The imitator's own approach goal: :class:`PlatformApproach` (the same approach with the
gripper at rest, ending at the platform's edge) and :class:`HoldingApproach` (with a ball
held up, the demonstrator's approach goal carrying it as high as it can; else
:class:`PlatformApproach`); :class:`TurnHeld`, a turn away from the platform with the ball
held up (the second unknown skill of the two-gap demonstration).

The demonstrators that chain these skills are in :mod:`sporadic.skills.demonstrators`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any, Self

import numpy as np

from sporadic.skills.errors import (
    GOAL_DISTANCE,
    LIFT_TARGET,
    NOT_HELD_PENALTY,
    approach_ball_error,
    arena_errors,
    lift_error,
)
from sporadic.world import (
    BALL_RADIUS,
    CAMERA_FOVX,
    CAMERA_POS,
    CHARGER_CENTER,
    CONTROL_DT,
    FIELD_SIZE,
    LIFT_TRAVEL,
    PLATFORM_CENTER,
    PLATFORM_HEIGHT,
    PLATFORM_SIZE,
    Arena,
    Observation,
)
from sporadic.world.arena import segment_samples_in_square as _segment_hits_square
from sporadic.world.perception import GRIP_POINT

__all__ = [
    "IDLE",
    "ApproachBall",
    "ApproachGoal",
    "HoldingApproach",
    "LiftBall",
    "MapSkill",
    "PlatformApproach",
    "PushBall",
    "TurnHeld",
    "pose_from_landmarks",
]

_TAN_HALF_X = math.tan(math.radians(CAMERA_FOVX) / 2.0)

GRIP_WIDTH = 0.47
"""Ball image width at which the ball is between the paddles and can be gripped (the
width at the grip point is :data:`~sporadic.skills.errors.GRIP_TARGET` [2] = 0.58)."""
GRIP_CENTRED = 0.12
"""Largest |x_b| at which the paddles still close on the ball."""
LIFT_COMMAND = 0.4
"""Lift height (m) commanded to carry a ball over the platform (ball bottom ~0.39 m)."""
RELEASE_MARGIN = 0.10
"""How far (m) inside the platform's edge the held ball's centre must be for the release
(the bumper meets the edge at 0.13 m)."""
STAGE_DISTANCE = 0.8
"""Distance (m) from the platform's face at which the goal approach lines up."""
STEP_TIMEOUT = 900
"""Control steps after which a skill gives up (90 s)."""

IDLE = "idle"
"""Label of the demonstrator when no skill runs (task done)."""


def _command(v: float = 0.0, omega: float = 0.0, paddle: float = 1.0, lift: float = 0.0):
    return np.array([v, omega, paddle, lift], dtype=float)


def pose_from_landmarks(
    obs: Observation,
    platform_center: Sequence[float] = PLATFORM_CENTER,
    charger_center: Sequence[float] = CHARGER_CENTER,
) -> np.ndarray:
    """Triangulate (x, y, yaw) from the ranges and bearings of platform and charger.

    With landmarks A (platform) and B (charger) seen at ranges d_A, d_B and bearings
    t_A, t_B, the robot-frame vector ``d_A u(t_A) - d_B u(t_B)`` is ``A - B`` rotated by
    ``-yaw``; this gives the yaw, then ``p = A - d_A u(yaw + t_A)``.

    Examples
    --------
    >>> from sporadic.world import observation_from_poses
    >>> o = observation_from_poses([1.0, -2.0, 0.7], np.zeros((0, 3)),
    ...                            platform_center=PLATFORM_CENTER, charger_center=CHARGER_CENTER)
    >>> pose_from_landmarks(o).round(6).tolist()
    [1.0, -2.0, 0.7]
    """
    # plain floats (it runs on every step of every wrapped skill): the same operations as
    # the vector form above
    ax, ay = float(platform_center[0]), float(platform_center[1])
    bx, by = float(charger_center[0]), float(charger_center[1])
    d_z, t_z, d_c, t_c = float(obs.d_z), float(obs.theta_z), float(obs.d_c), float(obs.theta_c)
    rx = d_z * math.cos(t_z) - d_c * math.cos(t_c)
    ry = d_z * math.sin(t_z) - d_c * math.sin(t_c)
    yaw = math.atan2(ay - by, ax - bx) - math.atan2(ry, rx)
    yaw = (yaw + math.pi) % (2 * math.pi) - math.pi
    return np.array([ax - d_z * math.cos(yaw + t_z), ay - d_z * math.sin(yaw + t_z), yaw])


def _steer_to(pose: np.ndarray, target: Sequence[float], v_max: float = 0.5):
    """(v, omega, distance) driving from ``pose`` towards the point ``target``."""
    dx, dy = target[0] - pose[0], target[1] - pose[1]
    dist = math.hypot(dx, dy)
    bearing = (math.atan2(dy, dx) - pose[2] + math.pi) % (2 * math.pi) - math.pi
    omega = float(np.clip(2.0 * bearing, -1.5, 1.5))
    v = v_max * max(0.0, math.cos(bearing)) ** 3 * min(1.0, dist)
    return v, omega, dist


class MapSkill:
    """Base of the handcrafted skills that find their way by the map of the arena.

    The map is what :class:`~sporadic.world.Arena` says of the field, the platform and the
    charger: the platform and the charger are the landmarks the pose is triangulated from
    (:func:`pose_from_landmarks`), the platform the obstacle to go round and the goal, the
    field's walls the bound of every way point. The defaults are the paper's arena;
    :meth:`from_arena` takes another.

    Parameters
    ----------
    platform_center, charger_center : (2,) sequence of float
        Centres of the platform and of the charging spot (m).
    platform_size : float
        Side of the platform (m).
    field_size : float
        Side of the walled field (m).
    platform_height : float
        Height of the platform's top (m): a ball held at least half as high is up.
    """

    def __init__(
        self,
        platform_center: Sequence[float] = PLATFORM_CENTER,
        charger_center: Sequence[float] = CHARGER_CENTER,
        platform_size: float = PLATFORM_SIZE,
        *,
        field_size: float = FIELD_SIZE,
        platform_height: float = PLATFORM_HEIGHT,
    ):
        self.platform_center = tuple(platform_center)
        self.charger_center = tuple(charger_center)
        self.platform_size = platform_size
        self.field_size = field_size
        self.platform_height = platform_height
        self.start(None)

    @classmethod
    def from_arena(cls, arena: Arena, **kwargs: Any) -> Self:
        """The skill on the map of ``arena`` (``kwargs``: the skill's other parameters)."""
        return cls(arena.platform_center, arena.charger_center, arena.platform_size,
                   field_size=arena.field_size, platform_height=arena.platform_height,
                   **kwargs)

    def map(self) -> dict[str, Any]:
        """The map as keyword arguments of another skill's constructor."""
        return {"platform_center": self.platform_center,
                "charger_center": self.charger_center, "platform_size": self.platform_size,
                "field_size": self.field_size, "platform_height": self.platform_height}

    def start(self, obs: Observation | None) -> None:  # pragma: no cover - abstract
        """Begin a run from ``obs`` (None: before the first)."""
        raise NotImplementedError


class ApproachBall(MapSkill):
    """Turn to and drive at the nearest visible ball until it can be gripped.

    In view: ``omega = -2 x_b`` (x_b > 0 is right of centre); ``v`` falls from 0.6 m/s
    towards 0.08 m/s as the ball's width approaches :data:`GRIP_WIDTH`, and falls further
    while the ball is off-centre. Not in view: turn on the spot at 1 rad/s for one full
    turn (after first driving to where the ball was last seen, if it was), then drive round
    to the far side of the platform (which is taller than the
    camera and hides what lies behind it) and turn again. If the platform stands between
    the robot and the ball, drive via the nearest free corner point first.

    Done when the ball is wide and centred enough to grip (success), or after
    :data:`STEP_TIMEOUT` steps, or when the error has not improved for 8 s while a ball was
    in view (failure).
    """

    name = "approach_ball"

    def error(self, obs: Observation) -> float:
        """Eq. 1, :func:`~sporadic.skills.errors.approach_ball_error`."""
        return approach_ball_error(obs)

    def start(self, obs: Observation | None) -> None:
        """Reset the search and the progress monitor."""
        self.steps = 0
        self.succeeded = False
        self._search_steps = 0
        self._wander_steps = 0
        self._mode = "turn"
        self._best = math.inf
        self._since_best = 0
        self._corner = None
        self._corner_steps = 0
        self._searches = 0
        self._target = np.zeros(2)
        self._last_ball = None
        self._memory_steps = 0
        self._via = None

    def _search_target(self, pose: np.ndarray) -> np.ndarray:
        """Where to look next: beyond the platform, whose shadow hides the ball.

        From anywhere a full turn sees the whole field except what the platform (taller
        than the camera) or another robot hides; the far side of the platform sees the
        platform's shadow. Later searches turn this direction by 90 deg each time.
        """
        c = np.asarray(self.platform_center, dtype=float)
        u = c - pose[:2]
        n = float(np.linalg.norm(u))
        u = u / n if n > 1e-6 else np.array([1.0, 0.0])
        ang = 0.5 * math.pi * self._searches
        rot = np.array([[math.cos(ang), -math.sin(ang)], [math.sin(ang), math.cos(ang)]])
        q = c + rot @ u * (0.5 * self.platform_size + 1.5)
        lim = 0.5 * self.field_size - 0.8
        self._searches += 1
        return np.clip(q, -lim, lim)

    def _grippable(self, obs: Observation) -> bool:
        return obs.ball_in_view and obs.w_b >= GRIP_WIDTH and abs(obs.x_b) <= GRIP_CENTRED

    def _ball_estimate(self, obs: Observation, pose: np.ndarray) -> np.ndarray:
        """World (x, y) of the seen ball from its image width and position."""
        dist = BALL_RADIUS / max(obs.w_b, 1e-3) / _TAN_HALF_X
        ground = math.sqrt(max(dist * dist - (CAMERA_POS[2] - BALL_RADIUS) ** 2, 0.0))
        bearing = pose[2] - math.atan(obs.x_b * _TAN_HALF_X)
        return pose[:2] + ground * np.array([math.cos(bearing), math.sin(bearing)])

    def _detour(self, pose: np.ndarray, goal: np.ndarray) -> np.ndarray | None:
        """A corner point to go round the platform by, if it blocks the way to ``goal``.

        The last 0.4 m before the goal are not checked: a ball lying next to the
        platform must be reachable along its side.
        """
        c = np.asarray(self.platform_center, dtype=float)
        p = pose[:2]
        span = goal - p
        length = float(np.linalg.norm(span))
        if length < 0.5:
            return None
        end = p + span * (length - 0.4) / length
        if not _segment_hits_square(p, end, c, 0.5 * self.platform_size + 0.3):
            return None
        h = 0.5 * self.platform_size + 0.75
        best, best_len = None, math.inf
        for sx in (-1.0, 1.0):
            for sy in (-1.0, 1.0):
                q = c + h * np.array([sx, sy])
                if np.linalg.norm(q - p) < 0.5:
                    continue
                if _segment_hits_square(p, q, c, 0.5 * self.platform_size + 0.3):
                    continue
                total = float(np.linalg.norm(q - p) + np.linalg.norm(goal - q))
                if total < best_len:
                    best, best_len = q, total
        return best

    def _route(self, pose: np.ndarray, goal: np.ndarray) -> tuple[float, float]:
        """(v, omega) towards ``goal``, via a platform corner kept until reached."""
        if self._via is not None and float(np.linalg.norm(self._via - pose[:2])) < 0.3:
            self._via = None
        if self._via is None:
            self._via = self._detour(pose, goal)
        v, omega, _ = _steer_to(pose, goal if self._via is None else self._via)
        return v, omega

    def act(self, obs: Observation, actuators: np.ndarray) -> np.ndarray:
        """Command (4,): drive at the ball with open paddles and the lift down."""
        self.steps += 1
        e = self.error(obs)
        pose = pose_from_landmarks(obs, self.platform_center, self.charger_center)
        if self._corner is not None:
            v, omega, dist = _steer_to(pose, self._corner)
            self._corner_steps += 1
            if dist < 0.25 or self._corner_steps > 150:
                self._corner = None
            else:
                return _command(v, omega, 1.0, 0.0)
        if obs.ball_in_view:
            if e < self._best - 1e-3:
                self._best, self._since_best = e, 0
            else:
                self._since_best += 1
            self._search_steps = 0
            self._mode = "turn"
            self._last_ball = self._ball_estimate(obs, pose)
            self._memory_steps = 0
            self._via = None
            if obs.w_b < GRIP_WIDTH - 0.1:
                self._corner = self._detour(pose, self._last_ball)
                if self._corner is not None:
                    self._corner_steps = 0
                    v, omega, _ = _steer_to(pose, self._corner)
                    return _command(v, omega, 1.0, 0.0)
            omega = float(np.clip(-2.0 * obs.x_b, -1.5, 1.5))
            closeness = np.clip((GRIP_WIDTH + 0.02 - obs.w_b) / 0.25, 0.0, 1.0)
            v = 0.08 + 0.52 * closeness
            v *= max(0.0, 1.0 - (2.5 if obs.w_b > 0.25 else 1.2) * abs(obs.x_b))
            if obs.w_b >= GRIP_WIDTH and abs(obs.x_b) <= GRIP_CENTRED:
                v = 0.0
            return _command(v, omega, 1.0, 0.0)
        if self._last_ball is not None:
            # Lost from view: go to where it was last seen before searching.
            self._memory_steps += 1
            v, omega = self._route(pose, self._last_ball)
            if float(np.linalg.norm(self._last_ball - pose[:2])) < 0.8 or self._memory_steps > 200:
                self._last_ball = None
            return _command(v, omega, 1.0, 0.0)
        if self._mode == "turn":
            self._search_steps += 1
            if self._search_steps * CONTROL_DT * 1.0 > 2 * math.pi + 1.0:
                self._mode = "wander"
                self._wander_steps = 0
                self._via = None
                self._target = self._search_target(pose)
            return _command(0.0, 1.0, 1.0, 0.0)
        self._wander_steps += 1
        v, omega = self._route(pose, self._target)
        dist = float(np.linalg.norm(self._target - pose[:2]))
        if dist < 0.4 or self._wander_steps > 200:
            self._mode = "turn"
            self._search_steps = 0
        return _command(v, omega, 1.0, 0.0)

    def done(self, obs: Observation) -> bool:
        """Ball grippable (``succeeded``), stalled for 8 s, or timed out."""
        if self._grippable(obs):
            self.succeeded = True
            return True
        return self.steps >= STEP_TIMEOUT or self._since_best > 80


class LiftBall:
    """Grip and raise: close the paddles, then lift until ``h_b`` reaches its goal.

    Phase 1 closes the paddles (standing still) until the measured opening stops
    changing; if they closed fully nothing was between them (failure). Phase 2 commands the
    lift to :data:`LIFT_COMMAND`; success when ``h_b`` is within 0.02 m of
    :data:`~sporadic.skills.errors.LIFT_TARGET`, failure when the lift is up but ``h_b``
    stayed near 0 (the ball slipped out).
    """

    name = "lift_ball"

    def __init__(self, target: float = LIFT_TARGET):
        self.target = target
        self.start(None)

    def error(self, obs: Observation) -> float:
        """:func:`~sporadic.skills.errors.lift_error`."""
        return lift_error(obs, target=self.target)

    def start(self, obs: Observation | None) -> None:
        """Back to phase 1 (closing)."""
        self.steps = 0
        self.succeeded = False
        self.failed = False
        self._phase = "close"
        self._last_paddle = None
        self._still = 0

    def act(self, obs: Observation, actuators: np.ndarray) -> np.ndarray:
        """Command (4,): stand still, close the paddles, raise the lift."""
        self.steps += 1
        paddle = float(actuators[2])
        if self._phase == "close":
            if self._last_paddle is not None and abs(paddle - self._last_paddle) < 0.003:
                self._still += 1
            else:
                self._still = 0
            self._last_paddle = paddle
            if self._still >= 2:
                if paddle < 0.1:
                    self.failed = True
                else:
                    self._phase = "lift"
            return _command(0.0, 0.0, 0.0, 0.0)
        if float(actuators[3]) > LIFT_COMMAND - 0.03 and obs.h_b < 0.1:
            self.failed = True
        return _command(0.0, 0.0, 0.0, LIFT_COMMAND)

    def done(self, obs: Observation) -> bool:
        """Ball up (``succeeded``), slipped or missed (``failed``), or timed out."""
        if self._phase == "lift" and abs(obs.h_b - self.target) <= 0.02:
            self.succeeded = True
            return True
        return self.failed or self.steps >= 100


class ApproachGoal(MapSkill):
    """Carry the lifted ball to the platform, release it over the edge, back off.

    The robot triangulates its pose from the landmarks (:func:`pose_from_landmarks`) and
    approaches the face of the platform it is on the side of, straight on, so it never
    scrapes a corner: ``stage`` drives to a point :data:`STAGE_DISTANCE` out from that
    face's middle; ``align`` turns to the platform centre; ``drive`` creeps in
    (``omega = 1.5 theta_z``) until the held ball's centre is :data:`RELEASE_MARGIN` inside
    the platform's edge, or the bumper stalls with the ball over it. Then ``release``
    opens the paddles, ``back`` backs off 1.5 s with the lift still up, ``lower`` lowers it.
    If ``h_b`` falls below half the platform height before the release, the ball is lost
    (failure).
    """

    name = "approach_goal"

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._error = arena_errors(
            Arena(platform_size=self.platform_size, platform_height=self.platform_height)
        )["approach_goal"]

    def error(self, obs: Observation) -> float:
        """The approach-goal error of this platform's size and height (``arena_errors``)."""
        return self._error(obs)

    def start(self, obs: Observation | None) -> None:
        """Back to the staging phase."""
        self.steps = 0
        self.succeeded = False
        self.failed = False
        self.released = False
        self._phase = "stage"
        self._phase_steps = 0
        self._stall = 0
        self._normal = None

    def _next(self, phase: str) -> None:
        self._phase = phase
        self._phase_steps = 0

    def _ball_inside(self, pose: np.ndarray) -> float:
        """How far (m) the held ball's centre is inside the platform's edge (< 0 outside)."""
        c, s = math.cos(pose[2]), math.sin(pose[2])
        bx = pose[0] + c * GRIP_POINT[0] - s * GRIP_POINT[1]
        by = pose[1] + s * GRIP_POINT[0] + c * GRIP_POINT[1]
        off = np.abs(np.array([bx, by]) - np.asarray(self.platform_center))
        return 0.5 * self.platform_size - float(off.max())

    def act(self, obs: Observation, actuators: np.ndarray) -> np.ndarray:
        """Command (4,) of the current phase."""
        self.steps += 1
        self._phase_steps += 1
        hold = _command(0.0, 0.0, 0.0, LIFT_COMMAND)
        if self._phase in ("stage", "align", "drive") and obs.h_b < 0.5 * self.platform_height:
            self.failed = True
            return _command(0.0, 0.0, 1.0, 0.0)
        pose = pose_from_landmarks(obs, self.platform_center, self.charger_center)
        centre = np.asarray(self.platform_center, dtype=float)
        if self._normal is None:
            rel = pose[:2] - centre
            k = int(np.argmax(np.abs(rel)))
            self._normal = np.zeros(2)
            self._normal[k] = math.copysign(1.0, rel[k])
        if self._phase == "stage":
            stage = centre + self._normal * (0.5 * self.platform_size + STAGE_DISTANCE)
            v, omega, dist = _steer_to(pose, stage, v_max=0.45)
            if dist < 0.12 or self._phase_steps > 300:
                self._next("align")
            hold[0], hold[1] = v, omega
            return hold
        if self._phase == "align":
            hold[1] = float(np.clip(2.0 * obs.theta_z, -1.0, 1.0))
            if abs(obs.theta_z) < 0.05 or self._phase_steps > 60:
                self._next("drive")
            return hold
        if self._phase == "drive":
            inside = self._ball_inside(pose)
            v = float(np.clip(0.8 * (RELEASE_MARGIN + 0.35 - inside), 0.1, 0.3))
            if abs(actuators[0]) < 0.02 and self._phase_steps > 10:
                self._stall += 1
            else:
                self._stall = 0
            if inside >= RELEASE_MARGIN or (self._stall >= 10 and inside > 0.05):
                self._next("release")
                self.released = True
                return _command(0.0, 0.0, 1.0, LIFT_COMMAND)
            if self._stall >= 30 or self._phase_steps > 300:
                self._normal = None
                self._next("stage")
            hold[0] = v
            hold[1] = float(np.clip(1.5 * obs.theta_z, -0.5, 0.5))
            return hold
        if self._phase == "release":
            if self._phase_steps >= 8 and actuators[2] > 0.9:
                self._next("back")
            return _command(0.0, 0.0, 1.0, LIFT_COMMAND)
        if self._phase == "back":
            if self._phase_steps >= 15:
                self._next("lower")
            return _command(-0.3, 0.0, 1.0, LIFT_COMMAND)
        if self._phase_steps >= 15 or actuators[3] < 0.03:
            self.succeeded = True
        return _command(0.0, 0.0, 1.0, 0.0)

    def done(self, obs: Observation) -> bool:
        """Released and backed off (``succeeded``), ball lost (``failed``), or timed out."""
        return self.succeeded or self.failed or self.steps >= STEP_TIMEOUT


class PushBall(MapSkill):
    """Push a ball along the floor towards the platform (lift down).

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

    A ball at a wall (or in a corner): when the stage point ``b - 0.6 u`` lies more than
    :attr:`pin_tolerance` outside the reachable field (0.45 m from the walls), nobody can
    get behind the ball, and pushing it from the field side only presses it into the wall
    (measured: a robot pushing along a wall cannot turn off it with the ball against the
    wall-side paddle). So ``behind`` hands over to four wall phases that pull the ball
    off the wall first, with the paddles and never the lift (``h_b`` stays on the floor):
    ``wall_catch`` -- drive at the ball as :class:`ApproachBall` does until it sits
    between the open paddles (lost from view or 15 s: ``retreat``); ``wall_grip`` -- stand
    and close the paddles until they stop moving (closed on nothing: release);
    ``wall_pull`` -- back off with the ball gripped at 0.3 m/s, the way the robot came,
    which is open field, until ``b - 0.6 u`` lies :attr:`pull_margin` inside the reachable
    field, or the rear nears a wall, or after :attr:`pull_steps` steps; ``wall_release``
    -- stand and open the paddles; then ``retreat``, and ``behind`` goes round the ball
    on a circle of :attr:`orbit_radius` (the way that stays in the field, else the shorter;
    the normal side pass clipped the ball and pushed it back to the wall) to the stage
    point, then the normal phases. (Turning on the spot with the gripped ball, to push on
    at once, was tried: the ball drags on the floor and the robot pivots about it.) Where
    the stage point is reachable nothing changes: the paddles stay open.
    """

    name = "push_ball"

    pin_tolerance = 0.05
    """How far (m) the stage point may lie outside the reachable field before the ball
    counts as pinned against a wall."""
    pull_margin = 0.15
    """How far (m) inside the reachable field the stage point must be to end a pull."""
    orbit_radius = 0.8
    """Radius (m) of the circle about the ball on which the robot goes round it after a pull."""
    pull_steps = 60
    """Longest pull (control steps; 6 s at 0.3 m/s, about 1.8 m)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self._eye = ApproachBall(*args, **kwargs)
        super().__init__(*args, **kwargs)
        self._goal_error = arena_errors(
            Arena(platform_size=self.platform_size, platform_height=self.platform_height)
        )["approach_goal"]

    def error(self, obs: Observation) -> float:
        """Approach-goal distance and bearing (no held-ball term: nothing is lifted)."""
        return float(
            self._goal_error(obs)
            - NOT_HELD_PENALTY * (obs.h_b < 0.5 * self.platform_height)
        )

    def start(self, obs: Observation | None) -> None:
        """Back to retreating from the ball, then getting behind it."""
        self.steps = 0
        self.arrived = False
        self._phase = "retreat"
        self._phase_steps = 0
        self._ball = None
        self._last_paddle = None
        self._still = 0
        self._pulled = None
        self._orbit = None

    def _next(self, phase: str) -> None:
        self._phase = phase
        self._phase_steps = 0
        self._last_paddle = None
        self._still = 0

    @staticmethod
    def _excess(b: np.ndarray, u: np.ndarray, lim: float) -> float:
        """How far (m, per axis, the larger) ``b - 0.6 u`` lies outside ``[-lim, lim]^2``."""
        return float(np.max(np.abs(b - 0.6 * u)) - lim)

    def _paddles_still(self, actuators: np.ndarray) -> bool:
        """Whether the measured paddle opening stopped changing (2 steps in a row)."""
        paddle = float(actuators[2])
        if self._last_paddle is not None and abs(paddle - self._last_paddle) < 0.003:
            self._still += 1
        else:
            self._still = 0
        self._last_paddle = paddle
        return self._still >= 2

    def act(self, obs: Observation, actuators: np.ndarray) -> np.ndarray:
        """Command (4,) of the current phase."""
        self.steps += 1
        self._phase_steps += 1
        pose = pose_from_landmarks(obs, self.platform_center, self.charger_center)
        if obs.ball_in_view:
            self._ball = self._eye._ball_estimate(obs, pose)
        if self._phase.startswith("wall_"):
            return self._act_wall(obs, np.asarray(actuators, dtype=float), pose)
        if obs.d_z < GOAL_DISTANCE + 0.4:
            self.arrived = True
            return _command(0.0, 0.0, 1.0, 0.0)
        if self._ball is None:
            return _command(0.0, 0.8, 1.0, 0.0)
        b = self._ball
        u = np.asarray(self.platform_center, dtype=float) - b
        u /= max(float(np.linalg.norm(u)), 1e-6)
        lim = 0.5 * self.field_size - 0.45
        if self._phase == "retreat":
            if self._phase_steps >= 12:
                self._next("behind")
            return _command(-0.3, 0.0, 1.0, 0.0)
        if self._phase == "behind":
            if self._excess(b, u, lim) > self.pin_tolerance:
                self._next("wall_catch")
                return self._act_wall(obs, np.asarray(actuators, dtype=float), pose)
            stage = b - 0.6 * u
            if self._orbit is not None:
                target, there = self._orbit_target(pose, b, stage, lim)
                v, omega, dist = _steer_to(pose, target, v_max=0.5)
                if (there and dist < 0.15) or self._phase_steps > 200:
                    self._orbit = None
                    self._next("face")
                return _command(v, omega, 1.0, 0.0)
            to_ball = b - pose[:2]
            # If the ball lies between robot and stage point, pass it on the near side.
            if float(np.dot(to_ball, u)) < 0.0 and float(np.linalg.norm(to_ball)) < 1.2:
                side = np.array([-u[1], u[0]])
                side = side if float(np.dot(pose[:2] - b, side)) > 0 else -side
                stage = b + 0.7 * side - 0.3 * u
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

    def _act_wall(self, obs: Observation, actuators: np.ndarray, pose: np.ndarray) -> np.ndarray:
        """Command (4,) of the wall phases: catch, grip, pull back, release."""
        if self._phase == "wall_catch":
            if self._eye._grippable(obs):
                self._next("wall_grip")
                return _command(0.0, 0.0, 0.0, 0.0)
            if not obs.ball_in_view or self._phase_steps > 150:
                self._next("retreat")
                return _command(0.0, 0.0, 1.0, 0.0)
            omega = float(np.clip(-2.0 * obs.x_b, -1.5, 1.5))
            closeness = np.clip((GRIP_WIDTH + 0.02 - obs.w_b) / 0.25, 0.0, 1.0)
            v = (0.08 + 0.32 * closeness) * max(0.0, 1.0 - 2.5 * abs(obs.x_b))
            return _command(v, omega, 1.0, 0.0)
        if self._phase == "wall_grip":
            if self._paddles_still(actuators) or self._phase_steps > 40:
                self._pulled = 0.0 if actuators[2] > 0.1 else None
                self._next("wall_pull" if actuators[2] > 0.1 else "wall_release")
            return _command(0.0, 0.0, 0.0, 0.0)
        if self._phase == "wall_pull":
            b = self._ball
            u = np.asarray(self.platform_center, dtype=float) - b
            u /= max(float(np.linalg.norm(u)), 1e-6)
            free = self._excess(b, u, 0.5 * self.field_size - 0.45) < -self.pull_margin
            rear = pose[:2] - 0.6 * np.array([math.cos(pose[2]), math.sin(pose[2])])
            blocked = float(np.max(np.abs(rear))) > 0.5 * self.field_size - 0.1
            if free or blocked or self._phase_steps > self.pull_steps:
                self._next("wall_release")
                return _command(0.0, 0.0, 0.0, 0.0)
            return _command(-0.3, 0.0, 0.0, 0.0)
        # wall_release
        if (self._paddles_still(actuators) and actuators[2] > 0.9) or self._phase_steps > 40:
            self._orbit = self._pulled
            self._pulled = None
            self._next("retreat")
        return _command(0.0, 0.0, 1.0, 0.0)

    def _orbit_target(
        self, pose: np.ndarray, b: np.ndarray, stage: np.ndarray, lim: float
    ) -> tuple[np.ndarray, bool]:
        """(point to steer to, whether it is the stage point) going round the ball ``b``.

        On the circle of radius :attr:`orbit_radius` about the ball, 40 deg ahead of the
        robot's angle, the way round (chosen once per orbit) that stays inside the reachable
        field, else the shorter one; the stage point itself once within 40 deg of it.
        """
        rel = pose[:2] - b
        phi = math.atan2(rel[1], rel[0])
        goal = math.atan2(stage[1] - b[1], stage[0] - b[0])
        gap = (goal - phi + math.pi) % (2 * math.pi) - math.pi
        if self._orbit == 0.0:
            best = None
            for sense in (1.0, -1.0):
                sweep = gap if gap * sense > 0 else gap + sense * 2 * math.pi
                angles = phi + np.linspace(0.0, sweep, 13)
                pts = b[None, :] + self.orbit_radius * np.column_stack(
                    [np.cos(angles), np.sin(angles)]
                )
                out = float(np.max(np.abs(pts))) - lim
                key = (out > 0.0, abs(sweep))
                if best is None or key < best[0]:
                    best = (key, sense)
            self._orbit = best[1]
        ahead = gap * self._orbit
        if ahead < 0.0:
            ahead += 2 * math.pi
        if ahead < 0.7 or ahead > 2 * math.pi - 0.3:
            return stage, True
        a = phi + self._orbit * 0.7
        target = b + self.orbit_radius * np.array([math.cos(a), math.sin(a)])
        return np.clip(target, -lim, lim), False

    def done(self, obs: Observation) -> bool:
        """At the platform, or timed out."""
        return self.arrived or self.steps >= STEP_TIMEOUT


# ------------------------------------------------------------------ the imitator's skills
class PlatformApproach(ApproachGoal):
    """The imitator's approach goal: the handcrafted one without a held ball.

    The same stages as :class:`~sporadic.skills.ApproachGoal` (stage at a face of the
    platform, align, creep in), with open paddles and the lift down, and no held-ball
    check (the imitator cannot lift). With the lift down its paddles meet the platform's
    side, so it ends at the platform's edge: when the drive stalls there for 0.3 s (or would
    release). Its error is the same approach-goal error (whose held-ball term is then
    always on: a constant).
    """

    name = "approach_goal"

    def act(self, obs: Observation, actuators: np.ndarray) -> np.ndarray:  # noqa: D102
        cmd = super().act(dataclasses.replace(obs, h_b=max(obs.h_b, LIFT_TARGET)), actuators)
        if self._phase not in ("stage", "align", "drive") or (
            self._phase == "drive" and self._stall >= 3
        ):
            self.succeeded = True
        cmd[2], cmd[3] = 1.0, 0.0
        return cmd

    def done(self, obs: Observation) -> bool:
        """At the platform's edge (``succeeded``) or timed out."""
        return self.succeeded or self.failed or self.steps >= 900


CARRY_LIFT = LIFT_TRAVEL - 0.02
"""Lift set point (m) of :class:`HoldingApproach` while it carries a ball."""


class HoldingApproach(PlatformApproach):
    """The imitator's approach goal: carry a held ball onto the platform, else go to its edge.

    At :meth:`start`, with a ball held up (``h_b`` at least half the platform's height) it
    runs as the demonstrator's :class:`~sporadic.skills.ApproachGoal` (stage, align, creep
    in, release over the platform, back off, lower), with the lift at the top of its travel
    (:data:`CARRY_LIFT`) instead of the demonstrator's set point: the imitator does not know
    that set point, and its own lift may have gripped the ball lower in the paddles, so it
    carries as high as it can to clear the platform's rim. Otherwise it runs as the paper
    experiment's :class:`PlatformApproach` (the same approach
    with the gripper at rest, ending at the platform's edge). Same name and error function
    (approach goal) in both cases.
    """

    name = "approach_goal"

    def start(self, obs: Observation | None) -> None:
        """Choose the mode from the gripper's load, then start."""
        super().start(obs)
        self.holding = obs is not None and obs.h_b >= 0.5 * self.platform_height

    def act(self, obs: Observation, actuators: np.ndarray) -> np.ndarray:
        """Command (4,) of the current phase."""
        if self.holding:
            cmd = ApproachGoal.act(self, obs, actuators)
            if cmd[3] == LIFT_COMMAND:
                cmd[3] = CARRY_LIFT
            return cmd
        return super().act(obs, actuators)

    def done(self, obs: Observation) -> bool:
        """Released and backed off, the ball lost, at the edge (empty), or timed out."""
        if self.holding:
            return ApproachGoal.done(self, obs)
        return super().done(obs)


class TurnHeld:
    """Turn in place with the ball held up, away from the platform (the second unknown skill).

    Turns at ``rate`` rad/s in the direction that increases ``|theta_z|`` (the platform's
    bearing) by ``angle`` rad, paddles closed and the lift at
    :data:`~sporadic.skills.handcrafted.LIFT_COMMAND`. Its error is the bearing still to
    turn.
    """

    name = "turn_held"

    def __init__(self, angle: float = 1.5, rate: float = 1.0, speed: float = 0.0) -> None:
        if not (0 < angle < math.pi and rate > 0):
            raise ValueError(f"angle must be in (0, pi) and rate > 0; got {angle}, {rate}")
        self.angle = angle
        self.rate = rate
        self.speed = speed
        self.start(None)

    def start(self, obs: Observation | None) -> None:
        """Fix the direction and the target bearing."""
        self.steps = 0
        self.succeeded = False
        theta = 0.0 if obs is None else float(obs.theta_z)
        self.direction = -1.0 if theta >= 0 else 1.0
        self.target = theta - self.direction * self.angle
        self.n_steps = int(round(self.angle / self.rate / CONTROL_DT))

    def error(self, obs: Observation) -> float:
        """Bearing (rad) still to turn."""
        return abs(math.remainder(float(obs.theta_z) - self.target, 2 * math.pi))

    def act(self, obs: Observation, actuators: np.ndarray) -> np.ndarray:
        """Turn on the spot, holding the ball up."""
        self.steps += 1
        return np.array([self.speed, self.direction * self.rate, 0.0, LIFT_COMMAND])

    def done(self, obs: Observation) -> bool:
        """After the planned number of steps (``succeeded``)."""
        if self.steps >= self.n_steps:
            self.succeeded = True
        return self.succeeded
