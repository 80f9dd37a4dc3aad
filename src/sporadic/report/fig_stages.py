"""Figures of the learning stages (``explore``, ``learn-skills``, ``learn-strategy``).

Each function takes what a stage computed and returns a matplotlib ``Figure`` (drawn on the
Agg canvas, no display needed); the stage saves it into its run directory with a caption
(:mod:`sporadic.experiments.stages`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

__all__ = [
    "degree_search",
    "drive_trace",
    "exploration_traces",
    "new_figure",
    "strategy_regions",
    "strategy_rewards",
]


def new_figure(width: float, height: float) -> Any:
    """A ``Figure`` of ``width`` x ``height`` inches at 110 dpi on the Agg canvas."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=110)
    FigureCanvasAgg(fig)
    return fig


def exploration_traces(traces: Any, name: str, e0: np.ndarray, e1: np.ndarray,
                       improved: np.ndarray, held: np.ndarray) -> Any:
    """How long each random action was held, start against lowest error, the actions.

    Parameters
    ----------
    traces : Traces
        The exploration's traces (``n_traces``, ``A``, ``act_names``).
    name : str
        The skill's name.
    e0, e1 : ndarray of shape (n_traces,)
        The skill's error at the start of each trace and the lowest it reached.
    improved : ndarray of shape (n_traces,) of bool
        The traces the skill pipeline keeps.
    held : ndarray of shape (n_traces,)
        Seconds each trace's action was held.
    """
    fig = new_figure(12.0, 3.6)
    ax = fig.add_subplot(1, 3, 1)
    ax.hist(held, bins=30, color="C0")
    ax.set_xlabel("action held (s)")
    ax.set_ylabel("traces")
    ax.set_title(f"{traces.n_traces} traces, {held.sum():.0f} s simulated", fontsize=9)
    ax = fig.add_subplot(1, 3, 2)
    ax.scatter(e0[~improved], e1[~improved], s=4, c="0.6", label="dropped")
    ax.scatter(e0[improved], e1[improved], s=4, c="C2", label="kept")
    hi = float(max(e0.max(), e1.max())) * 1.05 + 1e-9
    ax.plot([0, hi], [0, hi], c="k", lw=0.8)
    ax.set_xlabel("error at the start")
    ax.set_ylabel("lowest error reached")
    ax.set_title(f"{name} error: {improved.mean():.0%} of traces kept", fontsize=9)
    ax.legend(fontsize=7, loc="upper left")
    ax = fig.add_subplot(1, 3, 3)
    gain = e0 - e1
    lim = float(np.abs(gain).max()) + 1e-9
    sc = ax.scatter(traces.A[:, 0], traces.A[:, 1], s=4, c=gain, cmap="coolwarm_r",
                    vmin=-lim, vmax=lim)
    fig.colorbar(sc, ax=ax, label="error decrease")
    ax.set_xlabel(f"change of {traces.act_names[0]}")
    ax.set_ylabel(f"change of {traces.act_names[1]}")
    ax.set_title("actions A", fontsize=9)
    return fig


def degree_search(learner: Any, explored: Sequence[int], name: str) -> Any:
    """Held-out error (with standard errors) of every polynomial degree per steered actuator.

    ``learner`` is a fitted :class:`~sporadic.skills.SkillLearner`; ``explored`` the indices
    of its actuators that the exploration steered.
    """
    fig = new_figure(4.2 * len(explored), 3.4)
    for k, i in enumerate(explored):
        ax = fig.add_subplot(1, len(explored), k + 1)
        err, se = learner.heldout_errors_[i], learner.heldout_se_[i]
        d = np.arange(err.shape[0])
        ax.errorbar(d, err, yerr=se, marker="o", capsize=3)
        ax.axvline(int(learner.degrees_[i]), c="C2", ls="--", label="chosen")
        thr = np.broadcast_to(np.asarray(learner.error_threshold, dtype=float),
                              (len(learner.act_names_),))[i]
        ax.axhline(thr, c="0.5", ls=":", label="threshold")
        ax.set_yscale("log")
        ax.set_xticks(d)
        ax.set_xlabel("polynomial degree")
        ax.set_ylabel(f"held-out RMSE of {learner.act_names_[i]}")
        ax.legend(fontsize=7)
    fig.suptitle(f"{name}: degree search ({learner.n_clusters_} representatives, "
                 f"{learner.n_components_} PCA dims)", fontsize=9)
    return fig


