import math

import numpy as np
import pytest

from sporadic.world import (
    OBS_FIELDS,
    Observation,
    PinholeCamera,
    World,
    WorldConfig,
    grip_image_target,
    observation_from_poses,
    robot_camera_pose,
)
from sporadic.world._mjcf import BALL_RADIUS, CAMERA_HEIGHT, CAMERA_PITCH, CAMERA_POS, CAMERA_WIDTH

R = BALL_RADIUS
TX = math.tan(math.radians(30.0))
TY = TX * CAMERA_HEIGHT / CAMERA_WIDTH


@pytest.fixture(scope="module")
def world():
    return World()


@pytest.fixture(scope="module")
def world2():
    return World(WorldConfig(n_robots=2, n_balls=2))


def _hand_projection(d):
    """Ball on the floor straight ahead at ground distance d from the camera post."""
    p = math.radians(CAMERA_PITCH)
    dz = R - CAMERA_POS[2]
    depth = d * math.cos(p) - dz * math.sin(p)
    up = d * math.sin(p) + dz * math.cos(p)
    den = depth**2 - R**2
    return up * depth / den / TY, R * math.sqrt(depth**2 - R**2) / den / TX


def test_mujoco_fovy_is_the_60_degree_horizontal_fov(world):
    cam = PinholeCamera()
    assert world.model.cam_fovy[world.model.camera("robot0_cam").id] == pytest.approx(cam.fovy)
    assert 2 * math.degrees(math.atan(cam.tan_half_y * CAMERA_WIDTH / CAMERA_HEIGHT)) == (
        pytest.approx(60.0)
    )


def test_analytic_camera_pose_matches_mujoco_camera(world):
    world.reset(robot_poses=[[1.0, -2.0, 0.8]], ball_positions=[[3.0, -3.5]])
    pos, mat = world.camera_pose(0)
    apos, amat = robot_camera_pose(world.robot_pose(0))
    assert pos == pytest.approx(apos, abs=2e-3)
    assert mat == pytest.approx(amat, abs=2e-3)


@pytest.mark.parametrize("d", [1.0, 2.5, 6.0])
def test_ball_straight_ahead_matches_hand_computation(world, d):
    world.reset(robot_poses=[[-3.0, -3.0, 0.0]], ball_positions=[[-3.0 + d, -3.0]])
    o = world.perceive(0)
    y, w = _hand_projection(d)
    assert o.ball_in_view
    assert o.x_b == pytest.approx(0.0, abs=1e-3)
    assert o.y_b == pytest.approx(y, abs=2e-3)
    assert o.w_b == pytest.approx(w, abs=2e-3)
    assert o.h_b == 0.0


def test_ball_to_the_left_has_negative_x_and_outside_fov_is_not_seen(world):
    world.reset(
        robot_poses=[[-3.0, -3.0, 0.0]],
        ball_positions=[[-3 + 3 * math.cos(0.4), -3 + 3 * math.sin(0.4)]],
    )
    o = world.perceive(0)
    assert o.ball_in_view and o.x_b < -0.5
    world.reset(
        robot_poses=[[-3.0, -3.0, 0.0]],
        ball_positions=[[-3 + 3 * math.cos(0.7), -3 + 3 * math.sin(0.7)]],
    )
    o = world.perceive(0)
    assert not o.ball_in_view
    assert (o.x_b, o.y_b, o.w_b) == (0.0, 0.0, 0.0)
    assert np.all(np.isfinite(o.vector()))


def test_platform_occludes_a_ball_behind_it(world):
    cx, cy = world.platform_center
    world.reset(robot_poses=[[cx - 2.5, cy, 0.0]], ball_positions=[[cx + 1.0, cy]])
    assert not world.perceive(0).ball_in_view
    world.reset(robot_poses=[[cx - 2.5, cy - 1.5, 0.0]], ball_positions=[[cx + 1.0, cy - 1.5]])
    assert world.perceive(0).ball_in_view


