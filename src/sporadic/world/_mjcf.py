"""MJCF of the arena, built from code.

The scene is the paper's Sec. 5 set-up: a walled 10 m x 10 m field (100 m^2), FIFA size-5
soccer balls, an elevated platform (the target zone) and Pioneer 3-DX-like robots with a
Pioneer-style two-degree gripper. A flat charging spot serves the energy drive.

Sources for the robot numbers: Adept MobileRobots, "Pioneer 3-DX" datasheet and operations
manual (body 455 mm long, 485 mm with bumpers, 381 mm wide, 217 mm high; about 9 kg;
195 mm wheels; 1.2 m/s top speed; 300 deg/s top rotation; caster behind the axle) and the
Pioneer 2-DOF gripper manual (two paddles and a lift, both driven slowly, about 2 cm/s;
lift travel about 10 cm). FIFA Laws of the Game, Law 2 (size-5 ball: circumference
68-70 cm, 410-450 g).

Deliberate departures from the real robot (all documented here and in the docs):

* The lift travels :data:`LIFT_TRAVEL` = 0.5 m, not about 10 cm, so that a gripped ball can
  be raised over a platform :data:`PLATFORM_HEIGHT` = 0.3 m high. The lift and paddles move
  at about 0.25 m/s (force-limited, damped servos), not 2 cm/s, so that a delivery fits in
  a 90 s episode.
* Wheels collide as spheres (cylinders scrub when turning); the caster and a hidden skid
  under the gripper are frictionless; a hidden ballast puts the centre of mass behind the
  axle, so the robot does not nose-dive on braking with a ball held out front.
* The platform has a 3 cm rim on top so that a released ball that bounces does not roll off;
  its sides are vertical, so a ball cannot be pushed up: it must be lifted over the edge.

Coordinates: the robot's body frame has its origin on the floor below the middle of the
wheel axle, x forward, y left, z up. All heights below are above the floor.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

# --------------------------------------------------------------------------- physics
TIMESTEP = 0.002
"""Physics time step (s). 5 ms lets a gripped ball creep and made a 10-robot world diverge."""

# --------------------------------------------------------------------------- robot body
CHASSIS_LENGTH = 0.485
"""Body length with bumpers (m), Pioneer 3-DX datasheet."""
CHASSIS_WIDTH = 0.381
"""Body width (m), Pioneer 3-DX datasheet (the top plate; the lower body sits between the
wheels)."""
CHASSIS_HEIGHT = 0.217
"""Body height (m), Pioneer 3-DX datasheet."""
CHASSIS_FRONT = 0.185
"""x of the front bumper in the robot frame (m): the axle sits ahead of the body's middle."""
CHASSIS_BACK = CHASSIS_FRONT - CHASSIS_LENGTH
"""x of the rear bumper (m)."""
CHASSIS_BOTTOM = 0.04
"""Ground clearance of the body (m)."""
ROBOT_MASS = 9.0
"""Approximate total mass (kg) of body, wheels and gripper, Pioneer 3-DX datasheet (~9 kg)."""

WHEEL_RADIUS = 0.0975
"""Drive wheel radius (m): 195 mm wheels, Pioneer 3-DX datasheet."""
WHEEL_WIDTH = 0.047
"""Drive wheel width (m)."""
TRACK = 0.33
"""Distance between the drive wheels' contact points (m)."""
WHEEL_MASS = 0.5
"""Mass of one drive wheel with hub (kg)."""
V_MAX = 1.2
"""Top translational speed (m/s), Pioneer 3-DX datasheet."""
OMEGA_MAX = math.radians(300.0)
"""Top rotational speed (rad/s), 300 deg/s, Pioneer 3-DX datasheet."""
WHEEL_SPEED_MAX = V_MAX / WHEEL_RADIUS
"""Top wheel angular speed (rad/s), about 12.3 rad/s."""
ACCEL_MAX = 1.0
"""Wheel surface acceleration limit (m/s^2) applied to the wheel set-points (our choice,
within the Pioneer's configurable range)."""
WHEEL_TORQUE_MAX = 2.0
"""Wheel motor torque limit (N m)."""
WHEEL_KV = 2.0
"""Velocity-servo gain of a wheel motor (N m per rad/s)."""

