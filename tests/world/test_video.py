"""Episode videos: live and replayed mp4s exist, have the right frame count and decode."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco
import numpy as np
import pytest

from sporadic.world import World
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