def test_nearest_visible_ball_is_chosen_and_other_robots_occlude(world2):
    world2.reset(
        robot_poses=[[-3.0, -3.0, 0.0], [3.0, -3.0, 0.0]],
        ball_positions=[[-1.0, -3.0], [0.0, -3.0]],
    )
    o = world2.perceive(0)
    y, w = _hand_projection(2.0)
    assert o.w_b == pytest.approx(w, abs=2e-3)
    # robot 1 parked between robot 0 and the only remaining ball in view
    world2.reset(
        robot_poses=[[-3.0, -3.0, 0.0], [-1.5, -3.0, 1.57]],
        ball_positions=[[0.5, -3.0], [-3.0, 3.0]],
    )
    assert not world2.perceive(0).ball_in_view


def test_own_lifted_gripper_does_not_occlude(world):
    world.reset(robot_poses=[[-3.0, -3.0, 0.0]], ball_positions=[[0.0, -3.0]])
    for _ in range(20):
        world.step(np.array([[0.0, 0.0, 1.0, 0.2]]))
    o = world.perceive(0)
    assert o.ball_in_view
    assert o.x_b == pytest.approx(0.0, abs=2e-3)


def test_platform_and_charger_range_and_bearing(world):
    world.reset(robot_poses=[[0.0, 0.0, math.pi / 2]], ball_positions=[[-2.0, 2.0]])
    o = world.perceive(0)
    px, py = world.platform_center
    assert o.d_z == pytest.approx(math.hypot(px, py))
    assert o.theta_z == pytest.approx(math.atan2(py, px) - math.pi / 2)
    cx, cy = world.charger_center
    assert o.d_c == pytest.approx(math.hypot(cx, cy))
    expected = (math.atan2(cy, cx) - math.pi / 2 + math.pi) % (2 * math.pi) - math.pi
    assert o.theta_c == pytest.approx(expected)
    assert o.battery == 1.0


def test_gripped_ball_image_target(world):
    world.reset(robot_poses=[[0.0, 0.0, 0.0]], ball_positions=[[0.316, 0.0]])
    o = world.perceive(0)
    x, y, w = grip_image_target()
    assert o.x_b == pytest.approx(x, abs=1e-3)
    assert o.y_b == pytest.approx(y, abs=0.005)
    assert o.w_b == pytest.approx(w, abs=0.005)


def test_observation_from_poses_equals_perceive_when_unoccluded(world):
    world.reset(seed=3)
    a = world.perceive(0)
    b = observation_from_poses(
        world.robot_pose(0),
        world.ball_positions(),
        platform_center=world.platform_center,
        charger_center=world.charger_center,
        battery=a.battery,
    )
    assert a.ball_in_view == b.ball_in_view
    assert a.full_vector() == pytest.approx(b.full_vector(), abs=2e-3)


def test_pinhole_project_and_pixels():
    cam = PinholeCamera(160, 120)
    pose = (np.zeros(3), np.array([[0, 0, -1], [-1, 0, 0], [0, 1, 0]], float))  # looks along +x
    pts = np.array([[2.0, -2 * TX, 0.0], [2.0, 0.0, 2 * TY], [-1.0, 0.0, 0.0]])
    uv = cam.project(pts, pose)
    assert uv[0] == pytest.approx([1.0, 0.0])
    assert uv[1] == pytest.approx([0.0, 1.0])
    assert np.all(np.isinf(uv[2]))
    assert cam.in_view(pts, pose).tolist() == [True, True, False]
    assert cam.to_pixels(uv[:2]).tolist() == [[160.0, 60.0], [80.0, 0.0]]
    # a sphere on the axis: width = 2 f r / sqrt(z^2 - r^2)
    xywd = cam.project_spheres(np.array([[3.0, 0.0, 0.0]]), 0.5, pose)[0]
    assert xywd[2] == pytest.approx(0.5 / math.sqrt(9 - 0.25) / TX)


def test_observation_vector_order():
    o = Observation(0.1, 0.2, 0.3, 0.4, 0.5, 0.6, True, 1.0, 2.0, 0.9)
    assert o.vector().tolist() == [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]
    assert OBS_FIELDS == ("x_b", "y_b", "w_b", "h_b", "d_z", "theta_z")