CASTER_RADIUS = 0.04
"""Rear caster radius (m); frictionless."""
CASTER_X = -0.24
"""x of the caster (m)."""

# --------------------------------------------------------------------------- gripper
GRIPPER_X = 0.19
"""x of the lift carriage's back face, just ahead of the front bumper (m)."""
PLATE_THICKNESS = 0.015
"""Thickness of the pusher plate (m)."""
PLATE_HALF_HEIGHT = 0.04
"""Half height of the pusher plate (m); it is centred on the ball's equator."""
PADDLE_LENGTH = 0.26
"""Length of a paddle along x (m)."""
PADDLE_THICKNESS = 0.015
"""Thickness of a paddle (m)."""
PADDLE_HALF_HEIGHT = 0.06
"""Half height of a paddle (m); centred on the ball's equator."""
PADDLE_OPEN_HALF_GAP = 0.16
"""Half the gap between the paddles' inner faces when fully open (m): a 0.32 m mouth."""
PADDLE_TRAVEL = 0.09
"""Travel of each paddle from open to fully closed (m). A 0.22 m ball is met at 0.05 m."""
PADDLE_FRICTION = 1.5
"""Sliding friction of the paddles (with condim 4)."""
PADDLE_KP = 400.0
"""Position-servo gain of the paddle actuator (N/m)."""
PADDLE_FORCE_MAX = 15.0
"""Force limit of the paddle actuator (N): the grip force."""
PADDLE_DAMPING = 60.0
"""Damping of a paddle slide (N s/m); with the force limit it caps paddle speed near 0.25 m/s."""
LIFT_TRAVEL = 0.5
"""Lift travel (m). Deliberate departure: the real Pioneer gripper lifts about 10 cm."""
LIFT_KP = 2000.0
"""Position-servo gain of the lift (N/m)."""
LIFT_FORCE_MAX = 40.0
"""Force limit of the lift actuator (N)."""
LIFT_DAMPING = 120.0
"""Damping of the lift slide (N s/m); caps the lift speed near 0.25 m/s with a ball."""
GRIP_X = GRIPPER_X + PLATE_THICKNESS
"""x of the pusher plate's front face (m): a gripped ball's centre is one radius ahead."""

# --------------------------------------------------------------------------- camera
CAMERA_WIDTH = 160
"""Render width (pixels) of a robot camera; the analytic camera uses the same aspect."""
CAMERA_HEIGHT = 120
"""Render height (pixels) of a robot camera."""
CAMERA_FOVX = 60.0
"""Horizontal field of view (deg), Sec. 5 of the paper."""
CAMERA_FOVY = math.degrees(
    2.0 * math.atan(math.tan(math.radians(CAMERA_FOVX) / 2.0) * CAMERA_HEIGHT / CAMERA_WIDTH)
)
"""Vertical field of view (deg) that MuJoCo needs (its ``fovy``), from the horizontal 60 deg
and the render aspect: fovy = 2 atan(tan(fovx / 2) H / W), about 46.8 deg for 160 x 120."""
CAMERA_POS = (0.0, 0.0, 0.27)
"""Camera position in the robot frame (m): on a short post above the axle."""
CAMERA_PITCH = 15.0
"""Downward pitch of the camera (deg): a gripped ball and balls 10 m away are both in view."""

# --------------------------------------------------------------------------- ball
BALL_RADIUS = 0.11
"""FIFA size-5 ball radius (m): 68-70 cm circumference."""
BALL_MASS = 0.43
"""FIFA size-5 ball mass (kg): 410-450 g."""
BALL_FRICTION = (0.8, 0.005, 0.004)
"""Sliding, torsional and rolling friction of a ball (condim 6); without rolling friction a
ball rolls forever."""
BALL_RGBA = (1.0, 0.45, 0.0, 1.0)
"""The saturated orange of the balls; nothing else in the scene uses it (vision relies on it)."""

