"""The MuJoCo world: physics plus named geometric queries (the DMC "physics helper" style).

Control runs at :data:`CONTROL_DT` = 0.1 s (10 Hz); physics at the model's time step
(0.002 s), an integer multiple checked at construction. A command is the skill layer's
input I, one row per robot in :data:`ACTUATOR_NAMES` order:

=====  ========  ======  ===========================================================
index  name      unit    meaning
=====  ========  ======  ===========================================================
0      v         m/s     translation velocity, [-1.2, 1.2]
1      omega     rad/s   rotation velocity (counter-clockwise), [-5.24, 5.24]
2      paddle    --      paddle opening in [0, 1], 1 = open, 0 = closed
3      lift      m       lift height in [0, 0.5] (0 = paddles at ball height)
=====  ========  ======  ===========================================================

(v, omega) go through differential-drive inverse kinematics to the two wheel velocity
servos, ``w_l = (v - omega L / 2) / R``, ``w_r = (v + omega L / 2) / R`` (L track, R wheel
radius); if a wheel would exceed its top speed both are scaled down together (the turn
radius is kept). Wheel set-points then ramp towards their targets at the acceleration
limit :data:`~sporadic.world._mjcf.ACCEL_MAX`, five times per control step. Commands out
of range are clipped and reported in :class:`StepReport`; NaN, inf or a wrong shape raise
``ValueError``.

MuJoCo resets a diverging simulation silently; :meth:`World.step` checks ``data.warning``
after every control step and raises :class:`SimulationDiverged`. A robot whose roll or
pitch exceeds :data:`TIP_ANGLE` is reported in ``StepReport.tipped`` at every step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import mujoco
import numpy as np

from sporadic.rng import check_random_state
from sporadic.world import _mjcf
from sporadic.world._mjcf import (
    BALL_RADIUS,
    GRIP_X,
    LIFT_TRAVEL,
    OMEGA_MAX,
    PADDLE_LENGTH,
    PADDLE_OPEN_HALF_GAP,
    PADDLE_TRAVEL,
    TRACK,
    V_MAX,
    WHEEL_RADIUS,
    WHEEL_SPEED_MAX,
    build_mjcf,
)
from sporadic.world.arena import Arena
from sporadic.world.drives import EnergyDrive, TaskDrive, WellBeing
from sporadic.world.observer import ObserverConfig
from sporadic.world.perception import (
    Observation,
    PinholeCamera,
    _observe,
    ray_visibility,
)
from sporadic.world.sight import sight_matrix

ACTUATOR_NAMES = ("v", "omega", "paddle", "lift")
"""The skill layer's input I, in command-column order."""

CONTROL_DT = 0.1
"""Control step (s): 10 Hz."""

ACTUATOR_LOW = np.array([-V_MAX, -OMEGA_MAX, 0.0, 0.0])
"""Lower command limits, :data:`ACTUATOR_NAMES` order."""
ACTUATOR_HIGH = np.array([V_MAX, OMEGA_MAX, 1.0, LIFT_TRAVEL])
"""Upper command limits, :data:`ACTUATOR_NAMES` order."""

TIP_ANGLE = math.radians(45.0)
"""Roll or pitch (tilt of the body's z axis) above which a robot counts as tipped."""

ROBOT_CLEARANCE = 1.0
"""Minimum distance (m) between random robot starts."""
BALL_CLEARANCE = 0.7
"""Minimum distance (m) between a random ball start and any robot start."""
WALL_MARGIN = (0.5, 0.3)
"""Minimum distance (m) of random robot / ball starts from the walls."""
PLATFORM_MARGIN = (0.7, 0.35)
"""Minimum distance (m) of random robot / ball starts from the platform's edge."""
ROBOT_PLATFORM_GAP = 0.15
"""Least distance (m) of a placed robot's centre from the platform's footprint."""
PLACE_TOL = 0.005
"""Tolerance (m) of the placement checks (a ball resting on the floor or the platform)."""
ON_PLATFORM_TOL = 0.03
"""Height tolerance (m) around the resting height for :meth:`World.ball_on_platform`."""

_HALF_TRACK = 0.5 * TRACK
_DEFAULT_SIGHT = ObserverConfig()
# paddle travel (m) in which the paddles hold a ball: from just short of touching it to
# just short of fully closed (closed on nothing)
_PADDLE_GRIP_MIN = PADDLE_OPEN_HALF_GAP - BALL_RADIUS - 0.012
_PADDLE_GRIP_MAX = PADDLE_TRAVEL - 0.004
_FLIP_Z = np.array([1.0, 1.0, -1.0])
"""Camera frame (x right, y up, z backwards) to (right, up, depth)."""

_WARNING_NAMES = tuple(mujoco.mjtWarning(k).name for k in range(int(mujoco.mjtWarning.mjNWARNING)))


