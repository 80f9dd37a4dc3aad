"""The world part of `make demo`: a recorded, filmed, plotted scripted demonstration."""

from __future__ import annotations

import json
import math
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import imageio.v2 as imageio
import numpy as np
import pytest

from sporadic.experiments.world_demo import run_world_demo
from sporadic.world import Episode, read_video_frames


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("world_demo")
    return run_world_demo(out, seed=0, video_size=(160, 120), video_stride=3)


def test_demo_delivers_the_ball_and_labels_the_skills_in_task_order(demo):
    assert demo.delivered and not demo.tipped
    ep = Episode.load(demo.episode)
    assert len(ep) == demo.steps
    labels = [lab for lab in ep.labels[:, 0]]
    firsts = [labels.index(s) for s in ("approach_ball", "lift_ball", "approach_goal")]
    assert firsts == sorted(firsts)
    assert labels[-1] == ""  # the task is done: no skill runs
    assert ep.header["meta"] == {"seed": 0, "demonstrator": "ScriptedDemonstrator"}
    # the ball ends on the platform
    cx, cy = ep.header["world_config"]["platform_center"]
    assert np.hypot(ep.balls[-1, 0, 0] - cx, ep.balls[-1, 0, 1] - cy) < 0.5
    assert ep.balls[-1, 0, 2] > 0.3


def test_demo_writes_a_decodable_video_and_a_plot(demo):
    frames = read_video_frames(demo.video)
    assert frames.shape == (math.ceil(demo.steps / 3), 120, 160, 3)
    png = imageio.imread(demo.plot)
    assert png.ndim == 3 and png.shape[0] > 500
    summary = json.loads(demo.summary.read_text())
    assert summary["delivered"] is True and summary["steps"] == demo.steps
    assert set(summary["skill_seconds"]) == {"approach_ball", "lift_ball", "approach_goal"}


def test_demo_is_a_function_of_the_seed(tmp_path):
    a = run_world_demo(tmp_path / "a", seed=5, max_steps=40, video_size=(32, 32),
                       video_stride=40)
    b = run_world_demo(tmp_path / "b", seed=5, max_steps=40, video_size=(32, 32),
                       video_stride=40)
    ea, eb = Episode.load(a.episode), Episode.load(b.episode)
    assert np.array_equal(ea.qpos, eb.qpos) and np.array_equal(ea.labels, eb.labels)


def test_demo_rejects_bad_arguments(tmp_path):
    with pytest.raises(TypeError, match="seed must be an int"):
        run_world_demo(tmp_path, seed=1.5)
    with pytest.raises(ValueError, match="max_steps"):
        run_world_demo(tmp_path, seed=0, max_steps=0)
