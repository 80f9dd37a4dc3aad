"""The rendered camera + blob vision against the analytic pinhole camera (DESIGN.md §2).

The two must agree to 0.02 of the image width on at least 200 random poses with the ball
in view, and on which poses see no ball. Measured here (seed 1, 340 poses, 220 with the
ball in view): flags agree on 98 % of the poses; x_b, y_b, w_b of balls whole in the frame
agree within 0.019 of the image width (mean 0.003). Balls cut by the image border agree
less well (see below). The disagreements on "in view" are balls half hidden behind
another robot or the platform (the analytic camera tests only the ray to the centre), a
ball within half a pixel of the border, and one ball 0.5 m ahead that the analytic
camera misses because its occlusion ray runs out of skips through the robot's own
gripper geoms (``perception.ray_visibility`` allows 4 hits; each own geom costs 2).
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
import pytest

from sporadic.world import World, WorldConfig
from sporadic.world.camera_render import RenderedCamera

W, H = 160, 120


def _random_poses(world: World, rng: np.random.Generator):
    """Robot 0 facing roughly towards the ball, robot 1 anywhere (it may occlude)."""
    pc = np.asarray(world.config.platform_center)
    while True:
        x, y = rng.uniform(-4, 4, 2)
        yaw = rng.uniform(-np.pi, np.pi)
        dist = rng.uniform(0.33, 7.0)  # 0.33 m: just ahead of the gripper plate
        b = yaw + rng.uniform(-0.7, 0.7)
        bx, by = np.clip([x + dist * np.cos(b), y + dist * np.sin(b)], -4.8, 4.8)
        x2, y2 = rng.uniform(-4, 4, 2)
        if (
            np.max(np.abs([x - pc[0], y - pc[1]])) < 0.9
            or np.max(np.abs([bx - pc[0], by - pc[1]])) < 0.65
            or np.max(np.abs([x2 - pc[0], y2 - pc[1]])) < 0.9
            or np.hypot(x2 - x, y2 - y) < 0.7
            or np.hypot(x2 - bx, y2 - by) < 0.5
        ):
            continue
        yield [[x, y, yaw], [x2, y2, rng.uniform(-np.pi, np.pi)]], [[bx, by]]


def _in_image_widths(analytic, seen):
    """|difference| of (x_b, y_b, w_b) expressed as fractions of the image width."""
    return np.array(
        [
            abs(analytic.x_b - seen.x_b) * 0.5,
            abs(analytic.y_b - seen.y_b) * 0.5 * H / W,
            abs(analytic.w_b - seen.w_b),
        ]
    )


@pytest.fixture(scope="module")
def agreement():
    world = World(WorldConfig(n_robots=2, n_balls=1))
    rng = np.random.default_rng(1)
    rows = []
    n_in_view = 0
    with RenderedCamera(world, W, H) as cam:
        for robots, balls in _random_poses(world, rng):
            world.reset(robot_poses=robots, ball_positions=balls)
            a = world.perceive(0)
            v = cam.detect(0)
            whole = abs(a.x_b) + a.w_b < 1.0 and abs(a.y_b) + a.w_b * W / H < 1.0
            rows.append((a, v, whole))
            n_in_view += a.ball_in_view
            if n_in_view == 220:
                return rows


def test_rendered_and_analytic_cameras_agree_on_which_poses_see_a_ball(agreement):
    flags = np.array([(a.ball_in_view, v.ball_in_view) for a, v, _ in agreement])
    rate = float(np.mean(flags[:, 0] == flags[:, 1]))
    print(f"ball_in_view agreement: {rate:.3f} over {len(flags)} poses "
          f"({int(flags[:, 0].sum())} with the ball in view)")
    assert flags[:, 0].sum() >= 200
    assert rate >= 0.97


def test_rendered_and_analytic_cameras_agree_within_two_percent_of_the_width(agreement):
    both = [(a, v, whole) for a, v, whole in agreement if a.ball_in_view and v.ball_in_view]
    err = np.array([_in_image_widths(a, v) for a, v, whole in both if whole])
    print(f"whole-in-frame balls: n={len(err)}, max |dx|, |dy|, |dw| in image widths "
          f"{err.max(axis=0).round(4).tolist()}, mean {err.mean(axis=0).round(4).tolist()}")
    assert len(err) >= 200
    assert err.max() <= 0.02
    # balls cut by the image border: the vision completes them from a part of their
    # outline (as ellipses stretched like a pinhole camera stretches a sphere), the
    # analytic camera knows them whole and clips x_b to +-1; seen: up to 0.052 of the
    # width for a ball 0.4 m away, half out of the frame
    cut = np.array([_in_image_widths(a, v) for a, v, whole in both if not whole])
    if len(cut):
        print(f"border-cut balls: n={len(cut)}, max error {cut.max(axis=0).round(4).tolist()}")
        assert cut.max() <= 0.07


def test_ball_in_the_gripper_is_seen_through_the_gripper_by_vision():
    """With the robot's own body drawn (the real camera), vision rebuilds the cut ball."""
    world = World()
    world.reset(robot_poses=[[0.0, 0.0, 0.0]], ball_positions=[[0.33, 0.0]])
    with RenderedCamera(world, W, H, hide_own_body=False) as cam:
        a, v = world.perceive(0), cam.detect(0)
    assert a.ball_in_view and v.ball_in_view
    assert _in_image_widths(a, v).max() <= 0.02


def test_render_leaves_the_model_as_it_was_and_sizes_follow_the_horizontal_fov():
    world = World()
    fovy = world.model.cam_fovy.copy()
    rgba = world.model.geom_rgba.copy()
    with RenderedCamera(world, 64, 64) as cam:  # square image: fovy must widen to 60 deg
        img = cam.render(0)
        assert cam.fovy == pytest.approx(60.0)
    assert img.shape == (64, 64, 3) and img.dtype == np.uint8
    assert np.array_equal(world.model.cam_fovy, fovy)
    assert np.array_equal(world.model.geom_rgba, rgba)


def test_observation_replaces_only_the_image_fields():
    world = World()
    world.reset(robot_poses=[[0.0, 0.0, 0.0]], ball_positions=[[2.0, 0.3]])
    with RenderedCamera(world, W, H) as cam:
        o = cam.observation(0)
    a = world.perceive(0)
    assert o.ball_in_view
    assert (o.h_b, o.d_z, o.theta_z, o.battery) == (a.h_b, a.d_z, a.theta_z, a.battery)
    assert abs(o.x_b - a.x_b) < 0.04


def test_bad_arguments_raise_clear_errors():
    world = World()
    with pytest.raises(ValueError, match="width"):
        RenderedCamera(world, 4, 120)
    with RenderedCamera(world, W, H) as cam:
        with pytest.raises(ValueError, match="robot1_cam"):
            cam.render(1)
    with pytest.raises(ValueError, match="closed"):
        cam.render(0)