class SimulationDiverged(RuntimeError):
    """MuJoCo raised a warning (bad qacc, contact buffer full, ...): the state is invalid."""


_ARENA_FIELDS = tuple(f.name for f in fields(Arena))
"""The fields of :class:`WorldConfig` that are its :class:`Arena` (same names)."""


@dataclass(frozen=True)
class WorldConfig:
    """Configuration of a :class:`World`. No seed: seeds go to :meth:`World.reset`."""

    n_robots: int = 1
    """Number of robots (bodies ``robot{i}``)."""
    n_balls: int = 1
    """Number of FIFA size-5 balls (bodies ``ball{j}``)."""
    field_size: float = _mjcf.FIELD_SIZE
    """Side of the square walled field (m); 10 m gives the paper's 100 m^2."""
    platform_center: tuple[float, float] = _mjcf.PLATFORM_CENTER
    """Centre (x, y) of the platform, the target zone (m)."""
    platform_size: float = _mjcf.PLATFORM_SIZE
    """Side of the square platform (m)."""
    platform_height: float = _mjcf.PLATFORM_HEIGHT
    """Height of the platform's top (m); must be below the lift travel minus a margin."""
    charger_center: tuple[float, float] = _mjcf.CHARGER_CENTER
    """Centre (x, y) of the charging spot (m)."""
    charger_radius: float = _mjcf.CHARGER_RADIUS
    """Radius of the charging spot (m); a robot whose axle centre is inside charges."""
    initial_battery: float = 1.0
    """Battery level of every robot at reset, in [0, 1]."""
    timestep: float = _mjcf.TIMESTEP
    """Physics time step (s)."""
    control_dt: float = CONTROL_DT
    """Control step (s); must be an integer multiple of ``timestep``."""
    paddles_hit_robots: bool = True
    """Whether the gripper (paddles and pusher plate) collides with other robots (False: with
    balls, platform, walls and floor only; the society's crowd hooked open paddles, and then
    plates face to face, into each other)."""

    def __post_init__(self):
        for name in ("field_size", "platform_center", "platform_size", "platform_height",
                     "charger_center", "charger_radius", "initial_battery", "timestep",
                     "control_dt"):
            value = getattr(self, name)
            if not np.all(np.isfinite(np.asarray(value, dtype=float))):
                raise ValueError(f"{name} must be finite, got {value!r}")
        if not isinstance(self.n_robots, int | np.integer) or self.n_robots < 1:
            raise ValueError(f"n_robots must be an int >= 1, got {self.n_robots!r}")
        if not isinstance(self.paddles_hit_robots, bool | np.bool_):
            raise ValueError(f"paddles_hit_robots must be a bool, got {self.paddles_hit_robots!r}")
        if not isinstance(self.n_balls, int | np.integer) or self.n_balls < 0:
            raise ValueError(f"n_balls must be an int >= 0, got {self.n_balls!r}")
        if self.field_size < 4.0:
            raise ValueError(f"field_size must be >= 4 m, got {self.field_size}")
        if not 0.05 <= self.platform_height <= LIFT_TRAVEL - 0.1:
            raise ValueError(
                f"platform_height must be in [0.05, {LIFT_TRAVEL - 0.1}] m so the lift can clear"
                f" it, got {self.platform_height}"
            )
        if not 0.0 <= self.initial_battery <= 1.0:
            raise ValueError(f"initial_battery must be in [0, 1], got {self.initial_battery}")
        n = self.control_dt / self.timestep
        if self.timestep <= 0 or round(n) < 1 or abs(n - round(n)) > 1e-9:
            raise ValueError(
                f"control_dt={self.control_dt} s must be an integer multiple of timestep="
                f"{self.timestep} s (ratio {n:.6g}); choose e.g. control_dt="
                f"{max(1, round(n)) * self.timestep:g}"
            )

    @property
    def n_substeps(self) -> int:
        """Physics steps per control step."""
        return int(round(self.control_dt / self.timestep))

    @property
    def arena(self) -> Arena:
        """The field, platform and charger of this world, with their named queries."""
        return Arena(**{name: getattr(self, name) for name in _ARENA_FIELDS})

    @classmethod
    def in_arena(cls, arena: Arena | None, **kwargs) -> WorldConfig:
        """A config with the geometry of ``arena`` (None: the default) and ``kwargs``.

        Examples
        --------
        >>> WorldConfig.in_arena(Arena(platform_center=(-2.0, 1.0)), n_robots=2).platform_center
        (-2.0, 1.0)
        """
        a = arena if arena is not None else Arena()
        if not isinstance(a, Arena):
            raise TypeError(f"arena must be an Arena or None, got {type(a).__name__}")
        return cls(**{name: getattr(a, name) for name in _ARENA_FIELDS}, **kwargs)