# --------------------------------------------------------------------------- arena
FIELD_SIZE = 10.0
"""Side of the square field (m): 100 m^2, Sec. 5."""
WALL_HEIGHT = 0.5
"""Height of the field walls (m)."""
WALL_THICKNESS = 0.1
"""Thickness of the field walls (m)."""
PLATFORM_CENTER = (3.0, 3.0)
"""Default centre of the platform (m)."""
PLATFORM_SIZE = 1.0
"""Default side of the square platform (m)."""
PLATFORM_HEIGHT = 0.3
"""Default height of the platform's top (m)."""
PLATFORM_RIM = (0.03, 0.03)
"""Height and width of the rim on the platform's top (m)."""
CHARGER_CENTER = (-3.5, -3.5)
"""Default centre of the charging spot (m)."""
CHARGER_RADIUS = 0.4
"""Default radius of the charging spot (m)."""


def _f(values: Sequence[float]) -> str:
    return " ".join(f"{v:.6g}" for v in values)


def _wheel_xml(r: str, side: str, y: float) -> str:
    """One drive wheel of robot ``r`` on ``side`` ("l" or "r") at lateral offset ``y``."""
    return f"""      <body name="{r}_wheel_{side}" pos="0 {y:.6g} {WHEEL_RADIUS}">
        <joint name="{r}_wheel_{side}_joint" type="hinge" axis="0 1 0" damping="0.01"/>
        <geom class="wheel_col" type="sphere" size="{WHEEL_RADIUS}" mass="{WHEEL_MASS}"/>
        <geom class="visual" type="cylinder" size="{WHEEL_RADIUS} {0.5 * WHEEL_WIDTH}"
              zaxis="0 1 0" rgba="0.05 0.05 0.05 1"/>
      </body>"""


def _paddle_xml(r: str, side: str, y: float, z: float, axis: str) -> str:
    """One gripper paddle of robot ``r``, closing along ``axis``."""
    x = 0.5 * PADDLE_LENGTH
    return f"""        <body name="{r}_paddle_{side}" pos="{x:.6g} {y:.6g} {z:.6g}">
          <joint name="{r}_paddle_{side}_joint" type="slide" axis="{axis}"
                 range="0 {PADDLE_TRAVEL}" damping="{PADDLE_DAMPING}"/>
          <geom name="{r}_paddle_{side}_geom" class="paddle" type="box"
                size="{0.5 * PADDLE_LENGTH:.6g} {0.5 * PADDLE_THICKNESS:.6g} {PADDLE_HALF_HEIGHT}"/>
        </body>"""


