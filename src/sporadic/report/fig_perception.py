"""The demonstrator's perception over one episode, its true skill shaded behind (a PNG).

:func:`plot_perception` draws o = (x_b, y_b, w_b, h_b, d_z, theta_z) of one robot of a
recorded :class:`~sporadic.world.Episode` against time, one panel per field, with the
skill that produced each step as coloured bands and the no-ball-in-view steps marked.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from sporadic.world import Episode

__all__ = ["SKILL_COLOURS", "plot_perception"]

SKILL_COLOURS = {
    "approach_ball": "#9ecae1",
    "lift_ball": "#fdae6b",
    "approach_goal": "#a1d99b",
}
"""Shading of each ground-truth skill in the perception plot."""


def _spans(labels: np.ndarray) -> list[tuple[int, int, str]]:
    """Maximal runs ``(start, stop, label)`` of equal labels."""
    out: list[tuple[int, int, str]] = []
    start = 0
    for k in range(1, len(labels) + 1):
        if k == len(labels) or labels[k] != labels[start]:
            out.append((start, k, str(labels[start])))
            start = k
    return out


def plot_perception(episode: Episode, path: str | os.PathLike[str], robot: int = 0) -> Path:
    """Plot robot ``robot``'s perception over time with the true skill shaded; PNG.

    Parameters
    ----------
    episode : Episode
        A recording.
    path : str or PathLike
        Output ``.png`` file, written atomically.
    robot : int
        Which robot's perception.

    Returns
    -------
    Path
    """
    from matplotlib.patches import Patch

    from sporadic.report._plot import pyplot, save_png

    plt = pyplot()

    fields = episode.header.get("obs_fields", ["x_b", "y_b", "w_b", "h_b", "d_z", "theta_z"])
    units = {"h_b": "m", "d_z": "m", "theta_z": "rad"}
    t = episode.times
    labels = episode.labels[:, robot]
    spans = _spans(labels)
    no_ball = ~episode.ball_in_view[:, robot]
    fig, axes = plt.subplots(len(fields), 1, figsize=(9, 1.6 * len(fields)), sharex=True)
    dt = float(episode.header.get("control_dt", 0.1))
    for k, (ax, name) in enumerate(zip(axes, fields, strict=True)):
        for a, b, lab in spans:
            if lab in SKILL_COLOURS:
                ax.axvspan(t[a] - dt, t[b - 1], color=SKILL_COLOURS[lab], alpha=0.6, lw=0)
        y = episode.obs[:, robot, k]
        ax.plot(t, y, color="k", lw=1.0)
        if k < 3 and no_ball.any():
            ax.plot(t[no_ball], y[no_ball], "|", color="#d62728", ms=4)
        unit = units.get(name)
        ax.set_ylabel(f"{name} ({unit})" if unit else name)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time (s)")
    handles = [Patch(color=c, alpha=0.6, label=n) for n, c in SKILL_COLOURS.items()]
    handles.append(plt.Line2D([], [], marker="|", ls="", color="#d62728", label="no ball in view"))
    fig.suptitle("perception o of the demonstrator, true skill shaded", y=0.995)
    fig.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, 0.97), ncol=4,
               frameon=False, fontsize=8)
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 0.95))
    return save_png(fig, path, dpi=110)
