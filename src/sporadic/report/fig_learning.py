"""Learning curves of guided against unguided exploration: task success vs exploration spent.

A trial's curve (:class:`sporadic.experiments.guided.Point` as dicts: ``seconds``, ``traces``,
``success``, ``measured``) is a step function of the exploration spent: the success measured
last holds until the next measurement, and after the loop stopped (goal reached or budget
spent) it holds to the end of the plotted range. Over the seeds of a condition, the figure
shows the mean and a t-based 95 % confidence band of the mean at every point of a common
grid.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["band_axes", "curve_on_grid", "mean_band", "plot_learning_curves"]

COLOURS = {
    "guided": "#1b9e77",
    "guided_no_credit": "#7570b3",
    "unguided": "#d95f02",
}
"""Line colour per condition."""

LABELS = {
    "guided": "guided (Γ credited)",
    "guided_no_credit": "guided, Γ not credited",
    "unguided": "unguided",
}
"""Legend label per condition."""


def curve_on_grid(curve: Sequence[Mapping[str, Any]], grid: np.ndarray, *,
                  key: str = "seconds", value: str = "success") -> np.ndarray:
    """Success of one trial at every grid point (a step function of ``key``).

    Parameters
    ----------
    curve : sequence of dict
        Points with ``key`` (``"seconds"`` or ``"traces"``) and ``value``, in order.
    grid : ndarray of shape (G,)
        Exploration spent at which to read the curve.
    key : {"seconds", "traces"}
        What counts as exploration spent.
    value : str
        The field read (the task success by default).

    Returns
    -------
    ndarray of shape (G,)

    Examples
    --------
    >>> c = [{"seconds": 0, "success": 0.0}, {"seconds": 50, "success": 0.9}]
    >>> curve_on_grid(c, np.array([0, 49, 50, 500])).tolist()
    [0.0, 0.0, 0.9, 0.9]
    """
    if not curve:
        raise ValueError("curve is empty; a trial's curve starts with its first test")
    x = np.array([float(p[key]) for p in curve])
    y = np.array([float(p[value]) for p in curve])
    if np.any(np.diff(x) < 0):
        raise ValueError(f"curve's {key!r} must not decrease; got {x.tolist()}")
    idx = np.searchsorted(x, np.asarray(grid, dtype=float), side="right") - 1
    return np.where(idx >= 0, y[np.clip(idx, 0, None)], y[0])


def mean_band(values: np.ndarray, confidence: float = 0.95, *,
              clip: tuple[float, float] | None = (0.0, 1.0)) -> tuple[np.ndarray, np.ndarray,
                                                                       np.ndarray]:
    """Mean over axis 0 and a t-based confidence band of the mean, clipped to ``clip``.

    The band at every column is the Student t interval of
    :func:`sporadic.report.intervals.t_interval`; with one row it is the mean itself.
    ``clip=None`` leaves it unclipped (a success rate lies in [0, 1], the default).

    Examples
    --------
    >>> m, lo, hi = mean_band(np.array([[0.0, 1.0], [1.0, 1.0]]))
    >>> m.tolist(), hi.tolist()
    ([0.5, 1.0], [1.0, 1.0])
    """
    from sporadic.report.intervals import t_half_width

    v = np.asarray(values, dtype=float)
    n = v.shape[0]
    m = v.mean(axis=0)
    if n < 2:
        return m, m.copy(), m.copy()
    half = t_half_width(v.std(axis=0, ddof=1), n, confidence)
    lo, hi = m - half, m + half
    if clip is not None:
        lo, hi = np.clip(lo, *clip), np.clip(hi, *clip)
    return m, lo, hi


def band_axes(ax: Any, grid: np.ndarray, values: Mapping[str, np.ndarray], *,
              clip: tuple[float, float] | None = (0.0, 1.0)) -> None:
    """Draw each condition's mean over its seeds (rows of ``values[cond]``) with a 95 % band.

    Parameters
    ----------
    ax : matplotlib Axes
        Where to draw.
    grid : ndarray of shape (G,)
        The x values.
    values : dict
        Condition -> ndarray of shape (n_seeds, G).
    clip : (float, float) or None
        Range of the band (see :func:`mean_band`).
    """
    for k, (cond, vals) in enumerate(values.items()):
        m, lo, hi = mean_band(vals, clip=clip)
        colour = COLOURS.get(cond, f"C{k}")
        ax.plot(grid, m, color=colour, lw=2, label=f"{LABELS.get(cond, cond)} (n={len(vals)})")
        ax.fill_between(grid, lo, hi, color=colour, alpha=0.2, lw=0)


def plot_learning_curves(
    curves: Mapping[str, Sequence[Sequence[Mapping[str, Any]]]],
    path: str | os.PathLike[str],
    *,
    cap: float,
    goal: float = 0.8,
    key: str = "seconds",
    n_grid: int = 400,
    title: str | None = None,
) -> Path:
    """Mean task success against exploration spent, per condition, with 95 % bands; PNG.

    Parameters
    ----------
    curves : dict
        Condition -> one curve per seed (see :func:`curve_on_grid`).
    path : str or PathLike
        Output ``.png`` (written atomically).
    cap : float
        The exploration budget: the plotted range, marked by a vertical line.
    goal : float
        The success goal, marked by a horizontal line.
    key : {"seconds", "traces"}
        What counts as exploration spent.
    n_grid : int
        Grid points.
    title : str, optional
        Figure title.

    Returns
    -------
    Path
    """
    from sporadic.report._plot import pyplot, save_png

    if not curves:
        raise ValueError("curves is empty; give at least one condition's curves")
    grid = np.linspace(0.0, float(cap), int(n_grid))
    fig, ax = pyplot().subplots(figsize=(7.5, 4.2))
    band_axes(ax, grid, {cond: np.stack([curve_on_grid(c, grid, key=key) for c in trials])
                         for cond, trials in curves.items() if trials})
    ax.axhline(goal, color="0.4", ls="--", lw=1)
    ax.axvline(cap, color="0.4", ls=":", lw=1)
    ax.text(cap, 0.02, " budget cap", rotation=90, va="bottom", ha="right", color="0.4",
            fontsize=8)
    ax.set_xlim(0, cap * 1.02)
    ax.set_ylim(-0.02, 1.02)
    unit = "simulated s" if key == "seconds" else "traces"
    ax.set_xlabel(f"exploration spent ({unit})")
    ax.set_ylabel("task success (test episodes)")
    ax.set_title(title or "Learning the missing skill: guided vs unguided exploration")
    ax.grid(alpha=0.3)
    ax.legend(loc="center right", fontsize=9)
    fig.tight_layout()
    return save_png(fig, path, dpi=130)
