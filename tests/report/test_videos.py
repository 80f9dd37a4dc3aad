"""The caption bar of a live recording names the skill the agent runs at that frame."""

import re
from types import SimpleNamespace

import numpy as np
import pytest

from sporadic.report.videos import running_skill_caption
from sporadic.world.video import FieldOfView, FollowCamera


def test_the_caption_names_the_running_skill_and_the_skills_run_so_far():
    agent = SimpleNamespace(skill_names=["approach_ball", "approach_goal", "learned_h_b"],
                            current=None)
    world = SimpleNamespace(time=0.0)
    caption = running_skill_caption(agent)
    assert caption(world)[0] == "t   0.0 s   imitator runs: choosing"
    shown = []
    for t, skill in ((0.1, 0), (0.2, 0), (3.0, 2), (7.5, 1)):
        agent.current, world.time = SimpleNamespace(skill=skill), t
        shown.append(caption(world))
    assert shown[0] == ("t   0.1 s   imitator runs: approach ball", "skills: approach ball")
    assert shown[2][0] == "t   3.0 s   imitator runs: learned skill (learned_h_b)"
    assert shown[3] == ("t   7.5 s   imitator runs: approach goal",
                        "skills: approach ball -> learned skill (learned_h_b) -> approach goal")


def test_a_recorder_draws_the_running_skill_caption_over_its_frames(tmp_path):
    from sporadic.world import VideoRecorder, World

    world = World()
    agent = SimpleNamespace(skill_names=["approach_ball"], current=SimpleNamespace(skill=0))
    with VideoRecorder(world, tmp_path / "a.mp4", width=160, height=120) as plain:
        bare = plain.capture()
    with VideoRecorder(world, tmp_path / "b.mp4", width=160, height=120,
                       caption=running_skill_caption(agent)) as video:
        framed = video.capture()
    changed = np.abs(framed.astype(int) - bare.astype(int)).sum(axis=2) > 30
    rows = np.flatnonzero(changed.any(axis=1))
    assert rows.size and rows.max() < 40  # a bar at the top, the scene below untouched


@pytest.mark.parametrize(("make", "needle"), [
    (lambda: FollowCamera(distance=(3.0, 2.0)), "near <= far, got (3.0, 2.0)"),
    (lambda: FollowCamera(smoothing=1.0), "smoothing must be in [0, 1), got 1.0"),
    (lambda: FollowCamera(elevation=90.0), "elevation must be in (0, 90) degrees, got 90.0"),
    (lambda: FieldOfView(fov=4.0), "fov must be in (0, pi) rad, got 4.0"),
    (lambda: FieldOfView(range=0.0), "range must be > 0 m, got 0.0"),
])
def test_bad_camera_and_field_of_view_name_the_rule_and_the_value(make, needle):
    with pytest.raises(ValueError, match=re.escape(needle)):
        make()
