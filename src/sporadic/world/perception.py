"""Analytic perception: the paper's o = (x_b, y_b, w_b, h_b, d_z, theta_z) (Sec. 5).

The robot camera is modelled as an ideal pinhole (:class:`PinholeCamera`) with the 60 deg
horizontal field of view of the paper, the same intrinsics and pose as the MuJoCo camera
``robot{i}_cam`` that the rendered-camera pipeline uses.

Image coordinates
    ``x_b`` grows to the right, ``y_b`` grows *upwards*; both are 0 at the image centre and
    +-1 at the image borders. ``w_b`` is the ball's projected width as a fraction of the
    image width. For a sphere the projection is an ellipse; we report the exact midpoint
    and width of its horizontal and vertical extents (tangent planes through the camera's
    axes), which is what a blob detector measures.
Nearest visible ball
    Among the balls whose centre lies inside the field of view, the nearest (distance from
    the camera) whose centre is not occluded: an ``mujoco.mj_ray`` from the camera to the
    ball centre must hit that ball first. Geoms of the observing robot itself are skipped.
    No ball in view: ``ball_in_view=False`` and ``x_b = y_b = w_b = 0.0``.
h_b (gripper activity)
    Height of the bottom of the ball nearest the gripper column above the floor: ``z - r``
    of the ball whose centre is horizontally closest to the grip point (one ball radius
    ahead of the pusher plate) if that distance is below :data:`GRIP_REACH`, else 0.0.
    It is 0 for a ball on the floor and equals the lift height for a gripped ball. We use
    the ball at the gripper, not the nearest visible one, because a lifted ball leaves the
    camera's view; and only horizontal distance, so an observer who sees just poses and
    ball positions can compute it too (the perspective transform does).
d_z, theta_z, d_c, theta_c
    Distance (m) and bearing (rad, counter-clockwise from the robot's heading, in
    (-pi, pi]) of the platform centre and of the charging spot, from the robot origin (the
    middle of the wheel axle).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import mujoco
import numpy as np

from sporadic.world._mjcf import (
    BALL_RADIUS,
    CAMERA_FOVX,
    CAMERA_HEIGHT,
    CAMERA_PITCH,
    CAMERA_POS,
    CAMERA_WIDTH,
    GRIP_X,
)

OBS_FIELDS = ("x_b", "y_b", "w_b", "h_b", "d_z", "theta_z")
"""The paper's observation o, in the order of :meth:`Observation.vector`."""

GRIP_REACH = 0.15
"""Horizontal distance (m) from the grip point within which a ball counts for ``h_b``."""

GRIP_POINT = (GRIP_X + BALL_RADIUS, 0.0)
"""(x, y) in the robot frame (m) of a gripped ball's centre."""


@dataclass(frozen=True)
class Observation:
    """One robot's perception at one control step.

    Attributes
    ----------
    x_b, y_b : float
        Image coordinates of the nearest visible ball in [-1, 1] (0 = centre, x right,
        y up); 0.0 when no ball is in view.
    w_b : float
        Ball width as a fraction of the image width; 0.0 when no ball is in view.
    h_b : float
        Height (m) of the bottom of the ball at the gripper above the floor (0 on the floor).
    d_z, theta_z : float
        Distance (m) and bearing (rad, robot frame) of the platform centre.
    ball_in_view : bool
        Whether a ball is visible; when False, x_b, y_b, w_b are 0.0.
    d_c, theta_c : float
        Distance (m) and bearing (rad, robot frame) of the charging spot.
    battery : float
        Battery level in [0, 1].
    """

    x_b: float
    y_b: float
    w_b: float
    h_b: float
    d_z: float
    theta_z: float
    ball_in_view: bool
    d_c: float
    theta_c: float
    battery: float

    def vector(self) -> np.ndarray:
        """The paper's o as an array of shape (6,), in :data:`OBS_FIELDS` order."""
        return np.array(
            [self.x_b, self.y_b, self.w_b, self.h_b, self.d_z, self.theta_z], dtype=float
        )

    def full_vector(self) -> np.ndarray:
        """All fields as floats, shape (10,), in :data:`OBS_ALL_FIELDS` order."""
        return np.array([float(getattr(self, f)) for f in OBS_ALL_FIELDS], dtype=float)