def strategy_regions(log: Any) -> Any:
    """Number of regions over the imitator's life, with its episode starts (green: success).

    ``log`` is the learning life's record (``t``, ``n_regions``, ``episode_start``,
    ``episode_success``).
    """
    t = np.r_[0.0, log.t]
    fig = new_figure(6.0, 3.4)
    ax = fig.add_subplot(1, 1, 1)
    ax.step(t, np.r_[0, log.n_regions], where="post")
    for s, ok in zip(log.episode_start, log.episode_success, strict=True):
        ax.axvline(s, c="C2" if ok else "0.85", lw=0.6, zorder=0)
    ax.set_xlabel("simulated time lived (s)")
    ax.set_ylabel("regions")
    ax.set_title("Regions over learning (lines: episode starts, green: ball brought to the "
                 "edge)", fontsize=8)
    return fig


def strategy_rewards(log: Any, drive_names: Sequence[str]) -> Any:
    """Cumulative reward per drive over the life, and reward per drive and episode."""
    t = np.r_[0.0, log.t]
    fig = new_figure(10.0, 3.4)
    ax = fig.add_subplot(1, 2, 1)
    for d, name in enumerate(drive_names):
        ax.step(t, np.r_[0.0, np.cumsum(log.rewards[:, d])], where="post", label=name)
    ax.set_xlabel("simulated time lived (s)")
    ax.set_ylabel("cumulative reward")
    ax.legend(fontsize=7)
    ax.set_title("Reward per drive", fontsize=9)
    ax = fig.add_subplot(1, 2, 2)
    ends = np.r_[log.episode_start[1:], log.t[-1] if log.t.size else 0.0]
    for d, name in enumerate(drive_names):
        per_ep = [float(log.rewards[(log.t > a) & (log.t <= b), d].sum())
                  for a, b in zip(log.episode_start, ends, strict=True)]
        ax.plot(np.arange(1, len(per_ep) + 1), per_ep, marker="o", ms=3, label=name)
    ax.set_xlabel("episode")
    ax.set_ylabel("reward in the episode")
    ax.legend(fontsize=7)
    ax.set_title("Reward per drive and episode", fontsize=9)
    return fig


def drive_trace(trace: Mapping[str, Any], names: Sequence[str],
                drive_names: Sequence[str]) -> Any:
    """Battery and motivations over time (top) and the skill runs chosen (bottom).

    ``trace`` holds ``t_step``, ``battery``, ``t_run``, ``motivations``, ``runs`` (with
    ``skill``, ``duration``, ``t_start``) and ``start``; ``names`` are the skills' names.
    """
    fig = new_figure(10.0, 5.0)
    ax = fig.add_subplot(2, 1, 1)
    ax.plot(trace["t_step"], trace["battery"], c="C1", label="battery")
    for d, name in enumerate(drive_names):
        ax.step(trace["t_run"], trace["motivations"][:, d], where="post", ls="--",
                c=("C0", "C3")[d % 2], label=f"motivation {name}")
    ax.set_ylim(-0.05, 1.05)
    ax.set_ylabel("level")
    ax.legend(fontsize=7, loc="lower left", ncol=3)
    ax.set_title("Drive trace of the trained imitator (no exploration, no learning)", fontsize=9)
    ax = fig.add_subplot(2, 1, 2, sharex=ax)
    for r in trace["runs"]:
        ax.barh(r.skill, r.duration, left=r.t_start - trace["start"], height=0.6,
                color=f"C{r.skill}", edgecolor="white", linewidth=0.8)
    ax.set_yticks(range(len(names)))
    ax.set_yticklabels(names, fontsize=8)
    ax.set_xlabel("simulated time (s)")
    return fig
