"""The society's diffusion figure: f(t) per arm, the mean over seeds with a 95 % band.

f(t) is the fraction of the initially naive robots whose own skill passes the standalone
test at simulated time t (:func:`sporadic.experiments.society.standalone_test`), measured
every ``test_every`` s; between two measurements it holds its last value (a step function),
0 before the first. Over the seeds of an arm the figure shows the mean and a t-based 95 %
confidence band of the mean (:func:`sporadic.report.fig_learning.mean_band`) at every
measurement time.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from sporadic.report.fig_learning import mean_band

__all__ = ["COLOURS", "curve_at", "plot_diffusion"]

COLOURS = {"society": "#1b9e77", "teacher_leaves": "#7570b3", "alone": "#d95f02"}
"""Line colour per arm."""


def curve_at(curve: Sequence[Mapping[str, Any]], times: np.ndarray) -> np.ndarray:
    """The f of one run at each of ``times`` (its last measurement at or before; 0 before any).

    Examples
    --------
    >>> curve_at([{"time": 900.0, "f": 0.2}, {"time": 1800.0, "f": 0.5}],
    ...          np.array([0.0, 900.0, 1000.0, 1800.0, 9000.0])).tolist()
    [0.0, 0.2, 0.2, 0.5, 0.5]
    """
    t = np.array([float(p["time"]) for p in curve])
    f = np.array([float(p["f"]) for p in curve])
    if t.size == 0:
        return np.zeros(len(times))
    k = np.searchsorted(t, np.asarray(times, float) + 1e-9, side="right") - 1
    return np.where(k >= 0, f[np.clip(k, 0, None)], 0.0)


def plot_diffusion(curves: Mapping[str, Sequence[Sequence[Mapping[str, Any]]]],
                   path: str | os.PathLike[str] | None = None, *, n_robots: int | None = None,
                   test_pass: int | None = None, test_starts: int | None = None) -> Any:
    """f(t) per arm: ``curves[arm]`` is one curve (list of ``{"time", "f"}``) per seed.

    Returns the figure; with ``path`` it is also written there (PNG) and closed.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5.6, 3.4))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    for arm, runs in curves.items():
        runs = [c for c in runs if c]
        if not runs:
            continue
        times = np.unique(np.concatenate([[0.0], *[[p["time"] for p in c] for c in runs]]))
        values = np.stack([curve_at(c, times) for c in runs])
        m, lo, hi = mean_band(values)
        h = times / 3600.0
        colour = COLOURS.get(arm)
        ax.step(h, m, where="post", color=colour, label=f"{arm} ({len(runs)} seeds)")
        if len(runs) > 1:
            ax.fill_between(h, lo, hi, step="post", color=colour, alpha=0.2, linewidth=0)
    ax.set_xlabel("simulated hours")
    ax.set_ylabel("f(t): naive robots that pass")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", fontsize=8)
    what = "" if n_robots is None else f"N = {n_robots}, "
    test = ("" if test_pass is None or test_starts is None
            else f"; pass: >= {test_pass} of {test_starts} deliveries")
    ax.set_title(f"Diffusion of the lift ({what}mean, 95 % band over seeds{test})", fontsize=8)
    fig.tight_layout()
    if path is not None:
        fig.savefig(os.fspath(path), dpi=120)
    return fig
