"""The fast perception path gives the very Observations of the implementation it replaced.

``_reference_perceive`` below is the previous ``World.perceive`` (numpy on every ball, a
``PinholeCamera`` method per step), kept verbatim as the oracle. States come from random
walks of the physics with several robots and balls, and from scripted states (a ball
gripped and lifted, balls behind the platform, robots in each other's way).
"""

import math

import mujoco
import numpy as np
import pytest

from sporadic.world import ACTUATOR_HIGH, ACTUATOR_LOW, Observation, World, WorldConfig
from sporadic.world.perception import (
    GRIP_POINT,
    GRIP_REACH,
    PinholeCamera,
    observation_from_poses,
    robot_camera_pose,
)

R = 0.11


# ----------------------------------------------------------------- the previous implementation
def _ref_to_camera(points, pos, mat):
    rel = (np.asarray(points, dtype=float) - np.asarray(pos, dtype=float)) @ np.asarray(
        mat, dtype=float
    ).reshape(3, 3)
    rel[:, 2] *= -1.0
    return rel


def _ref_sphere_kernel(c, r, tx, ty):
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


def _ref_nearest_visible_ball(camera, cam_pose, ball_positions, radius, visible=None):
    b = np.asarray(ball_positions, dtype=float).reshape(-1, 3)
    if b.shape[0] == 0:
        return None
    c = _ref_to_camera(b, *cam_pose)
    z = c[:, 2]
    front = z > radius
    inside = (
        front
        & (np.abs(c[:, 0]) <= camera.tan_half_x * z)
        & (np.abs(c[:, 1]) <= camera.tan_half_y * z)
    )
    idx = np.flatnonzero(inside)
    if idx.size == 0:
        return None
    if idx.size > 1:
        idx = idx[np.argsort(np.einsum("ij,ij->i", c[idx], c[idx]), kind="stable")]
    for j in idx:
        if visible is None or visible(int(j)):
            xyw = _ref_sphere_kernel(c[j : j + 1], radius, camera.tan_half_x, camera.tan_half_y)[0]
            return int(j), np.clip(xyw[:3], [-1.0, -1.0, 0.0], [1.0, 1.0, np.inf])
    return None


def _ref_gripper_height(robot_pose, ball_positions, radius):
    b = np.asarray(ball_positions, dtype=float).reshape(-1, 3)
    if b.shape[0] == 0:
        return 0.0
    x, y, yaw = (float(v) for v in robot_pose)
    c, s = math.cos(yaw), math.sin(yaw)
    gx = x + c * GRIP_POINT[0] - s * GRIP_POINT[1]
    gy = y + s * GRIP_POINT[0] + c * GRIP_POINT[1]
    d2 = (b[:, 0] - gx) ** 2 + (b[:, 1] - gy) ** 2
    k = int(np.argmin(d2))
    if d2[k] > GRIP_REACH**2:
        return 0.0
    return round(max(0.0, float(b[k, 2]) - radius), 12)


def _ref_range_bearing(robot_pose, target_xy):
    dx = float(target_xy[0]) - float(robot_pose[0])
    dy = float(target_xy[1]) - float(robot_pose[1])
    d = math.hypot(dx, dy)
    b = math.atan2(dy, dx) - float(robot_pose[2])
    b = (b + math.pi) % (2.0 * math.pi) - math.pi
    if b == -math.pi:
        b = math.pi
    return d, b


def _ref_ray_visibility(model, data, robot_root, ball_geoms, ball_positions, cam_pos):
    geomid = np.zeros(1, dtype=np.int32)
    body_root = model.body_rootid
    geom_body = model.geom_bodyid

    def visible(j):
        pnt = np.array(cam_pos, dtype=float)
        target = ball_positions[j]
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


def _reference_perceive(world, i):
    d = world.data
    c = world._cam[i]
    cam_pos = d.cam_xpos[c]
    cam_pose = (cam_pos, d.cam_xmat[c].reshape(3, 3))
    balls = world.ball_positions()
    visible = _ref_ray_visibility(
        world.model, d, int(world._robot_body[i]), world._ball_geom, balls, cam_pos
    )
    seen = _ref_nearest_visible_ball(PinholeCamera(), cam_pose, balls, R, visible)
    a = world._robot_qpos[i]
    q = d.qpos
    w, x, y, z = q[a + 3], q[a + 4], q[a + 5], q[a + 6]
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    pose = np.array([q[a], q[a + 1], yaw])
    d_z, th_z = _ref_range_bearing(pose, world.platform_center)
    d_c, th_c = _ref_range_bearing(pose, world.charger_center)
    h_b = _ref_gripper_height(pose, balls, R)
    xb, yb, wb = (0.0, 0.0, 0.0) if seen is None else (float(v) for v in seen[1])
    return Observation(
        x_b=xb, y_b=yb, w_b=wb, h_b=h_b, d_z=d_z, theta_z=th_z, ball_in_view=seen is not None,
        d_c=d_c, theta_c=th_c, battery=world.energy_drives[i].battery,
    )