def _robot_xml(i: int, x: float, y: float) -> str:
    """One robot: chassis with free joint, wheels, caster, skid, ballast, gripper, camera."""
    r = f"robot{i}"
    body_cx = 0.5 * (CHASSIS_FRONT + CHASSIS_BACK)
    half_len = 0.5 * CHASSIS_LENGTH
    lower_half_w = 0.5 * TRACK - 0.5 * WHEEL_WIDTH - 0.012
    top_plate_h = 0.017
    lower_half_h = 0.5 * (CHASSIS_HEIGHT - top_plate_h - CHASSIS_BOTTOM)
    lower_cz = CHASSIS_BOTTOM + lower_half_h
    top_cz = CHASSIS_HEIGHT - 0.5 * top_plate_h
    pitch = math.radians(CAMERA_PITCH)
    cam_y_axis = (math.sin(pitch), 0.0, math.cos(pitch))
    y_wheel = 0.5 * TRACK
    ball_z = BALL_RADIUS
    paddle_y = PADDLE_OPEN_HALF_GAP + 0.5 * PADDLE_THICKNESS
    return f"""
    <body name="{r}" pos="{x:.6g} {y:.6g} 0.001">
      <freejoint name="{r}_root"/>
      <geom name="{r}_chassis" class="robot" type="box" pos="{body_cx:.6g} 0 {lower_cz:.6g}"
            size="{half_len:.6g} {lower_half_w:.6g} {lower_half_h:.6g}" mass="5.0"/>
      <geom name="{r}_top" class="robot" type="box" pos="{body_cx:.6g} 0 {top_cz:.6g}"
            size="{half_len:.6g} {0.5 * CHASSIS_WIDTH:.6g} {0.5 * top_plate_h:.6g}" mass="0.5"/>
      <geom name="{r}_ballast" class="hidden" type="box" pos="-0.2 0 0.08"
            size="0.05 0.1 0.03" mass="1.5"/>
      <geom name="{r}_caster" class="frictionless" type="sphere" size="{CASTER_RADIUS}"
            pos="{CASTER_X} 0 {CASTER_RADIUS}" mass="0.1" rgba="0.1 0.1 0.1 1"/>
      <geom name="{r}_skid" class="frictionless" type="sphere" size="0.025"
            pos="{CHASSIS_FRONT - 0.03:.6g} 0 0.03" mass="0.05" group="3"/>
      <geom name="{r}_campost" class="visual" type="box" pos="{CAMERA_POS[0] - 0.03:.6g} 0 0.24"
            size="0.025 0.035 0.025" rgba="0.1 0.1 0.1 1"/>
      <camera name="{r}_cam" pos="{_f(CAMERA_POS)}" xyaxes="0 -1 0 {_f(cam_y_axis)}"
              fovy="{CAMERA_FOVY:.8g}"/>
      <site name="{r}_grip" pos="{GRIP_X + BALL_RADIUS:.6g} 0 {ball_z:.6g}" size="0.01"
            group="4"/>
{_wheel_xml(r, "l", y_wheel)}
{_wheel_xml(r, "r", -y_wheel)}
      <body name="{r}_carriage" pos="{GRIPPER_X} 0 0">
        <joint name="{r}_lift_joint" type="slide" axis="0 0 1" range="0 {LIFT_TRAVEL}"
               damping="{LIFT_DAMPING}"/>
        <geom name="{r}_plate" class="plate" type="box"
              pos="{0.5 * PLATE_THICKNESS:.6g} 0 {ball_z:.6g}"
              size="{0.5 * PLATE_THICKNESS:.6g} 0.13 {PLATE_HALF_HEIGHT}" mass="0.3"/>
        <geom class="visual" type="box" pos="{0.5 * PLATE_THICKNESS:.6g} 0 {ball_z + 0.075:.6g}"
              size="{0.5 * PLATE_THICKNESS:.6g} 0.18 0.012" rgba="0.15 0.15 0.15 1"/>
{_paddle_xml(r, "l", paddle_y, ball_z, "0 -1 0")}
{_paddle_xml(r, "r", -paddle_y, ball_z, "0 1 0")}
      </body>
    </body>"""


def _robot_extras(i: int) -> tuple[str, str, str]:
    """Equality, actuator and contact-exclusion XML of robot ``i``."""
    r = f"robot{i}"
    equality = (
        f'<joint name="{r}_paddle_tie" joint1="{r}_paddle_r_joint" joint2="{r}_paddle_l_joint"'
        ' polycoef="0 1 0 0 0" solref="0.005 1"/>'
    )
    wheel = (
        f'kv="{WHEEL_KV}" forcelimited="true" forcerange="{-WHEEL_TORQUE_MAX} {WHEEL_TORQUE_MAX}"'
        f' ctrllimited="true" ctrlrange="{-WHEEL_SPEED_MAX:.8g} {WHEEL_SPEED_MAX:.8g}"'
    )
    actuators = f"""
    <velocity name="{r}_wheel_l" joint="{r}_wheel_l_joint" {wheel}/>
    <velocity name="{r}_wheel_r" joint="{r}_wheel_r_joint" {wheel}/>
    <position name="{r}_paddle" joint="{r}_paddle_l_joint" kp="{PADDLE_KP}"
              forcelimited="true" forcerange="{-PADDLE_FORCE_MAX} {PADDLE_FORCE_MAX}"
              ctrllimited="true" ctrlrange="0 {PADDLE_TRAVEL}"/>
    <position name="{r}_lift" joint="{r}_lift_joint" kp="{LIFT_KP}"
              forcelimited="true" forcerange="{-LIFT_FORCE_MAX} {LIFT_FORCE_MAX}"
              ctrllimited="true" ctrlrange="0 {LIFT_TRAVEL}"/>"""
    excludes = (
        "".join(f'<exclude body1="{r}" body2="{r}_{part}"/>' for part in ("paddle_l", "paddle_r"))
        + f'<exclude body1="{r}_paddle_l" body2="{r}_paddle_r"/>'
    )
    return equality, actuators, excludes


