"""Scores of a recognition against the demonstrator's true labels (the paper's experiment).

Approach ball <-> B, lift <-> missing link, approach goal (push ball) <-> G
(:data:`TRUE_CLASSES`, :data:`SKILL_CLASSES`); :func:`episode_metrics` scores one episode,
:func:`summarize_metrics` averages one method's episodes.

Metrics
-------
``agreement``
    Per true class (approach ball, lift, approach goal), the fraction of its steps that
    recognition labelled with the corresponding class (B, missing link, G); the mean over
    the classes present (macro average). Every step counts, also the unseen ones.
``link_found``
    Whether some missing link overlaps the true lift span.
``link_iou``
    The largest intersection-over-union of a missing link's steps with the lift's steps.
``extra_links``
    Number of missing links that do not overlap the lift.
``false_link``
    Control episode: whether any missing link was declared (``false_links`` is its mean).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from sporadic.imitation.recognize import Recognition
from sporadic.imitation.segments import true_runs

__all__ = [
    "SKILL_CLASSES",
    "TRUE_CLASSES",
    "episode_metrics",
    "predicted_classes",
    "step_classes",
    "summarize_metrics",
]

TRUE_CLASSES = {
    "approach_ball": "B",
    "lift_ball": "link",
    "approach_goal": "G",
    "push_ball": "G",
}
"""Ground-truth label -> the class recognition should give (B, G or missing link)."""
SKILL_CLASSES = {"approach_ball": "B", "approach_goal": "G"}
"""The imitator's skill names -> their class."""


def step_classes(labels: np.ndarray) -> np.ndarray:
    """True class of every step t -> t+1 (the label that produced observation t+1), (T-1,)."""
    lab = np.asarray(labels)
    return np.array([TRUE_CLASSES.get(str(x), "other") for x in lab[1:]], dtype=object)


def predicted_classes(rec: Recognition) -> np.ndarray:
    """Recognised class of every step t -> t+1: B, G or link, shape (T-1,)."""
    names = rec.skill_names
    return np.array(
        ["link" if i < 0 else SKILL_CLASSES.get(names[i], names[i]) for i in rec.labels[:-1]],
        dtype=object,
    )


def episode_metrics(rec: Recognition, labels: np.ndarray) -> dict[str, Any]:
    """Scores of one recognition against the true labels (see the module docstring)."""
    truth = step_classes(labels)
    pred = predicted_classes(rec)
    per_class = {}
    for c in ("B", "link", "G"):
        sel = truth == c
        if sel.any():
            per_class[c] = float(np.mean(pred[sel] == c))
    lift = true_runs(truth == "link")
    links = [(g.t_start, g.t_end) for g in rec.missing_links]
    out: dict[str, Any] = {
        "agreement": float(np.mean(list(per_class.values()))) if per_class else float("nan"),
        "n_links": len(links),
        "n_steps": int(truth.shape[0]),
    }
    out.update({f"recall_{c}": v for c, v in per_class.items()})
    if lift:
        la, lb = lift[0][0], lift[-1][1]
        ious, overlap = [], []
        for a, b in links:
            inter = max(0, min(b, lb) - max(a, la))
            ious.append(inter / (max(b, lb) - min(a, la)))
            overlap.append(inter > 0)
        out["link_found"] = bool(any(overlap))
        out["link_iou"] = float(max(ious)) if ious else 0.0
        out["extra_links"] = int(sum(1 for o in overlap if not o))
        out["lift_span"] = [int(la), int(lb)]
    else:
        out["false_link"] = bool(links)
    return out


def summarize_metrics(rows: Sequence[dict[str, Any]]) -> dict[str, float]:
    """Means over the episodes of one method.

    ``agreement``, ``link_found``, ``link_iou`` and ``extra_links`` over the lift episodes,
    ``false_links`` and ``push_agreement`` over the control episodes.
    """
    lift = [r for r in rows if "link_found" in r]
    push = [r for r in rows if "false_link" in r]

    def mean(key, rs):
        vals = [float(r[key]) for r in rs if key in r]
        return float(np.mean(vals)) if vals else float("nan")

    return {
        "agreement": mean("agreement", lift),
        "link_found": mean("link_found", lift),
        "link_iou": mean("link_iou", lift),
        "extra_links": mean("extra_links", lift),
        "false_links": mean("false_link", push),
        "push_agreement": mean("agreement", push),
        "n_lift": len(lift),
        "n_push": len(push),
    }
