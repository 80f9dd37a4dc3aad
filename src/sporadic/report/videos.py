"""Videos of the report: an observed episode with what was done and what was understood.

:func:`recognition_video` replays an observed demonstration (the episode recorded with
both robots) with a camera that follows the demonstrator, the observer's field of view
drawn on the floor, and a caption bar over every frame: the skill the demonstrator runs
(true) and the class the imitator's decoder gave that step (B, G or the missing link).
:func:`skill_captions` makes the true-skill captions of any recorded episode, and
:func:`running_skill_caption` the caption of a live recording (``VideoRecorder(...,
caption=...)``): the skill an agent is running at each frame, as in the delivery video.

:func:`poster_png` is the poster a report shows before a video plays: its first meaningful
frame (the first of its first :data:`POSTER_FRAMES` frames that is not blank, i.e. whose grey
levels spread by at least :data:`BLANK_STD`; else the most detailed of them) as PNG bytes.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from sporadic.strategy import Agent

__all__ = ["CLASS_NAMES", "SKILL_NAMES", "poster_png", "recognition_video",
           "running_skill_caption", "skill_captions"]

POSTER_FRAMES = 30
"""Frames of a video searched for its poster (3 s at 10 frames per second)."""

BLANK_STD = 12.0
"""Standard deviation of the grey levels (0-255) below which a frame counts as blank."""

SKILL_NAMES = {
    "approach_ball": "approach ball",
    "lift_ball": "lift ball",
    "approach_goal": "approach goal",
    "push_ball": "push ball",
    "": "done",
}
"""How a demonstrator's skill label reads in a caption."""

CLASS_NAMES = {"B": "approach ball (B)", "G": "approach goal (G)", "link": "missing link"}
"""How a recognised class reads in a caption."""


def _skill(label: Any) -> str:
    name = str(label)
    if name in SKILL_NAMES:
        return SKILL_NAMES[name]
    if name.startswith(("learned", "guided")):  # learned from a missing link: learned_h_b
        return f"learned skill ({name})"
    return name.replace("_", " ")


def running_skill_caption(agent: Agent, who: str = "imitator") -> Any:
    """``caption(world)`` of a :class:`~sporadic.world.VideoRecorder` filming ``agent``.

    The caption bar reads the time and the skill the agent is running at that frame (its
    ``current`` run), and on the right the skills run so far in the recording.

    Examples
    --------
    ::

        with VideoRecorder(agent.world, path, caption=running_skill_caption(agent)) as video:
            delivery_trials(agent, 1, on_step=lambda w: video.capture())
    """
    seen: list[str] = []

    def caption(world: Any) -> tuple[str, str]:
        run = getattr(agent, "current", None)
        name = _skill(agent.skill_names[run.skill]) if run is not None else "choosing"
        if run is not None and (not seen or seen[-1] != name):
            seen.append(name)
        done = " -> ".join(seen[-3:])
        return (f"t {world.time:5.1f} s   {who} runs: {name}",
                f"skills: {'... -> ' if len(seen) > 3 else ''}{done}")

    return caption


def poster_png(path: str | os.PathLike[str]) -> bytes:
    """The poster of the video at ``path``: its first meaningful frame, PNG (module docstring)."""
    import io

    from PIL import Image

    from sporadic.world.video import read_video_frames

    frames = read_video_frames(path, max_frames=POSTER_FRAMES)
    if not len(frames):
        raise ValueError(f"video {path} has no frames")
    grey = frames.astype(np.float32).mean(axis=3)
    spread = grey.reshape(len(frames), -1).std(axis=1)
    ok = np.flatnonzero(spread >= BLANK_STD)
    k = int(ok[0]) if ok.size else int(np.argmax(spread))
    buf = io.BytesIO()
    Image.fromarray(frames[k]).save(buf, format="PNG", optimize=True)
    return buf.getvalue()


def skill_captions(episode: Any, robot: int = 0, who: str = "skill") -> list[str]:
    """Caption of every step of ``episode``: time and robot ``robot``'s true skill."""
    labels = episode.labels[:, robot]
    return [f"t {t:5.1f} s   {who}: {_skill(lab)}" for t, lab in zip(episode.times, labels,
                                                                     strict=True)]


def recognition_video(
    episode: Any,
    recognised: Sequence[str] | np.ndarray,
    path: str | os.PathLike[str],
    *,
    demonstrator: int = 0,
    observer: int = 1,
    fov: float | None = None,
    view_range: float = 8.0,
    decoder: str = "viterbi",
    size: tuple[int, int] = (640, 480),
) -> Path:
    """Film an observed demonstration with the true and the recognised skill of each step.

    Parameters
    ----------
    episode : Episode
        The recording of the demonstration, with both robots.
    recognised : sequence of str
        The decoder's class of every step t -> t+1 (``B``, ``G`` or ``link``), T - 1 of them.
    path : path
        The ``.mp4`` to write.
    demonstrator, observer : int
        Robot indices in the episode.
    fov : float, optional
        The observer's field of view (rad); default its camera's 60 degrees.
    view_range : float
        How far (m) the drawn field of view reaches.
    decoder : str
        Named in the caption.
    size : (int, int)
        Width and height of the frames.

    Returns
    -------
    Path
    """
    from sporadic.world import World
    from sporadic.world.video import FieldOfView, FollowCamera, render_episode_video

    classes = list(recognised)
    n = len(episode)
    if len(classes) not in (n - 1, n):
        raise ValueError(f"recognised has {len(classes)} classes for an episode of {n} steps; "
                         "give one per step t -> t+1")
    labels = episode.labels[:, demonstrator]

    def caption(k: int) -> tuple[str, str]:
        seen = classes[min(k, len(classes) - 1)] if classes else ""
        return (f"t {episode.times[k]:5.1f} s   true skill: {_skill(labels[k])}",
                f"recognised ({decoder}): {CLASS_NAMES.get(str(seen), str(seen))}")

    world = World(episode.world_config())
    view = FieldOfView(robot=observer, range=view_range,
                       **({} if fov is None else {"fov": float(fov)}))
    return render_episode_video(episode, world, path, camera=FollowCamera(robot=demonstrator),
                                width=size[0], height=size[1], fov=view, captions=caption)


def recognised_classes(path: str | os.PathLike[str]) -> Mapping[str, list[str]]:
    """Decoder -> classes of every step, as ``run_paper_demo`` writes them (JSON)."""
    import json

    with Path(path).open(encoding="utf-8") as fh:
        return json.load(fh)
