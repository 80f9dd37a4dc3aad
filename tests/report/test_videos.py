"""The caption bar of a live recording names the skill the agent runs at that frame."""

from types import SimpleNamespace

import numpy as np

from sporadic.report.videos import running_skill_caption


def test_the_caption_names_the_running_skill_and_the_skills_run_so_far():
    agent = SimpleNamespace(skill_names=["approach_ball", "approach_goal", "guided.gap1"],
                            current=None)
    world = SimpleNamespace(time=0.0)
    caption = running_skill_caption(agent)
    assert caption(world)[0] == "t   0.0 s   imitator runs: choosing"
    shown = []
    for t, skill in ((0.1, 0), (0.2, 0), (3.0, 2), (7.5, 1)):
        agent.current, world.time = SimpleNamespace(skill=skill), t
        shown.append(caption(world))
    assert shown[0] == ("t   0.1 s   imitator runs: approach ball", "skills: approach ball")
    assert shown[2][0] == "t   3.0 s   imitator runs: learned skill (guided.gap1)"
    assert shown[3] == ("t   7.5 s   imitator runs: approach goal",
                        "skills: approach ball -> learned skill (guided.gap1) -> approach goal")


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