def build_mjcf(
    n_robots: int = 1,
    n_balls: int = 1,
    *,
    field_size: float = FIELD_SIZE,
    platform_center: Sequence[float] = PLATFORM_CENTER,
    platform_size: float = PLATFORM_SIZE,
    platform_height: float = PLATFORM_HEIGHT,
    charger_center: Sequence[float] = CHARGER_CENTER,
    charger_radius: float = CHARGER_RADIUS,
    timestep: float = TIMESTEP,
    paddles_hit_robots: bool = True,
) -> str:
    """Build the MJCF text of the arena.

    Parameters
    ----------
    n_robots, n_balls : int
        Number of robots (bodies ``robot{i}``) and balls (bodies ``ball{j}``).
    field_size : float
        Side of the square walled field (m).
    platform_center : (2,) sequence of float
        Centre of the platform (m).
    platform_size, platform_height : float
        Side and height of the square platform (m).
    charger_center : (2,) sequence of float
        Centre of the charging spot, site ``charger`` (m).
    charger_radius : float
        Radius of the charging spot (m).
    timestep : float
        Physics time step (s).
    paddles_hit_robots : bool
        Whether a robot's gripper -- its paddles and the pusher plate they are mounted on --
        collides with other robots. False: it collides with balls, the platform, the walls
        and the floor only (contype 4, conaffinity 0; robots' bodies 1/1, the rest 5/5), so
        two robots cannot hook their grippers into each other -- in a crowd they did, and
        stayed locked for hours, first by the open paddles, then (with the paddles passing)
        face to face by the plates (docs/results.md, "A society"). Robots' bodies still
        collide.

    Returns
    -------
    str
        MJCF XML, ready for ``mujoco.MjModel.from_xml_string``. Robots and balls are placed
        on a grid; :meth:`sporadic.world.World.reset` moves them.

    Examples
    --------
    >>> import mujoco
    >>> m = mujoco.MjModel.from_xml_string(build_mjcf(2, 3))
    >>> m.nu, m.opt.timestep
    (8, 0.002)
    """
    half = 0.5 * field_size
    wt = WALL_THICKNESS
    wh = 0.5 * WALL_HEIGHT
    walls = "".join(
        f'<geom name="wall_{name}" class="wall" type="box" pos="{_f(pos)}" size="{_f(size)}"/>'
        for name, pos, size in (
            ("n", (0, half + wt / 2, wh), (half + wt, wt / 2, wh)),
            ("s", (0, -half - wt / 2, wh), (half + wt, wt / 2, wh)),
            ("e", (half + wt / 2, 0, wh), (wt / 2, half + wt, wh)),
            ("w", (-half - wt / 2, 0, wh), (wt / 2, half + wt, wh)),
        )
    )
    ph = 0.5 * platform_size
    rim_h, rim_w = PLATFORM_RIM
    rim_z = platform_height + 0.5 * rim_h
    rims = "".join(
        f'<geom name="platform_rim_{k}" class="platform" type="box" pos="{_f(pos)}" '
        f'size="{_f(size)}" rgba="0.25 0.35 0.6 1"/>'
        for k, (pos, size) in enumerate(
            (
                ((0, ph - rim_w / 2, rim_z), (ph, rim_w / 2, rim_h / 2)),
                ((0, -ph + rim_w / 2, rim_z), (ph, rim_w / 2, rim_h / 2)),
                ((ph - rim_w / 2, 0, rim_z), (rim_w / 2, ph - rim_w, rim_h / 2)),
                ((-ph + rim_w / 2, 0, rim_z), (rim_w / 2, ph - rim_w, rim_h / 2)),
            )
        )
    )
    n_cols = max(1, math.ceil(math.sqrt(max(n_robots, n_balls, 1))))
    robots, equalities, actuators, excludes = [], [], [], []
    for i in range(n_robots):
        x = -half + 1.0 + 1.2 * (i % n_cols)
        y = -half + 1.0 + 1.2 * (i // n_cols)
        robots.append(_robot_xml(i, x, y))
        eq, act, exc = _robot_extras(i)
        equalities.append(eq)
        actuators.append(act)
        excludes.append(exc)
    balls = []
    for j in range(n_balls):
        x = -half + 1.0 + 1.2 * (j % n_cols)
        y = 0.6 + 1.2 * (j // n_cols)
        balls.append(
            f'<body name="ball{j}" pos="{x:.6g} {y:.6g} {BALL_RADIUS}">'
            f'<freejoint name="ball{j}_root"/>'
            f'<geom name="ball{j}_geom" type="sphere" size="{BALL_RADIUS}" mass="{BALL_MASS}" '
            f'shellinertia="true" condim="6" friction="{_f(BALL_FRICTION)}" '
            f'rgba="{_f(BALL_RGBA)}"/></body>'
        )
    # collision bits (MuJoCo collides a pair if contype1 & conaffinity2 or contype2 &
    # conaffinity1): without gripper-robot contacts, robots' bodies are 1/1, the gripper
    # (paddles and pusher plate) 4/0 and
    # everything else (floor, walls, platform, balls) 5/5
    bits, body_bits, paddle_bits = (("", "", "") if paddles_hit_robots else
                                    ('\n    <geom contype="5" conaffinity="5"/>',
                                     ' contype="1" conaffinity="1"',
                                     ' contype="4" conaffinity="0"'))
    return f"""<mujoco model="sporadic_arena">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{timestep}" integrator="implicitfast" cone="elliptic" impratio="10"
          solver="Newton" iterations="50" ls_iterations="20"/>
  <visual>
    <global offwidth="640" offheight="480"/>
    <quality shadowsize="2048"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5" specular="0.1 0.1 0.1"/>
  </visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" width="256" height="256"
             rgb1="0.55 0.6 0.55" rgb2="0.5 0.55 0.5"/>
    <material name="floor" texture="grid" texrepeat="10 10" reflectance="0"/>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.6 0.7 0.8" rgb2="0.2 0.25 0.3"
             width="64" height="64"/>
  </asset>
  <default>{bits}
    <default class="robot">
      <geom rgba="0.25 0.25 0.3 1" friction="0.6 0.005 0.0001"{body_bits}/>
    </default>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="1" mass="0"/>
    </default>
    <default class="hidden">
      <geom contype="0" conaffinity="0" group="3" rgba="0 0 0 0"/>
    </default>
    <default class="frictionless">
      <geom condim="1" priority="1" friction="0 0 0"{body_bits}/>
    </default>
    <default class="wheel_col">
      <geom group="3" friction="1.0 0.005 0.0001" rgba="0 0 0 0"{body_bits}/>
    </default>
    <default class="plate">
      <geom rgba="0.25 0.25 0.3 1" friction="0.6 0.005 0.0001"{paddle_bits}/>
    </default>
    <default class="paddle">
      <geom condim="4" friction="{PADDLE_FRICTION} 0.005 0.0001" mass="0.15"
            rgba="0.1 0.1 0.1 1"{paddle_bits}/>
    </default>
    <default class="wall">
      <geom rgba="0.75 0.75 0.78 1" friction="0.6 0.005 0.0001"/>
    </default>
    <default class="platform">
      <geom rgba="0.35 0.45 0.7 1" friction="0.8 0.005 0.0001"/>
    </default>
  </default>
  <worldbody>
    <light name="sun" pos="0 0 8" dir="0 0 -1" directional="true" diffuse="0.6 0.6 0.6"
           castshadow="false"/>
    <geom name="floor" type="plane" size="{half + wt:.6g} {half + wt:.6g} 0.1" material="floor"
          friction="1.0 0.005 0.0001"/>
    {walls}
    <body name="platform" pos="{_f(platform_center)} 0">
      <geom name="platform_geom" class="platform" type="box"
            pos="0 0 {0.5 * platform_height:.6g}"
            size="{ph:.6g} {ph:.6g} {0.5 * platform_height:.6g}"/>
      {rims}
    </body>
    <site name="charger" type="cylinder" pos="{_f(charger_center)} 0.001"
          size="{charger_radius:.6g} 0.001" rgba="0.1 0.8 0.2 1"/>
    <camera name="overview" pos="0 {-0.68 * field_size:.6g} {0.9 * field_size:.6g}"
            xyaxes="1 0 0 0 0.8 0.6" fovy="60"/>
    {"".join(robots)}
    {"".join(balls)}
  </worldbody>
  <contact>{"".join(excludes)}</contact>
  <equality>{"".join(equalities)}</equality>
  <actuator>{"".join(actuators)}</actuator>
</mujoco>
"""
