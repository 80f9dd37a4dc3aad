"""Episode videos: live and replayed mp4s exist, have the right frame count and decode."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco
import numpy as np
import pytest

from sporadic.world import World, WorldConfig
from sporadic.world.recording import EpisodeRecorder
from sporadic.world.video import VideoRecorder, read_video_frames, render_episode_video

CMD = np.array([[0.8, 0.4, 1.0, 0.0]])


def test_live_video_has_one_frame_per_capture(tmp_path):
    world = World()
    world.reset(seed=0)
    with VideoRecorder(world, tmp_path / "live.mp4", width=160, height=120) as video:
        for _ in range(9):
            world.step(CMD)
            video.capture()
    frames = read_video_frames(tmp_path / "live.mp4")
    assert frames.shape == (9, 120, 160, 3)
    assert frames.std() > 5.0  # a picture, not a blank frame


def test_replayed_video_matches_the_live_frames(tmp_path):
    world = World()
    world.reset(seed=1)
    rec = EpisodeRecorder()
    live = []
    with VideoRecorder(world, tmp_path / "live.mp4", width=160, height=120) as video:
        for _ in range(6):
            world.step(CMD)
            rec.record(world, CMD)
            live.append(video.capture())
    ep = rec.episode()
    state = world.data.qpos.copy()
    path = render_episode_video(ep, world, tmp_path / "replay.mp4", width=160, height=120)
    assert np.array_equal(world.data.qpos, state)  # replay uses its own MjData
    frames = read_video_frames(path)
    assert frames.shape == (6, 120, 160, 3)
    # same states, same pictures: only the codec's loss separates them
    assert np.abs(frames.astype(int) - np.array(live, dtype=int)).mean() < 4.0
    strided = read_video_frames(
        render_episode_video(ep, world.model, tmp_path / "s.mp4", width=160, height=120,
                             stride=4)
    )
    assert strided.shape[0] == 2  # steps 0 and 4


def test_bad_video_arguments_raise_clear_errors(tmp_path):
    world = World()
    with pytest.raises(ValueError, match="even"):
        VideoRecorder(world, tmp_path / "x.mp4", width=161, height=120)
    with pytest.raises(ValueError, match="camera 'nope' not in the model"):
        VideoRecorder(world, tmp_path / "x.mp4", camera="nope", width=160, height=120)
    rec = EpisodeRecorder()
    world.step(CMD)
    rec.record(world, CMD)
    other = mujoco.MjModel.from_xml_string("<mujoco><worldbody/></mujoco>")
    with pytest.raises(ValueError, match="nq"):
        render_episode_video(rec.episode(), other, tmp_path / "y.mp4")
    with pytest.raises(FileNotFoundError):
        read_video_frames(tmp_path / "missing.mp4")


# ----------------------------------------------------------------------------- what a person sees


def _project(cam, points, width, height):
    """Pixel coordinates of world points through an OpenGL camera of the scene (pinhole)."""
    fwd, up = np.asarray(cam.forward), np.asarray(cam.up)
    right = np.cross(fwd, up)
    rel = np.asarray(points) - np.asarray(cam.pos)
    z = rel @ fwd
    assert np.all(z > cam.frustum_near), "a point is behind the camera"
    f = 0.5 * height / (cam.frustum_top / cam.frustum_near)  # px per unit of x/z, y/z
    return np.column_stack([0.5 * width + f * (rel @ right) / z, 0.5 * height - f * (rel @ up) / z])


def _box_corners(model, data, geoms):
    out = []
    for g in geoms:
        centre, half = model.geom_aabb[g, :3], model.geom_aabb[g, 3:]
        signs = np.array(np.meshgrid(*[[-1, 1]] * 3)).T.reshape(-1, 3)
        local = centre + signs * half
        out.append(data.geom_xpos[g] + local @ data.geom_xmat[g].reshape(3, 3).T)
    return np.concatenate(out)


def _diameter(points):
    """Largest distance between two of the points (px)."""
    from scipy.spatial import ConvexHull
    from scipy.spatial.distance import pdist

    hull = points[ConvexHull(points).vertices]
    return float(pdist(hull).max())


def test_follow_camera_shows_the_robot_at_least_40_px_long_on_640x480(tmp_path):
    """At the camera's farthest (the ball 5 m away) and whichever way the robot turns under
    it, the robot's chassis projects to >= 40 px, and the rendered frame agrees: the pixels
    of the robot's geoms span at least the chassis and at most all its geoms' boxes."""
    from sporadic.world.video import FollowCamera, _make_renderer, _Rig

    world = World()
    model, data = world.model, world.data
    robot = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "robot0")
    mine = [g for g in range(model.ngeom)
            if model.body_rootid[model.geom_bodyid[g]] == robot and model.geom_rgba[g, 3] > 0
            and model.geom_group[g] < 3]
    chassis = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, n)
               for n in ("robot0_chassis", "robot0_top")]
    camera = FollowCamera(robot=0)
    rig = _Rig(model, camera, None)
    width, height = 640, 480
    renderer = _make_renderer(model, width, height)
    renderer.enable_segmentation_rendering()
    sizes = []
    try:
        for k, yaw in enumerate(np.radians(np.arange(0, 360, 30))):
            # the camera's azimuth is fixed at the first frame; the robot then turns under it
            world.reset(seed=0, robot_poses=[[-1.0, -2.5, yaw]], ball_positions=[[4.0, -2.5]])
            for _ in range(40 if k == 0 else 1):  # the first frame settles the smoothing
                rig.aim(data)
            assert abs(rig._state[1] - camera.distance[1]) < 1e-6  # at its farthest
            renderer.update_scene(data, camera=rig.camera)
            seg = renderer.render()
            cam = renderer.scene.camera[0]
            mask = (seg[..., 1] == mujoco.mjtObj.mjOBJ_GEOM) & np.isin(seg[..., 0], mine)
            ys, xs = np.nonzero(mask)
            rendered = _diameter(np.column_stack([xs, ys]).astype(float))
            low = _diameter(_project(cam, _box_corners(model, data, chassis), width, height))
            high = _diameter(_project(cam, _box_corners(model, data, mine), width, height))
            assert low >= 40.0, (np.degrees(yaw), low)
            assert low - 3.0 <= rendered <= high + 3.0, (np.degrees(yaw), low, rendered, high)
            sizes.append((low, rendered, high))
    finally:
        renderer.close()
    assert min(s[0] for s in sizes) >= 40.0


def _frames_without_and_with(world, tmp_path, fov):
    """One frame of the world's state filmed without and with ``fov`` drawn."""
    frames = []
    for k, view in enumerate((None, fov)):
        with VideoRecorder(world, tmp_path / f"{k}.mp4", width=320, height=240,
                           fov=view) as video:
            frames.append(video.capture())
    return frames


