"""Videos of the report: an observed episode with what was done and what was understood.

:func:`recognition_video` replays an observed demonstration (the episode recorded with
both robots) with a camera that follows the demonstrator, the observer's field of view
drawn on the floor, and a caption bar over every frame: the skill the demonstrator runs
(true) and the class the imitator's decoder gave that step (B, G or the missing link).
:func:`skill_captions` makes the true-skill captions of any recorded episode.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["CLASS_NAMES", "SKILL_NAMES", "recognition_video", "skill_captions"]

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
    return SKILL_NAMES.get(str(label), str(label).replace("_", " "))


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