@dataclass(frozen=True)
class StepReport:
    """What happened during one control step.

    Attributes
    ----------
    time : float
        Simulated time (s) at the end of the step.
    clipped : ndarray of shape (n_robots, 4) of bool
        Which commands were out of range and clipped (wheel saturation marks v and omega).
    tipped : ndarray of shape (n_robots,) of bool
        Robots whose roll or pitch exceeds :data:`TIP_ANGLE`.
    deliveries : tuple of (ball, robot) pairs
        Balls that came to rest on the platform in this step and the robot credited (the
        last one that held the ball; -1 if none did).
    battery_empty : ndarray of shape (n_robots,) of bool
        Robots with a flat battery (their wheels got no power this step).
    """

    time: float
    clipped: np.ndarray
    tipped: np.ndarray
    deliveries: tuple[tuple[int, int], ...] = ()
    battery_empty: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))

    @property
    def any_clipped(self) -> bool:
        """Whether any command was clipped."""
        return bool(self.clipped.any())

    @property
    def any_tipped(self) -> bool:
        """Whether any robot is tipped."""
        return bool(self.tipped.any())


class World:
    """Walled field, platform, charger, balls and Pioneer-like robots in MuJoCo.

    Parameters
    ----------
    config : WorldConfig or None
        Default ``WorldConfig()``: one robot, one ball.

    Attributes
    ----------
    model : mujoco.MjModel
    data : mujoco.MjData
    camera : PinholeCamera
        The analytic camera shared by every robot.
    arena : Arena
        The field, platform and charger (``config.arena``) and their geometric queries.

    Notes
    -----
    The world is reset with ``seed=0`` at construction; call :meth:`reset` to choose.

    Examples
    --------
    >>> w = World()
    >>> w.reset(seed=1, robot_poses=[[0.0, 0.0, 0.0]], ball_positions=[[1.5, 0.0]])
    >>> report = w.step(np.array([[0.3, 0.0, 1.0, 0.0]]))
    >>> round(w.time, 3), report.any_clipped, w.perceive(0).ball_in_view
    (0.1, False, True)
    """

    def __init__(self, config: WorldConfig | None = None):
        if config is None:
            config = WorldConfig()
        if not isinstance(config, WorldConfig):
            raise TypeError(f"config must be a WorldConfig, got {type(config).__name__}")
        self.config = config
        self.xml = build_mjcf(
            config.n_robots,
            config.n_balls,
            field_size=config.field_size,
            platform_center=config.platform_center,
            platform_size=config.platform_size,
            platform_height=config.platform_height,
            charger_center=config.charger_center,
            charger_radius=config.charger_radius,
            timestep=config.timestep,
            paddles_hit_robots=config.paddles_hit_robots,
        )
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        # live views into MjData (fetching an attribute builds a new array object each time)
        self._warning_number = self.data.warning.number
        self.camera = PinholeCamera()
        self.n_robots = config.n_robots
        self.n_balls = config.n_balls
        self.n_substeps = config.n_substeps
        self.n_chunks = max(k for k in range(1, 6) if self.n_substeps % k == 0)
        self._chunk = self.n_substeps // self.n_chunks
        self._dmax = _mjcf.ACCEL_MAX / WHEEL_RADIUS * self._chunk * self.model.opt.timestep
        self.arena = config.arena
        self._platform_xy = np.asarray(config.platform_center, dtype=float)
        self._charger_xy = np.asarray(config.charger_center, dtype=float)
        self._platform_floats = (float(self._platform_xy[0]), float(self._platform_xy[1]))
        self._charger_floats = (float(self._charger_xy[0]), float(self._charger_xy[1]))
        self._tan_half = (self.camera.tan_half_x, self.camera.tan_half_y)
        self._index()
        self.task_drives = [TaskDrive() for _ in range(self.n_robots)]
        self.energy_drives = [
            EnergyDrive(initial=config.initial_battery) for _ in range(self.n_robots)
        ]
        self.reset(seed=0)

    # ------------------------------------------------------------------ indices
    def _index(self) -> None:
        m = self.model

        def jid(name: str) -> int:
            return m.joint(name).id

        def aid(name: str) -> int:
            return m.actuator(name).id

        n = self.n_robots
        self._robot_body = np.array([m.body(f"robot{i}").id for i in range(n)])
        self._robot_qpos = np.array([m.jnt_qposadr[jid(f"robot{i}_root")] for i in range(n)])
        self._robot_qvel = np.array([m.jnt_dofadr[jid(f"robot{i}_root")] for i in range(n)])
        self._wheel_qvel = np.array(
            [[m.jnt_dofadr[jid(f"robot{i}_wheel_{s}_joint")] for s in "lr"] for i in range(n)]
        )
        self._paddle_qpos = np.array(
            [m.jnt_qposadr[jid(f"robot{i}_paddle_l_joint")] for i in range(n)]
        )
        self._paddle_r_qpos = np.array(
            [m.jnt_qposadr[jid(f"robot{i}_paddle_r_joint")] for i in range(n)]
        )
        self._lift_qpos = np.array([m.jnt_qposadr[jid(f"robot{i}_lift_joint")] for i in range(n)])
        self._act_wheels = np.array(
            [[aid(f"robot{i}_wheel_{s}") for s in "lr"] for i in range(n)]
        ).ravel()
        self._act_paddle = np.array([aid(f"robot{i}_paddle") for i in range(n)])
        self._act_lift = np.array([aid(f"robot{i}_lift") for i in range(n)])
        self._wheel_ctrl = self._act_wheels.tolist()
        self._cam = np.array([m.camera(f"robot{i}_cam").id for i in range(n)])
        nb = self.n_balls
        self._ball_body = np.array([m.body(f"ball{j}").id for j in range(nb)], dtype=int)
        self._ball_geom = np.array([m.geom(f"ball{j}_geom").id for j in range(nb)], dtype=int)
        self._ball_qpos = np.array(
            [m.jnt_qposadr[jid(f"ball{j}_root")] for j in range(nb)], dtype=int
        )
        self._ball_qvel = np.array(
            [m.jnt_dofadr[jid(f"ball{j}_root")] for j in range(nb)], dtype=int
        )
        self._ball_rows = (self._ball_qpos[:, None] + np.arange(3)[None, :]).ravel()
        self._robot_xy_rows = (self._robot_qpos[:, None] + np.arange(2)[None, :]).ravel()
        self._gripper_rows = np.column_stack([self._paddle_qpos, self._lift_qpos]).ravel()

    # ------------------------------------------------------------------ reset
    def reset(
        self,
        seed: int | np.random.Generator | None = None,
        *,
        robot_poses: np.ndarray | None = None,
        ball_positions: np.ndarray | None = None,
    ) -> None:
        """Reset physics, drives and starts.

        Parameters
        ----------
        seed : int, numpy Generator or None
            Randomness for the starts that are not given: robots and balls are placed
            uniformly, apart from each other, the walls and the platform.
        robot_poses : array-like of shape (n_robots, 3) or None
            (x, y, yaw) per robot; None draws them.
        ball_positions : array-like of shape (n_balls, 2) or (n_balls, 3) or None
            Ball centres; with 2 columns the ball rests on the floor. None draws them.
        """
        rng = check_random_state(seed)
        poses = self._check_poses(robot_poses) if robot_poses is not None else None
        balls = self._check_balls(ball_positions) if ball_positions is not None else None
        if poses is None:
            poses = self._sample_robots(rng)
        if balls is None:
            balls = self._sample_balls(rng, poses)
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        for i, (x, y, yaw) in enumerate(poses):
            a = self._robot_qpos[i]
            d.qpos[a : a + 3] = (x, y, 0.0)
            d.qpos[a + 3 : a + 7] = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
        for j, p in enumerate(balls):
            a = self._ball_qpos[j]
            d.qpos[a : a + 3] = p
            d.qpos[a + 3 : a + 7] = (1.0, 0.0, 0.0, 0.0)
        d.ctrl[:] = 0.0
        self._wheel_sp = [0.0] * (2 * self.n_robots)
        mujoco.mj_forward(m, d)
        self._warnings0 = np.array(d.warning.number, copy=True)
        for t in self.task_drives:
            t.reset()
        for e in self.energy_drives:
            e.reset()
        self._last_holder = np.full(self.n_balls, -1, dtype=int)
        self._delivered = self.balls_on_platform()
        self._gripper_q = self._gripper_travel_state()
        self.last_commands = np.zeros((self.n_robots, 4))
        self.last_commands[:, 2] = 1.0

    def _check_poses(self, poses) -> np.ndarray:
        p = np.asarray(poses, dtype=float)
        if p.shape != (self.n_robots, 3) or not np.all(np.isfinite(p)):
            raise ValueError(
                f"robot_poses must be a finite array of shape ({self.n_robots}, 3) of"
                f" (x, y, yaw); got shape {p.shape}"
            )
        half = 0.5 * self.config.field_size
        if np.any(np.abs(p[:, :2]) > half - 0.25):
            raise ValueError(f"robot_poses must lie inside the field (|x|, |y| < {half - 0.25} m)")
        for i, xy in enumerate(p[:, :2]):
            if self.arena.platform_gap(xy) < ROBOT_PLATFORM_GAP:
                raise ValueError(
                    f"robot_poses[{i}] = ({xy[0]:g}, {xy[1]:g}) is on or in the platform (its "
                    f"centre must be >= {ROBOT_PLATFORM_GAP} m from the platform's footprint)"
                )
        return p

    def _check_balls(self, balls) -> np.ndarray:
        b = np.asarray(balls, dtype=float)
        if b.ndim != 2 or b.shape[0] != self.n_balls or b.shape[1] not in (2, 3):
            raise ValueError(
                f"ball_positions must have shape ({self.n_balls}, 2) or ({self.n_balls}, 3);"
                f" got {b.shape}"
            )
        if not np.all(np.isfinite(b)):
            raise ValueError("ball_positions must be finite")
        if b.shape[1] == 2:
            b = np.column_stack([b, np.full(self.n_balls, BALL_RADIUS)])
        half = 0.5 * self.config.field_size - BALL_RADIUS
        top = self.config.platform_height + BALL_RADIUS
        for j, (x, y, z) in enumerate(b):
            where = f"ball_positions[{j}] = ({x:g}, {y:g}, {z:g})"
            if abs(x) > half or abs(y) > half:
                raise ValueError(f"{where} is outside the field (|x|, |y| <= {half:g} m)")
            if z < BALL_RADIUS - PLACE_TOL:
                raise ValueError(f"{where} is below the floor (z >= {BALL_RADIUS} m, its radius)")
            if self.arena.platform_gap((x, y)) < BALL_RADIUS - PLACE_TOL and z < top - PLACE_TOL:
                raise ValueError(
                    f"{where} is inside the platform (over it z >= {top:g} m, the platform's "
                    "height plus the ball's radius)"
                )
        return b

    def _sample_robots(self, rng: np.random.Generator) -> np.ndarray:
        half = 0.5 * self.config.field_size - WALL_MARGIN[0]
        out: list[np.ndarray] = []
        for _ in range(100000):
            xy = rng.uniform(-half, half, size=2)
            yaw = rng.uniform(-math.pi, math.pi)
            if self.arena.platform_gap(xy) < PLATFORM_MARGIN[0]:
                continue
            if any(np.hypot(*(xy - o[:2])) < ROBOT_CLEARANCE for o in out):
                continue
            out.append(np.array([xy[0], xy[1], yaw]))
            if len(out) == self.n_robots:
                return np.array(out)
        raise ValueError(f"could not place {self.n_robots} robots apart; use a larger field")

    def _sample_balls(self, rng: np.random.Generator, poses: np.ndarray) -> np.ndarray:
        half = 0.5 * self.config.field_size - WALL_MARGIN[1]
        out: list[np.ndarray] = []
        if self.n_balls == 0:
            return np.zeros((0, 3))
        for _ in range(100000):
            xy = rng.uniform(-half, half, size=2)
            if self.arena.platform_gap(xy) < PLATFORM_MARGIN[1]:
                continue
            if np.any(np.hypot(*(poses[:, :2] - xy).T) < BALL_CLEARANCE):
                continue
            if any(np.hypot(*(xy - o[:2])) < 3 * BALL_RADIUS for o in out):
                continue
            out.append(np.array([xy[0], xy[1], BALL_RADIUS]))
            if len(out) == self.n_balls:
                return np.array(out)
        raise ValueError(f"could not place {self.n_balls} balls apart; use a larger field")

    # ------------------------------------------------------------------ stepping
    @property
    def time(self) -> float:
        """Simulated time (s)."""
        return float(self.data.time)

    def check_commands(self, commands) -> np.ndarray:
        """Validate commands: array of shape (n_robots, 4), finite. Returns a float copy."""
        c = np.array(commands, dtype=float, copy=True)
        if c.shape == (4,) and self.n_robots == 1:
            c = c[None, :]
        if c.shape != (self.n_robots, 4):
            raise ValueError(
                f"commands must have shape ({self.n_robots}, 4) in ACTUATOR_NAMES order"
                f" {ACTUATOR_NAMES}; got shape {c.shape}"
            )
        # one reduction for the common case; the sum of finite values can still overflow, so
        # only the element-wise test decides
        if not math.isfinite(c.sum()):
            bad = ~np.isfinite(c)
            if bad.any():
                i, k = np.argwhere(bad)[0]
                raise ValueError(
                    f"commands must be finite; commands[{i}, {k}] ({ACTUATOR_NAMES[k]}) is"
                    f" {c[i, k]}"
                )
        return c

    def step(self, commands: np.ndarray) -> StepReport:
        """Hold ``commands`` for one control step.

        Parameters
        ----------
        commands : array-like of shape (n_robots, 4)
            (v m/s, omega rad/s, paddle in [0, 1] with 1 = open, lift height m) per robot.

        Returns
        -------
        StepReport

        Raises
        ------
        ValueError
            Wrong shape, NaN or inf in ``commands``.
        SimulationDiverged
            MuJoCo raised a warning during the step.
        """
        raw = self.check_commands(commands)
        # minimum(maximum()) is np.clip for finite values, without np.clip's per-call cost
        cmd = np.minimum(np.maximum(raw, ACTUATOR_LOW), ACTUATOR_HIGH)
        clipped = cmd != raw
        v, w = cmd[:, 0], cmd[:, 1]
        target = np.empty((self.n_robots, 2))
        target[:, 0] = v - w * _HALF_TRACK
        target[:, 1] = v + w * _HALF_TRACK
        target /= WHEEL_RADIUS
        peak = np.abs(target).max(axis=1)
        sat = peak > WHEEL_SPEED_MAX
        if sat.any():
            target[sat] *= (WHEEL_SPEED_MAX / peak[sat])[:, None]
            cmd[sat, 0] *= WHEEL_SPEED_MAX / peak[sat]
            cmd[sat, 1] *= WHEEL_SPEED_MAX / peak[sat]
            clipped[sat, 0] |= v[sat] != 0.0
            clipped[sat, 1] |= w[sat] != 0.0
        empty = np.array([e.battery <= 0.0 for e in self.energy_drives])
        if empty.any():
            target[empty] = 0.0
        self.last_commands = cmd
        m, d = self.model, self.data
        ctrl = d.ctrl
        ctrl[self._act_paddle] = (1.0 - cmd[:, 2]) * PADDLE_TRAVEL
        ctrl[self._act_lift] = cmd[:, 3]
        dmax = self._dmax
        t0 = d.time
        # the wheel set-point ramps in plain floats (a few numbers: numpy's per-call cost
        # would dominate), sp += clip(target - sp, -dmax, dmax), the same operations
        sp = self._wheel_sp
        tgt = target.ravel().tolist()
        wheels = self._wheel_ctrl
        for _ in range(self.n_chunks):
            for k, a in enumerate(wheels):
                dv = tgt[k] - sp[k]
                if dv > dmax:
                    dv = dmax
                elif dv < -dmax:
                    dv = -dmax
                sp[k] += dv
                ctrl[a] = sp[k]
            mujoco.mj_step(m, d, nstep=self._chunk)
        self._check_warnings(t0)
        mujoco.mj_kinematics(m, d)
        mujoco.mj_camlight(m, d)
        tipped = self._tipped()
        deliveries = self._update_drives()
        return StepReport(
            time=float(d.time),
            clipped=clipped,
            tipped=tipped,
            deliveries=deliveries,
            battery_empty=empty,
        )

    def _check_warnings(self, t0: float) -> None:
        now = self._warning_number
        if self.data.time < t0 or (now != self._warnings0).any():
            new = [
                f"{_WARNING_NAMES[k]} x{now[k] - self._warnings0[k]}"
                for k in range(len(now))
                if now[k] != self._warnings0[k]
            ]
            self._warnings0 = np.array(now, copy=True)
            raise SimulationDiverged(
                f"MuJoCo warnings during the control step ending at t={self.data.time:.3f} s: "
                f"{', '.join(new) or 'simulation was reset'}; the state is invalid, reset the world"
            )

    def _tipped(self) -> np.ndarray:
        zz = self.data.xmat[self._robot_body, 8]
        return zz < math.cos(TIP_ANGLE)

    def _gripper_travel_state(self) -> list[list[float]]:
        return self.data.qpos[self._gripper_rows].reshape(self.n_robots, 2).tolist()

    def _update_drives(self) -> tuple[tuple[int, int], ...]:
        dt = self.config.control_dt
        holders = self._holders()
        for j, holder in enumerate(holders):
            if holder is not None:
                self._last_holder[j] = holder
        deliveries = []
        credit = np.zeros(self.n_robots, dtype=int)
        on_platform = self._balls_on_platform()
        for j in range(self.n_balls):
            on = on_platform[j] and holders[j] is None
            if on and not self._delivered[j]:
                r = int(self._last_holder[j])
                deliveries.append((j, r))
                if r >= 0:
                    credit[r] += 1
            self._delivered[j] = on
        # plain floats for these few numbers, the same operations as the array forms
        # (|dpaddle| + |dlift|, the mean of |l| and |r|)
        g = self._gripper_travel_state()
        travel = [
            abs(p - p0) + abs(h - h0) for (p, h), (p0, h0) in zip(g, self._gripper_q, strict=True)
        ]
        self._gripper_q = g
        wheels = self.data.qvel[self._wheel_qvel].tolist()
        wheel_speed = [(abs(wl) + abs(wr)) / 2.0 * WHEEL_RADIUS for wl, wr in wheels]
        cx, cy = self._charger_floats
        reach = self.config.charger_radius
        xy = self.data.qpos[self._robot_xy_rows].tolist()
        on_charger = [
            float(np.hypot(xy[2 * i] - cx, xy[2 * i + 1] - cy)) <= reach
            for i in range(self.n_robots)
        ]
        credit_list = credit.tolist()
        for i in range(self.n_robots):
            self.task_drives[i].update(dt, credit_list[i])
            self.energy_drives[i].update(
                dt,
                wheel_speed=wheel_speed[i],
                gripper_travel=travel[i],
                on_charger=on_charger[i],
            )
        return tuple(deliveries)

    # ------------------------------------------------------------------ queries
    def _check_robot(self, i: int) -> int:
        if not isinstance(i, int | np.integer) or not 0 <= i < self.n_robots:
            raise ValueError(f"robot index must be an int in [0, {self.n_robots}), got {i!r}")
        return int(i)

    def _check_ball(self, j: int) -> int:
        if not isinstance(j, int | np.integer) or not 0 <= j < self.n_balls:
            raise ValueError(f"ball index must be an int in [0, {self.n_balls}), got {j!r}")
        return int(j)

    def robot_pose(self, i: int) -> np.ndarray:
        """(x, y, yaw) of robot ``i``, shape (3,); yaw in (-pi, pi]."""
        return np.array(self._pose_floats(self._check_robot(i)))

    def _pose_floats(self, i: int) -> tuple[float, float, float]:
        a = self._robot_qpos[i]
        px, py, _, w, x, y, z = self.data.qpos[a : a + 7].tolist()
        return px, py, math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))

    def robot_poses(self) -> np.ndarray:
        """(x, y, yaw) of every robot, shape (n_robots, 3)."""
        return np.array([self.robot_pose(i) for i in range(self.n_robots)])

    def ball_position(self, j: int) -> np.ndarray:
        """Centre of ball ``j``, shape (3,)."""
        a = self._ball_qpos[self._check_ball(j)]
        return self.data.qpos[a : a + 3].copy()

    def ball_positions(self) -> np.ndarray:
        """Centres of every ball, shape (n_balls, 3)."""
        return self.data.qpos[self._ball_rows].reshape(self.n_balls, 3)

    def actuator_values(self, i: int) -> np.ndarray:
        """Measured I of robot ``i``: (v m/s, omega rad/s, paddle opening, lift m), shape (4,).

        v and omega come from the wheel encoders (joint velocities), like odometry.
        """
        i = self._check_robot(i)
        wl, wr = self.data.qvel[self._wheel_qvel[i]]
        q = self.data.qpos
        return np.array(
            [
                0.5 * WHEEL_RADIUS * (wl + wr),
                WHEEL_RADIUS * (wr - wl) / TRACK,
                1.0 - q[self._paddle_qpos[i]] / PADDLE_TRAVEL,
                q[self._lift_qpos[i]],
            ]
        )

    def _ball_in_robot_frame(self, i: int, j: int) -> np.ndarray:
        rb = self._robot_body[i]
        rel = self.ball_position(j) - self.data.xpos[rb]
        return self.data.xmat[rb].reshape(3, 3).T @ rel

    def _holder(self, j: int) -> int | None:
        for i in range(self.n_robots):
            if self._grips(i, j):
                return i
        return None

    def _holders(self) -> list[int | None]:
        """:meth:`_holder` of every ball; only robots with closed paddles are looked at."""
        paddle = self.data.qpos[self._paddle_qpos].tolist()
        closing = [i for i, p in enumerate(paddle) if _PADDLE_GRIP_MIN <= p <= _PADDLE_GRIP_MAX]
        out: list[int | None] = [None] * self.n_balls
        if closing:
            for j in range(self.n_balls):
                for i in closing:
                    if self._ball_between_paddles(i, j):
                        out[j] = i
                        break
        return out

    def _grips(self, i: int, j: int) -> bool:
        paddle = self.data.qpos[self._paddle_qpos[i]]
        if not (_PADDLE_GRIP_MIN <= paddle <= _PADDLE_GRIP_MAX):
            return False
        return self._ball_between_paddles(i, j)

    def _ball_between_paddles(self, i: int, j: int) -> bool:
        q = self.data.qpos
        a = self._ball_qpos[j]
        bx, by, bz = q[a : a + 3].tolist()
        rx, ry, rz = self.data.xpos[self._robot_body[i]].tolist()
        # a ball between the paddles is within 0.8 m of the robot's origin: skip the far ones
        if (bx - rx) ** 2 + (by - ry) ** 2 + (bz - rz) ** 2 > 1.0:
            return False
        x, y, z = self._ball_in_robot_frame(i, j)
        lift = q[self._lift_qpos[i]]
        return bool(
            GRIP_X + BALL_RADIUS - 0.04 <= x <= GRIP_X + PADDLE_LENGTH - 0.03
            and abs(y) <= 0.05
            and abs(z - BALL_RADIUS - lift) <= 0.06
        )

    def ball_in_gripper(self, i: int) -> int | None:
        """Index of the ball held between robot ``i``'s closed paddles, or None."""
        i = self._check_robot(i)
        for j in range(self.n_balls):
            if self._grips(i, j):
                return j
        return None

    def ball_on_platform(self, j: int) -> bool:
        """Whether ball ``j`` lies on the platform's top (inside the rim, at resting height)."""
        return bool(self._balls_on_platform()[self._check_ball(j)])

    def balls_on_platform(self) -> np.ndarray:
        """:meth:`ball_on_platform` of every ball, bool array (n_balls,)."""
        return np.array(self._balls_on_platform(), dtype=bool)

    def _balls_on_platform(self) -> list[bool]:
        h = 0.5 * self.config.platform_size
        cx, cy = self._platform_floats
        rest = self.config.platform_height + BALL_RADIUS
        return [
            abs(x - cx) <= h and abs(y - cy) <= h and abs(z - rest) <= ON_PLATFORM_TOL
            for x, y, z in self.ball_positions().tolist()
        ]

    def ball_resting_on_platform(self, j: int, speed: float = 0.05) -> bool:
        """:meth:`ball_on_platform`, not gripped, and moving slower than ``speed`` m/s."""
        j = self._check_ball(j)
        a = self._ball_qvel[j]
        slow = float(np.linalg.norm(self.data.qvel[a : a + 3])) < speed
        return self.ball_on_platform(j) and slow and self._holder(j) is None

    def is_tipped(self, i: int) -> bool:
        """Whether robot ``i``'s roll or pitch exceeds :data:`TIP_ANGLE`."""
        return bool(self._tipped()[self._check_robot(i)])

    def camera_pose(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """(pos (3,), mat (3, 3)) of ``robot{i}_cam``, MuJoCo convention."""
        c = self._cam[self._check_robot(i)]
        return self.data.cam_xpos[c].copy(), self.data.cam_xmat[c].reshape(3, 3).copy()

    @property
    def platform_center(self) -> np.ndarray:
        """(x, y) of the platform centre."""
        return self._platform_xy.copy()

    @property
    def charger_center(self) -> np.ndarray:
        """(x, y) of the charging spot."""
        return self._charger_xy.copy()

    # ------------------------------------------------------------------ perception, drives
    def perceive(self, i: int) -> Observation:
        """The analytic perception of robot ``i`` (see :mod:`sporadic.world.perception`)."""
        i = self._check_robot(i)
        d = self.data
        c = self._cam[i]
        cam_pos = d.cam_xpos[c]
        balls = d.qpos[self._ball_rows].reshape(self.n_balls, 3)
        visible = ray_visibility(
            self.model, d, int(self._robot_body[i]), self._ball_geom, balls, cam_pos
        )
        return _observe(
            self._pose_floats(i),
            balls,
            (balls - cam_pos) @ d.cam_xmat[c].reshape(3, 3) * _FLIP_Z,
            platform_xy=self._platform_floats,
            charger_xy=self._charger_floats,
            battery=self.energy_drives[i].battery,
            radius=BALL_RADIUS,
            tan_half=self._tan_half,
            visible=visible,
        )

    def sight_matrix(self, config: ObserverConfig | None = None) -> np.ndarray:
        """Which robots every robot sees, shape (n_robots, n_robots) of bool.

        ``out[i, j]``: robot ``j``'s centre of mass is in robot ``i``'s field of view, in
        range and not occluded (:mod:`sporadic.world.sight`); the diagonal is False.

        Parameters
        ----------
        config : ObserverConfig or None
            ``fov``, ``max_range`` and ``occlusion``; the defaults (60 deg, 8 m, rays) when
            None.

        Examples
        --------
        >>> w = World(WorldConfig(n_robots=3, n_balls=0))
        >>> w.reset(robot_poses=[[0, 0, 0], [2, 0, 0], [4, 0, 0]])
        >>> w.sight_matrix().astype(int).tolist()  # robot 1 hides robot 2 from robot 0
        [[0, 1, 0], [0, 0, 1], [0, 0, 0]]
        """
        return self._sight(config, None)

    def sees(self, i: int, config: ObserverConfig | None = None) -> np.ndarray:
        """Row ``i`` of :meth:`sight_matrix`: which robots robot ``i`` sees, shape (n_robots,)."""
        return self._sight(config, [self._check_robot(i)])[0]

    def _sight(self, config: ObserverConfig | None, observers) -> np.ndarray:
        cfg = config or _DEFAULT_SIGHT
        return sight_matrix(
            self.model,
            self.data,
            self._cam,
            self._robot_body,
            np.array([self._pose_floats(i)[2] for i in range(self.n_robots)]),
            fov=cfg.fov,
            max_range=cfg.max_range,
            occlusion=cfg.occlusion,
            observers=observers,
        )

    def wellbeing(self, i: int) -> WellBeing:
        """Well-being of robot ``i``: mean satisfaction and the per-drive vector."""
        i = self._check_robot(i)
        return WellBeing.from_drives(self.task_drives[i], self.energy_drives[i])