OBS_ALL_FIELDS = tuple(f.name for f in fields(Observation))
"""Every field of :class:`Observation`, in declaration order."""


def wrap_angle(a: np.ndarray | float) -> np.ndarray | float:
    """Wrap angles to (-pi, pi]: the one angle convention of the project.

    A Python float gives a float, ``(a + pi) mod 2 pi - pi`` with -pi mapped to pi;
    anything else (arrays, numpy scalars) ``pi - (pi - a) mod 2 pi`` as numpy values. Both are
    the same wrap and may differ in the last bit; each form keeps the arithmetic its users
    were measured with (the perception's bearings, the error functions' arrays), so that
    every recorded figure stays reproducible bit for bit.

    Examples
    --------
    >>> round(wrap_angle(3 * np.pi / 2), 6), wrap_angle(-np.pi)
    (-1.570796, 3.141592653589793)
    >>> wrap_angle(np.array([0.5, 2 * np.pi + 0.5, -np.pi])).round(6).tolist()
    [0.5, 0.5, 3.141593]
    """
    if type(a) is float or type(a) is int:
        w = (a + math.pi) % _TWO_PI - math.pi
        return math.pi if w == -math.pi else w
    return np.pi - np.mod(np.pi - np.asarray(a, dtype=float), _TWO_PI)


_TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class PinholeCamera:
    """Ideal pinhole camera with MuJoCo's camera convention.

    A camera pose is ``(pos, mat)``: position (3,) and rotation (3, 3) whose columns are the
    camera's x (image right), y (image up) and z (backwards: the camera looks along -z)
    axes in world coordinates, exactly as ``data.cam_xpos`` / ``data.cam_xmat`` hold them.

    Parameters
    ----------
    width, height : int
        Image size in pixels (defines the aspect ratio and :meth:`to_pixels`).
    fovx : float
        Horizontal field of view (deg). MuJoCo's ``fovy`` is vertical:
        ``fovy = 2 atan(tan(fovx / 2) height / width)``.

    Examples
    --------
    >>> cam = PinholeCamera()
    >>> round(cam.fovy, 3)
    46.826
    >>> pose = (np.zeros(3), np.array([[0, 0, -1], [-1, 0, 0], [0, 1, 0]], float))
    >>> cam.project(np.array([[2.0, 0.0, 0.0], [2.0, -2 * np.tan(np.pi / 6), 0.0]]), pose)
    array([[0., 0.],
           [1., 0.]])
    """

    width: int = CAMERA_WIDTH
    height: int = CAMERA_HEIGHT
    fovx: float = CAMERA_FOVX

    @property
    def tan_half_x(self) -> float:
        """tan(fovx / 2)."""
        return math.tan(math.radians(self.fovx) / 2.0)

    @property
    def tan_half_y(self) -> float:
        """tan(fovy / 2) = tan(fovx / 2) height / width."""
        return self.tan_half_x * self.height / self.width

    @property
    def fovy(self) -> float:
        """Vertical field of view (deg), MuJoCo's ``fovy``."""
        return math.degrees(2.0 * math.atan(self.tan_half_y))

    @property
    def focal_px(self) -> float:
        """Focal length in pixels, (width / 2) / tan(fovx / 2)."""
        return 0.5 * self.width / self.tan_half_x

    @staticmethod
    def to_camera(points_world: np.ndarray, cam_pose: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
        """Camera-frame coordinates (right, up, depth) of world points.

        Parameters
        ----------
        points_world : ndarray of shape (N, 3)
            World points.
        cam_pose : (pos (3,), mat (3, 3))
            Camera pose, MuJoCo convention.

        Returns
        -------
        ndarray of shape (N, 3)
            x right, y up, depth along the viewing direction (positive in front).
        """
        pos, mat = cam_pose
        rel = (np.asarray(points_world, dtype=float) - np.asarray(pos, dtype=float)) @ np.asarray(
            mat, dtype=float
        ).reshape(3, 3)
        rel[:, 2] *= -1.0
        return rel

    def project(
        self, points_world: np.ndarray, cam_pose: tuple[np.ndarray, np.ndarray]
    ) -> np.ndarray:
        """Normalised image coordinates of world points (arguments as :meth:`to_camera`).

        Returns
        -------
        ndarray of shape (N, 2)
            (x, y) with x right, y up, +-1 at the image borders. Points at or behind the
            camera plane get ``inf`` (never in view).
        """
        c = self.to_camera(points_world, cam_pose)
        out = np.full((c.shape[0], 2), np.inf)
        front = c[:, 2] > 1e-12
        out[front, 0] = c[front, 0] / c[front, 2] / self.tan_half_x
        out[front, 1] = c[front, 1] / c[front, 2] / self.tan_half_y
        return out

    def project_spheres(
        self, centers_world: np.ndarray, radius: float, cam_pose: tuple[np.ndarray, np.ndarray]
    ) -> np.ndarray:
        """Image midpoint and width of spheres.

        The horizontal extent of a sphere (camera-frame centre (X, Y, Z), radius r) is
        bounded by the tangent planes x = k z through the camera's vertical axis:
        ``k = (X Z +- r sqrt(X^2 + Z^2 - r^2)) / (Z^2 - r^2)``; likewise vertically.

        Parameters
        ----------
        centers_world : ndarray of shape (N, 3)
            Sphere centres in world coordinates.
        radius : float
            Sphere radius (m).
        cam_pose : (pos (3,), mat (3, 3))
            Camera pose, MuJoCo convention.

        Returns
        -------
        ndarray of shape (N, 4)
            (x, y, w, depth): midpoints of the extents in normalised image coordinates, width
            as a fraction of the image width, and the centre's depth (m). Spheres whose depth
            is not beyond their radius get x = y = inf, w = 0.
        """
        c = self.to_camera(centers_world, cam_pose)
        return _sphere_kernel(c, radius, self.tan_half_x, self.tan_half_y)

    def in_view(
        self, points_world: np.ndarray, cam_pose: tuple[np.ndarray, np.ndarray]
    ) -> np.ndarray:
        """Whether points project inside the image, shape (N,) of bool."""
        uv = self.project(points_world, cam_pose)
        return np.all(np.abs(uv) <= 1.0, axis=1)

    def to_pixels(self, uv: np.ndarray) -> np.ndarray:
        """Pixel coordinates (column right, row down; pixel centres at .5) of (N, 2) points.

        Examples
        --------
        >>> PinholeCamera(160, 120).to_pixels(np.array([[0.0, 0.0], [-1.0, 1.0]]))
        array([[80., 60.],
               [ 0.,  0.]])
        """
        uv = np.asarray(uv, dtype=float)
        col = (uv[:, 0] + 1.0) * 0.5 * self.width
        row = (1.0 - uv[:, 1]) * 0.5 * self.height
        return np.stack([col, row], axis=1)


def _sphere_kernel(c: np.ndarray, r: float, tx: float, ty: float) -> np.ndarray:
    """Trusting kernel of :meth:`PinholeCamera.project_spheres` on camera-frame centres."""
    x, y, z = c[:, 0], c[:, 1], c[:, 2]
    out = np.zeros((c.shape[0], 4))
    out[:, 3] = z
    ok = z > r * 1.0001
    out[~ok, 0:2] = np.inf
    if np.any(ok):
        x, y, z = x[ok], y[ok], z[ok]
        den = z * z - r * r
        out[ok, 0] = x * z / den / tx
        out[ok, 1] = y * z / den / ty
        out[ok, 2] = r * np.sqrt(np.maximum(x * x + z * z - r * r, 0.0)) / den / tx
    return out


def robot_camera_pose(robot_pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pose of a robot's camera for a robot standing upright at ``(x, y, yaw)``.

    This is the camera of ``robot{i}_cam`` for a robot on flat floor; the perspective
    transform uses it to see through another robot's eyes.

    Parameters
    ----------
    robot_pose : array-like of shape (3,)
        x (m), y (m), yaw (rad).

    Returns
    -------
    (pos (3,), mat (3, 3))
        MuJoCo camera convention (see :class:`PinholeCamera`).

    Examples
    --------
    >>> pos, mat = robot_camera_pose([1.0, 2.0, 0.0])
    >>> pos.tolist(), (-mat[:, 2]).round(3).tolist()
    ([1.0, 2.0, 0.27], [0.966, -0.0, -0.259])
    """
    x, y, yaw = (float(v) for v in robot_pose)
    cy, sy = math.cos(yaw), math.sin(yaw)
    rot = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    p = math.radians(CAMERA_PITCH)
    local = np.array(
        [[0.0, math.sin(p), -math.cos(p)], [-1.0, 0.0, 0.0], [0.0, math.cos(p), math.sin(p)]]
    )
    pos = np.array([x, y, 0.0]) + rot @ np.asarray(CAMERA_POS, dtype=float)
    return pos, rot @ local


def gripper_height(
    robot_pose: np.ndarray, ball_positions: np.ndarray, radius: float = BALL_RADIUS
) -> float:
    """``h_b``: bottom height of the ball at the gripper column (see the module docstring).

    Parameters
    ----------
    robot_pose : array-like of shape (3,)
        x, y, yaw.
    ball_positions : ndarray of shape (n_balls, 3)
        Ball centres.
    radius : float
        Ball radius (m).

    Returns
    -------
    float
        ``z - radius`` of the ball horizontally nearest the grip point if within
        :data:`GRIP_REACH`, clipped at 0; else 0.0.

    Examples
    --------
    >>> gripper_height([0, 0, 0], np.array([[0.315, 0.0, 0.51], [3.0, 0.0, 0.11]]))
    0.4
    """
    b = np.asarray(ball_positions, dtype=float).reshape(-1, 3)
    x, y, yaw = (float(v) for v in robot_pose)
    return _gripper_height(x, y, yaw, b.tolist(), float(radius))


def _gripper_height(x: float, y: float, yaw: float, balls: list, radius: float) -> float:
    """Trusting kernel of :func:`gripper_height` on floats and a list of [x, y, z] rows."""
    if not balls:
        return 0.0
    c, s = math.cos(yaw), math.sin(yaw)
    gx = x + c * GRIP_POINT[0] - s * GRIP_POINT[1]
    gy = y + s * GRIP_POINT[0] + c * GRIP_POINT[1]
    best, best_z = math.inf, 0.0
    for bx, by, bz in balls:
        dx, dy = bx - gx, by - gy
        d2 = dx * dx + dy * dy
        if d2 < best:
            best, best_z = d2, bz
    if best > _GRIP_REACH2:
        return 0.0
    return round(max(0.0, best_z - radius), 12)


_GRIP_REACH2 = GRIP_REACH**2


def range_bearing(robot_pose: np.ndarray, target_xy: np.ndarray) -> tuple[float, float]:
    """Distance (m) and bearing (rad, robot frame, (-pi, pi]) of a point from a robot.

    Examples
    --------
    >>> d, b = range_bearing([0.0, 0.0, np.pi / 2], [1.0, 1.0])
    >>> round(d, 6), round(b, 6)
    (1.414214, -0.785398)
    """
    return _range_bearing(
        float(robot_pose[0]),
        float(robot_pose[1]),
        float(robot_pose[2]),
        float(target_xy[0]),
        float(target_xy[1]),
    )


def _range_bearing(x: float, y: float, yaw: float, tx: float, ty: float) -> tuple[float, float]:
    """Trusting kernel of :func:`range_bearing` on floats."""
    dx = tx - x
    dy = ty - y
    return math.hypot(dx, dy), wrap_angle(math.atan2(dy, dx) - yaw)


def nearest_visible_ball(
    camera: PinholeCamera,
    cam_pose: tuple[np.ndarray, np.ndarray],
    ball_positions: np.ndarray,
    radius: float,
    visible=None,
) -> tuple[int, np.ndarray] | None:
    """Index and (x, y, w) of the nearest ball whose centre is in view and not occluded.

    Parameters
    ----------
    camera : PinholeCamera
        Intrinsics.
    cam_pose : (pos (3,), mat (3, 3))
        Camera pose, MuJoCo convention.
    ball_positions : ndarray of shape (n_balls, 3)
        Ball centres.
    radius : float
        Ball radius (m).
    visible : callable ``visible(j) -> bool`` or None
        Occlusion test for ball ``j`` (e.g. an ``mj_ray`` check); None: nothing occludes.

    Returns
    -------
    (j, ndarray of shape (3,)) or None
    """
    b = np.asarray(ball_positions, dtype=float).reshape(-1, 3)
    if b.shape[0] == 0:
        return None
    c = camera.to_camera(b, cam_pose)
    seen = _nearest_ball(c, float(radius), camera.tan_half_x, camera.tan_half_y, visible)
    if seen is None:
        return None
    return seen[0], np.array(seen[1:])


def _nearest_ball(
    c: np.ndarray, r: float, tx: float, ty: float, visible
) -> tuple[int, float, float, float] | None:
    """Trusting kernel of :func:`nearest_visible_ball` on camera-frame centres ``c``.

    Plain floats for the per-ball tests (a handful of balls: numpy's per-call cost would
    dominate); the same arithmetic, operation by operation, as :func:`_sphere_kernel`.
    Returns ``(j, x_b, y_b, w_b)`` or None.
    """
    rows = c.tolist()
    idx = [
        j
        for j, (x, y, z) in enumerate(rows)
        if z > r and abs(x) <= tx * z and abs(y) <= ty * z
    ]
    if not idx:
        return None
    if len(idx) > 1:
        sub = c[idx]
        order = np.argsort(np.einsum("ij,ij->i", sub, sub), kind="stable")
        idx = [idx[k] for k in order.tolist()]
    for j in idx:
        if visible is None or visible(j):
            x, y, z = rows[j]
            if not z > r * 1.0001:
                return j, 1.0, 1.0, 0.0
            den = z * z - r * r
            xb = min(max(x * z / den / tx, -1.0), 1.0)
            yb = min(max(y * z / den / ty, -1.0), 1.0)
            wb = max(r * math.sqrt(max(x * x + z * z - r * r, 0.0)) / den / tx, 0.0)
            return j, xb, yb, wb
    return None


def observation_from_poses(
    robot_pose: np.ndarray,
    ball_positions: np.ndarray,
    *,
    platform_center: np.ndarray,
    charger_center: np.ndarray,
    battery: float = 1.0,
    camera: PinholeCamera | None = None,
    cam_pose: tuple[np.ndarray, np.ndarray] | None = None,
    radius: float = BALL_RADIUS,
    visible=None,
) -> Observation:
    """Observation of a robot at ``robot_pose`` from geometry alone.

    This is :meth:`sporadic.world.World.perceive` without the physics: the same numbers for
    an upright robot when ``visible`` gives the same occlusion answers. The perspective
    transform uses it to compute what a robot would perceive at another robot's pose.

    Parameters
    ----------
    robot_pose : array-like of shape (3,)
        x, y, yaw.
    ball_positions : ndarray of shape (n_balls, 3)
        Ball centres.
    platform_center, charger_center : array-like of shape (2,)
        Landmark positions (m).
    battery : float
        Battery level to report.
    camera : PinholeCamera or None
        Default: ``PinholeCamera()``.
    cam_pose : (pos, mat) or None
        Default: :func:`robot_camera_pose` of ``robot_pose``.
    radius : float
        Ball radius (m).
    visible : callable or None
        Occlusion test, see :func:`nearest_visible_ball`.

    Returns
    -------
    Observation

    Examples
    --------
    >>> o = observation_from_poses([0, 0, 0], np.array([[2.0, 0.0, 0.11]]),
    ...                            platform_center=[0, 3], charger_center=[-1, 0])
    >>> o.ball_in_view, round(o.x_b, 6), round(o.d_z, 3), round(o.theta_z, 4), round(o.theta_c, 4)
    (True, 0.0, 3.0, 1.5708, 3.1416)
    """
    camera = camera or PinholeCamera()
    if cam_pose is None:
        cam_pose = robot_camera_pose(robot_pose)
    b = np.asarray(ball_positions, dtype=float).reshape(-1, 3)
    return _observe(
        (float(robot_pose[0]), float(robot_pose[1]), float(robot_pose[2])),
        b,
        camera.to_camera(b, cam_pose),
        platform_xy=(float(platform_center[0]), float(platform_center[1])),
        charger_xy=(float(charger_center[0]), float(charger_center[1])),
        battery=float(battery),
        radius=float(radius),
        tan_half=(camera.tan_half_x, camera.tan_half_y),
        visible=visible,
    )


def _observe(
    pose: tuple[float, float, float],
    balls: np.ndarray,
    balls_cam: np.ndarray,
    *,
    platform_xy: tuple[float, float],
    charger_xy: tuple[float, float],
    battery: float,
    radius: float,
    tan_half: tuple[float, float],
    visible=None,
) -> Observation:
    """Trusting kernel of :meth:`World.perceive` and :func:`observation_from_poses`.

    Floats and arrays come checked and converted. ``balls`` are the ball centres, shape
    (n_balls, 3), ``balls_cam`` the same in the camera frame
    (:meth:`PinholeCamera.to_camera`), ``tan_half`` the camera's (tan(fovx / 2),
    tan(fovy / 2)).
    """
    x, y, yaw = pose
    seen = None
    if balls.shape[0]:
        seen = _nearest_ball(balls_cam, radius, tan_half[0], tan_half[1], visible)
    d_z, th_z = _range_bearing(x, y, yaw, platform_xy[0], platform_xy[1])
    d_c, th_c = _range_bearing(x, y, yaw, charger_xy[0], charger_xy[1])
    if seen is None:
        xb = yb = wb = 0.0
    else:
        _, xb, yb, wb = seen
    return Observation(
        x_b=xb,
        y_b=yb,
        w_b=wb,
        h_b=_gripper_height(x, y, yaw, balls.tolist(), radius),
        d_z=d_z,
        theta_z=th_z,
        ball_in_view=seen is not None,
        d_c=d_c,
        theta_c=th_c,
        battery=battery,
    )


def grip_image_target(
    camera: PinholeCamera | None = None, radius: float = BALL_RADIUS
) -> np.ndarray:
    """(x_b, y_b, w_b) of a ball resting on the floor at the grip point.

    This is where a ball sits in the image when the paddles can close on it: the goal of
    "approach ball". On our camera mount (15 deg down, 0.27 m high) a gripped ball is
    centred horizontally but below the image centre.

    Examples
    --------
    >>> grip_image_target().round(3).tolist()
    [0.0, -0.543, 0.581]
    """
    camera = camera or PinholeCamera()
    pose = robot_camera_pose([0.0, 0.0, 0.0])
    c = np.array([[GRIP_POINT[0], GRIP_POINT[1], radius]])
    return camera.project_spheres(c, radius, pose)[0, :3]


def ray_visibility(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    robot_root: int,
    ball_geoms: np.ndarray,
    ball_positions: np.ndarray,
    cam_pos: np.ndarray,
):
    """An occlusion test for :func:`nearest_visible_ball` by ``mujoco.mj_ray``.

    The ray runs from the camera to the ball centre; the ball is visible when the first
    geom hit, skipping the observing robot's own geoms (root body ``robot_root``), is the
    ball's geom. Geoms with alpha 0 (hidden helpers) never block, as in MuJoCo.
    """
    geomid = np.zeros(1, dtype=np.int32)
    body_root = model.body_rootid
    geom_body = model.geom_bodyid

    def visible(j: int) -> bool:
        pnt = np.array(cam_pos, dtype=float)
        target = ball_positions[j]
        # Each own geom on the way costs up to two hits (in and out), so a ray through the
        # carriage and a paddle needs more than a handful of restarts.
        for _ in range(2 * model.ngeom + 1):
            vec = target - pnt
            dist = mujoco.mj_ray(model, data, pnt, vec, None, 1, robot_root, geomid)
            g = int(geomid[0])
            if dist < 0 or g < 0:
                return False
            if g == ball_geoms[j]:
                return True
            if body_root[geom_body[g]] != robot_root:
                return False
            pnt = pnt + vec * (dist + 1e-6)
        return False

    return visible
