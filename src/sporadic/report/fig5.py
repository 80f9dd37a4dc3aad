"""Fig. 5 of the paper: what the imitator understood of the demonstrator, over time.

One row for the demonstrator's true skills, then one row per decoder with the imitator's
understanding: B (its approach ball), G (its approach goal) and the missing links (light),
like the paper's Fig. 5 (dark areas understood, the light area between them the missing
link). Drawn from a real run (:func:`sporadic.experiments.paper.run_paper_demo`).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from sporadic.imitation.recognize import Recognition

__all__ = ["CLASS_COLOURS", "plot_fig5", "timeline_spans"]

CLASS_COLOURS = {
    "approach_ball": "#08519c",
    "lift_ball": "#fd8d3c",
    "approach_goal": "#006d2c",
    "push_ball": "#41ab5d",
    "B": "#08519c",
    "G": "#006d2c",
    "missing link": "#fdd0a2",
}
"""Colour of each true skill and each recognised class."""

_SHORT = {"approach_ball": "B", "approach_goal": "G"}


def timeline_spans(labels) -> list[tuple[int, int, str]]:
    """Maximal runs ``(start, stop, label)`` of equal labels.

    Examples
    --------
    >>> timeline_spans(["a", "a", "b", "b", "b", "a"])
    [(0, 2, 'a'), (2, 5, 'b'), (5, 6, 'a')]
    """
    lab = [str(x) for x in labels]
    out: list[tuple[int, int, str]] = []
    start = 0
    for k in range(1, len(lab) + 1):
        if k == len(lab) or lab[k] != lab[start]:
            out.append((start, k, lab[start]))
            start = k
    return out


def _recognised(rec: Recognition) -> list[str]:
    names = rec.label_names()
    return [_SHORT.get(n, n) for n in names]


def plot_fig5(
    true_labels,
    recognitions: Mapping[str, Recognition],
    path: str | os.PathLike[str],
    *,
    dt: float = 0.1,
    title: str | None = None,
) -> Path:
    """Draw the timeline of true skills against the recognitions; write a PNG atomically.

    Parameters
    ----------
    true_labels : sequence of str, length T
        The demonstrator's true skill per observation (the skill that produced it).
    recognitions : mapping of str to Recognition
        Decoder name -> its :class:`~sporadic.imitation.Recognition` of the same T
        observations.
    path : path
        Output ``.png``.
    dt : float
        Seconds per observation (the x axis is time).
    title : str, optional
        Figure title.

    Returns
    -------
    Path
    """
    from matplotlib.patches import Patch

    from sporadic.report._plot import pyplot, save_png

    plt = pyplot()
    truth = [str(x) or "idle" for x in true_labels]
    T = len(truth)
    for name, rec in recognitions.items():
        if len(rec.labels) != T:
            raise ValueError(
                f"recognition {name!r} has {len(rec.labels)} labels but true_labels has {T}"
            )
    # the label of observation t+1 is the skill of step t: shift the truth to steps
    step_truth = truth[1:] + truth[-1:]
    rows = [("demonstrator (truth)", step_truth)]
    rows += [(f"imitator: {name}", _recognised(rec)) for name, rec in recognitions.items()]
    fig, ax = plt.subplots(figsize=(10, 0.9 + 0.7 * len(rows)))
    for i, (_, labs) in enumerate(rows):
        y = len(rows) - 1 - i
        for a, b, lab in timeline_spans(labs):
            colour = CLASS_COLOURS.get(lab, "#bdbdbd")
            ax.add_patch(plt.Rectangle((a * dt, y + 0.1), (b - a) * dt, 0.8, color=colour, lw=0))
            if (b - a) * dt > 0.06 * T * dt:
                text = {"approach_ball": "approach ball", "lift_ball": "lift",
                        "approach_goal": "approach goal", "push_ball": "push"}.get(lab, lab)
                dark = lab not in ("missing link", "lift_ball")
                ax.text((a + b) / 2 * dt, y + 0.5, text, ha="center", va="center", fontsize=9,
                        color="white" if dark else "black")
    ax.set_xlim(0, T * dt)
    ax.set_ylim(0, len(rows))
    ax.set_yticks([len(rows) - 1 - i + 0.5 for i in range(len(rows))])
    ax.set_yticklabels([name for name, _ in rows])
    ax.set_xlabel("time (s)")
    handles = [Patch(color=CLASS_COLOURS[k], label=lab) for k, lab in (
        ("approach_ball", "approach ball / B"), ("lift_ball", "lift (true)"),
        ("approach_goal", "approach goal / G"), ("missing link", "missing link"))]
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.35 - 0.05 *
              len(rows)), ncol=4, frameon=False, fontsize=8)
    ax.set_title(title or "Fig. 5: recognition of the observed demonstration", fontsize=10)
    fig.tight_layout()
    return save_png(fig, path, dpi=120, bbox_inches="tight")


def spans_array(labels) -> np.ndarray:
    """``timeline_spans`` as an object array (for saving beside the figure)."""
    return np.array(timeline_spans(labels), dtype=object)