# ----------------------------------------------------------------- the tests
def _assert_identical(a: Observation, b: Observation) -> None:
    # == on floats: bit for bit (up to the sign of zero), not approximately
    assert a.full_vector().tolist() == b.full_vector().tolist()
    assert a.ball_in_view == b.ball_in_view


def _random_walk_states(n_robots, n_balls, steps, seed):
    world = World(WorldConfig(n_robots=n_robots, n_balls=n_balls))
    world.reset(seed=seed)
    rng = np.random.default_rng(seed)
    # half the command range, each command held for 8 steps (turns that sweep the view)
    low, high = ACTUATOR_LOW * 0.5, ACTUATOR_HIGH * 0.5
    for k in range(steps):
        if k % 8 == 0:
            cmd = rng.uniform(low, high, size=(n_robots, 4))
        world.step(cmd)
        yield world


@pytest.mark.parametrize("n_robots,n_balls,seed", [(1, 5, 0), (3, 6, 1), (6, 10, 2)])
def test_perceive_equals_previous_implementation_on_random_walks(n_robots, n_balls, seed):
    n_seen = 0
    for world in _random_walk_states(n_robots, n_balls, 150, seed):
        for i in range(n_robots):
            ref = _reference_perceive(world, i)
            _assert_identical(world.perceive(i), ref)
            n_seen += ref.ball_in_view
    # the walk exercised the ball-in-view branch, not only "nothing seen"
    assert n_seen >= 20


def test_perceive_equals_previous_implementation_on_scripted_states():
    world = World(WorldConfig(n_robots=3, n_balls=4))
    states = [
        # ball straight ahead at the grip point, others behind the platform and far away
        dict(robot_poses=[[0.0, 0.0, 0.0], [-3.0, 2.0, -0.5], [2.0, -3.0, 2.0]],
             ball_positions=[[0.315, 0.0, R], [3.0, 4.0, R], [4.2, 4.2, R], [-4.0, 0.0, R]]),
        # robots in each other's line of sight to the balls, a ball on the platform
        dict(robot_poses=[[0.0, 0.0, 0.0], [1.0, 0.0, math.pi], [2.0, 0.05, 0.0]],
             ball_positions=[[3.0, 0.0, R], [1.5, 0.5, R], [3.0, 3.0, 0.41], [-1.0, 0.0, R]]),
        # two balls at the same distance (the sort's tie) and a robot facing -pi exactly
        dict(robot_poses=[[0.0, 0.0, 0.0], [-2.0, -2.0, -math.pi], [-4.0, 3.0, 1.0]],
             ball_positions=[[2.0, 0.5], [2.0, -0.5], [-3.0, -2.0], [-4.0, 4.0]]),
    ]
    for st in states:
        world.reset(seed=0, **st)
        for i in range(3):
            _assert_identical(world.perceive(i), _reference_perceive(world, i))
    # a gripped, lifted ball (h_b > 0) seen by its own robot and by the others
    world.reset(seed=0, robot_poses=[[0.0, 0.0, 0.0], [2.0, 0.0, math.pi], [0.0, 2.0, -1.5]],
                ball_positions=[[0.4, 0.0, R], [3.0, 3.0, 0.41], [-3.0, 3.0, R], [1.0, -1.0, R]])
    for k in range(40):
        world.step([[0.05 if k < 8 else 0.0, 0.0, 1.0 if k < 10 else 0.0,
                     0.0 if k < 20 else 0.4], [0.0] * 4, [0.0] * 4])
        for i in range(3):
            _assert_identical(world.perceive(i), _reference_perceive(world, i))
    assert world.perceive(0).h_b > 0.2


def test_observation_from_poses_equals_previous_implementation():
    rng = np.random.default_rng(5)
    cam = PinholeCamera()
    n_seen = 0
    for _ in range(400):
        pose = np.array([*rng.uniform(-2, 2, 2), rng.uniform(-math.pi, math.pi)])
        k = int(rng.integers(0, 6))
        balls = np.column_stack([rng.uniform(-4, 4, (k, 2)), rng.uniform(R, 0.6, k)])
        cam_pose = robot_camera_pose(pose)
        seen = _ref_nearest_visible_ball(cam, cam_pose, balls, R)
        d_z, th_z = _ref_range_bearing(pose, [3.0, 3.0])
        d_c, th_c = _ref_range_bearing(pose, [-3.5, -3.5])
        xb, yb, wb = (0.0, 0.0, 0.0) if seen is None else (float(v) for v in seen[1])
        ref = Observation(xb, yb, wb, _ref_gripper_height(pose, balls, R), d_z, th_z,
                          seen is not None, d_c, th_c, 0.5)
        got = observation_from_poses(pose, balls, platform_center=[3.0, 3.0],
                                     charger_center=[-3.5, -3.5], battery=0.5)
        _assert_identical(got, ref)
        n_seen += ref.ball_in_view
    assert n_seen >= 40