def test_recognition_video_draws_the_field_of_view_and_captions(tmp_path):
    """The observer's cone tints the floor in front of it (and only there), and the caption
    bar sits over the top of every frame."""
    from sporadic.world.video import FieldOfView, caption_frame

    world = World(WorldConfig(n_robots=2, n_balls=1))
    world.reset(seed=0, robot_poses=[[0.0, -2.0, 0.0], [-3.0, -2.0, 0.0]],
                ball_positions=[[1.5, -2.0]])
    a, b = _frames_without_and_with(world, tmp_path, FieldOfView(robot=1, range=6.0))
    tinted = np.abs(a.astype(int) - b.astype(int)).sum(axis=2) > 20
    assert tinted.mean() > 0.05  # robot 1 looks along +x, through robot 0 and the ball
    # robot 1 faces the other way: nothing of its cone is in the picture
    world.reset(seed=0, robot_poses=[[0.0, -2.0, 0.0], [-3.0, -2.0, np.pi]],
                ball_positions=[[1.5, -2.0]])
    c, d = _frames_without_and_with(world, tmp_path, FieldOfView(robot=1, range=2.0))
    assert (np.abs(c.astype(int) - d.astype(int)).sum(axis=2) > 20).mean() < 0.01
    bar = caption_frame(a, ("true: lift ball", "recognised: missing link"))
    assert bar[:20].mean() < 80 and np.array_equal(bar[40:], a[40:])
