r"""Where an episode's missing links are, and how a missing link splits into sub-gaps.

:func:`explained_segments` cuts an episode at the runs of steps that no skill votes for
(Alg. 1 line 22, with the smoothing and the evidence condition described there);
:func:`homogeneous_subgaps` cuts one missing link into consecutive
:math:`\epsilon`-homogeneous runs (Sec. 6: a gap that needs several new skills).
"""

from __future__ import annotations

import numbers
from typing import Any, NamedTuple

import numpy as np

from sporadic._checks import check_count, check_reach, check_theta

__all__ = [
    "MIN_EXPLAINED",
    "MIN_GAP",
    "SubGap",
    "drop_unsupported",
    "explained_segments",
    "reach_over_unknown",
    "trim_unknown_edges",
    "homogeneous_subgaps",
    "true_runs",
]

MIN_GAP: int = 3
"""Default shortest run of unexplained steps that counts as a missing link (0.3 s at 10 Hz)."""

MIN_EXPLAINED: int = 3
"""Default shortest explained run between two missing links that is not swallowed by them."""



class SubGap(NamedTuple):
    """One epsilon-homogeneous run inside a missing link (see :func:`homogeneous_subgaps`)."""

    start: int
    """First step of the run, relative to the gap (index into ``deltas``)."""
    end: int
    """One past the last step of the run."""
    signature: tuple[int, ...]
    """Per observation dimension: +1 rises, -1 falls, 0 does not change (the run's majority)."""
    purity: float
    """Fraction of the run's steps that have the majority signature (>= 1 - epsilon)."""



def true_runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Maximal runs [start, end) of True in a 1-D boolean array."""
    padded = np.concatenate(([False], mask, [False]))
    edges = np.flatnonzero(padded[1:] != padded[:-1])
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def drop_unsupported(low: np.ndarray, evidence: np.ndarray, reach: int) -> None:
    """Clear (in place) every run of ``low`` with no ``evidence`` step within ``reach`` of it."""
    n = low.shape[0]
    for a, b in true_runs(low):
        if not evidence[max(0, a - reach):min(n, b + reach)].any():
            low[a:b] = False


def reach_over_unknown(low: np.ndarray, unknown: np.ndarray, evidence: np.ndarray | None,
                       join: int = MIN_EXPLAINED - 1) -> np.ndarray:
    """Runs of ``low | unknown`` that hold a low step (or an evidence step), as one mask.

    A stretch that was not seen (``unknown``: its votes are neutral) next to unexplained
    steps may be part of the same missing link: the demonstrator was lost from sight while
    it did what the imitator cannot explain. Pure unknown runs count only with evidence in
    them (a change across the stretch none of the imitator's skills could make). An
    explained run of at most ``join`` steps between a low step and an unknown one is taken
    in as well: a vote's window straddles the edge of what was seen, and a step or two
    there that looks explained does not split the link's seen piece from its unseen one.
    """
    ev = np.zeros(low.shape, dtype=bool) if evidence is None else evidence
    near = low | unknown
    if join > 0:
        n = low.shape[0]
        for a, b in true_runs(~near):
            if b - a <= join and a > 0 and b < n and (
                    (low[a - 1] and unknown[b]) or (unknown[a - 1] and low[b])):
                near[a:b] = True
    out = np.zeros(low.shape, dtype=bool)
    for a, b in true_runs(near):
        if low[a:b].any() or ev[a:b].any():
            out[a:b] = True
    return out


def trim_unknown_edges(links: np.ndarray, unknown: np.ndarray, evidence: np.ndarray,
                       reach: int) -> None:
    """Clear (in place) the unknown steps at a link's ends that have no evidence within ``reach``.

    An unknown stretch *inside* a link (between its unexplained steps) stays; one at its
    edge, between the link and an explained stretch, belongs to the link only if the
    evidence lies in it: otherwise the unknown behaviour was seen elsewhere and the stretch
    may as well be the next skill.
    """
    n = links.shape[0]
    for a, b in true_runs(links):
        seen = np.flatnonzero(~unknown[a:b])
        if seen.size == 0:
            continue
        for lo, hi in ((a, a + int(seen[0])), (a + int(seen[-1]) + 1, b)):
            if hi > lo and not evidence[max(0, lo - reach):min(n, hi + reach)].any():
                links[lo:hi] = False


def _step_flags(name: str, flags: Any, n_step: int) -> np.ndarray | None:
    """``flags`` as a bool array of one entry per step (T-1,), or None; ValueError otherwise."""
    if flags is None:
        return None
    arr = np.asarray(flags)
    if arr.dtype != np.bool_ or arr.shape != (n_step,):
        raise ValueError(
            f"{name} must be a bool array of shape (T-1,) = ({n_step},); got dtype "
            f"{arr.dtype} and shape {arr.shape}"
        )
    return arr


def explained_segments(
    step_votes: np.ndarray,
    theta: float,
    *,
    min_gap: int = MIN_GAP,
    min_explained: int = MIN_EXPLAINED,
    evidence: np.ndarray | None = None,
    reach: int = 0,
    unknown: np.ndarray | None = None,
) -> tuple[tuple[tuple[int, int], ...], tuple[tuple[int, int], ...]]:
    r"""Split an episode at its missing links: runs of steps no skill votes for.

    A step t (from :math:`o_t` to :math:`o_{t+1}`) is *unexplained* when
    :math:`\max_b P_b(o_{t+1} | o_t) < \theta` (Alg. 1 line 22). Smoothing, in this order:

    1. an unexplained run shorter than ``min_gap`` steps becomes explained (one noisy step is
       not a missing link; the decoders floor its votes at :data:`~sporadic.imitation.VOTE_FLOOR`);
    2. then an explained run shorter than ``min_explained`` steps *between* two missing links
       becomes unexplained (one lucky step does not split a gap in two);
    3. with ``evidence``, a run that has no evidence step within ``reach`` steps of it
       becomes explained. A vote only says "my skill rather than standing still"; a skill
       that stalls or creeps (turning against a ball, pushing into the platform) looks like
       standing still as well, so low votes alone do not tell an unknown skill from a known
       one that makes no progress. The evidence is a change that none of the imitator's own
       skills ever made (``RecognitionModel.novelty``); the run's low-vote steps around it
       form the missing link. Runs without it are the current skill going on.

    With ``unknown`` (steps not seen well enough to tell anything; their votes are
    neutral), before step 1 an unexplained run takes in the unknown stretches next to it
    (:func:`reach_over_unknown`: lost from sight in the middle of an unknown behaviour, the
    two seen pieces of a missing link are one, and each alone may be shorter than
    ``min_gap``; an explained run shorter than ``min_explained`` between a low step and an
    unknown one joins them), and after step 3 an unknown stretch at a link's edge stays in
    it only with evidence within ``reach`` of it (:func:`trim_unknown_edges`).

    ``min_gap = min_explained = 1`` (no ``evidence``) is the raw rule.

    Parameters
    ----------
    step_votes : ndarray of shape (T-1, B)
        Skill votes per step, in [0, 1].
    theta : float in [0, 1]
        Missing-link threshold.
    min_gap : int >= 1
        Shortest unexplained run that counts as a missing link.
    min_explained : int >= 1
        Shortest explained run between two missing links that survives.
    evidence : ndarray of shape (T-1,) of bool, optional
        Steps that show a behaviour none of the skills shows; None: not required.
    reach : int >= 0
        How many steps from a run its evidence may lie (a vote looks at a window of steps,
        so a run's ends are uncertain by about half of it).
    unknown : ndarray of shape (T-1,) of bool, optional
        Steps seen too badly to tell anything (``RecognitionModel.unknown``); None: none.

    Returns
    -------
    segments : tuple of (first, last)
        Explained stretches as inclusive observation ranges; a missing link is always
        flanked by two of them (possibly a single observation).
    gaps : tuple of (a, b)
        Missing links as observation indices: steps a .. b-1 are unexplained.

    Examples
    --------
    >>> import numpy as np
    >>> v = np.array([[.9], [.9], [.1], [.1], [.1], [.9], [.2], [.9]])
    >>> explained_segments(v, 0.5, min_gap=2, min_explained=1)
    (((0, 2), (5, 8)), ((2, 5),))
    >>> explained_segments(v, 0.5, min_gap=2, min_explained=1, evidence=np.zeros(8, bool))
    (((0, 8),), ())
    >>> ev = np.zeros(8, bool); ev[3] = True
    >>> explained_segments(v, 0.5, min_gap=2, min_explained=1, evidence=ev)
    (((0, 2), (5, 8)), ((2, 5),))

    Two low steps, four unseen ones (neutral votes) and two low steps are one link:

    >>> v = np.array([[.9], [.1], [.1], [.5], [.5], [.5], [.5], [.1], [.1], [.9]])
    >>> unseen = (v[:, 0] == 0.5)
    >>> explained_segments(v, 0.5, min_gap=5, min_explained=1)[1]
    ()
    >>> explained_segments(v, 0.5, min_gap=5, min_explained=1, unknown=unseen)[1]
    ((1, 9),)
    """
    votes = np.asarray(step_votes, dtype=np.float64)
    if votes.ndim != 2 or votes.shape[1] < 1:
        raise ValueError(f"step_votes must have shape (T-1, B >= 1); got {votes.shape}")
    theta = check_theta(theta)
    min_gap = check_count("min_gap", min_gap)
    min_explained = check_count("min_explained", min_explained)
    n_step = votes.shape[0]
    low = votes.max(axis=1) < theta if n_step else np.zeros(0, dtype=bool)
    ev = _step_flags("evidence", evidence, n_step)
    reach = check_reach("reach", reach)
    unseen = _step_flags("unknown", unknown, n_step)
    if unseen is not None:
        low = reach_over_unknown(low, unseen, ev, join=min_explained - 1)
    if min_gap > 1:
        for a, b in true_runs(low):
            if b - a < min_gap:
                low[a:b] = False
    if min_explained > 1 and low.any():
        for a, b in true_runs(~low):
            between = a > 0 and b < n_step  # a run at either end has no gap on one side
            if b - a < min_explained and between:
                low[a:b] = True
    if ev is not None:
        drop_unsupported(low, ev, reach)
        if unseen is not None:
            trim_unknown_edges(low, unseen, ev, reach)
    gaps = tuple((a, b) for a, b in true_runs(low))
    segments = []
    start = 0
    for a, b in gaps:
        segments.append((start, a))
        start = b
    segments.append((start, n_step))
    return tuple(segments), gaps



def _noise_tolerance(deltas: np.ndarray) -> np.ndarray:
    """Per-dimension change threshold: 4 robust sigmas of the step-to-step jitter."""
    if deltas.shape[0] < 3:
        return np.full(deltas.shape[1], 1e-12)
    second = np.diff(deltas, axis=0)
    mad = np.median(np.abs(second - np.median(second, axis=0)), axis=0)
    sigma = 1.4826 * mad / np.sqrt(2.0)
    return np.maximum(4.0 * sigma, 1e-12)


def homogeneous_subgaps(
    deltas: np.ndarray,
    epsilon: float = 0.1,
    min_len: int = 3,
    *,
    tol: float | np.ndarray | None = None,
) -> tuple[SubGap, ...]:
    r"""Split a missing link into consecutive :math:`\epsilon`-homogeneous runs (Sec. 6).

    Eq. 6 cannot tell that a gap needs *two* new skills. The paper's remedy: look for
    consecutive :math:`\epsilon`-homogeneous sequences, each holding "actions of the same
    type with probability :math:`1 - \epsilon`". The type of a step is which observation
    dimensions change and in which direction: its *signature*
    :math:`\mathrm{sign}(\Delta o_j)` where :math:`|\Delta o_j| >` ``tol[j]``, else 0. The gap is
    cut into the fewest runs, each at least ``min_len`` steps long, in which one signature
    covers at least :math:`1 - \epsilon` of the steps (dynamic programming, ties broken
    towards the purer split). A gap where no such split exists (shorter than ``min_len``, or
    too mixed) comes back as one run with its majority signature and its true purity.

    Parameters
    ----------
    deltas : ndarray of shape (T_gap, d)
        Observation changes inside the gap, ``np.diff(observations[a:b + 1], axis=0)`` for a
        :class:`~sporadic.imitation.MissingLink` (a, b).
    epsilon : float in [0, 1)
        Allowed fraction of steps of another type in a run.
    min_len : int >= 1
        Shortest run, in steps.
    tol : float or ndarray of shape (d,), optional
        Change below which a dimension counts as unchanged. Default: four robust standard
        deviations of the step-to-step jitter of each dimension (median absolute deviation of
        the second differences), which ignores sensor noise but not a steady change.

    Returns
    -------
    tuple of SubGap
        Runs in time order, covering ``0 .. T_gap``; steps are relative to the gap.

    Examples
    --------
    A lift (dimension 0 rises) followed by a turn (dimension 1 falls):

    >>> import numpy as np
    >>> d = np.zeros((10, 2)); d[:6, 0] = 0.1; d[6:, 1] = -0.2
    >>> [(g.start, g.end, g.signature) for g in homogeneous_subgaps(d, 0.1, 3)]
    [(0, 6, (1, 0)), (6, 10, (0, -1))]
    """
    try:
        arr = np.asarray(deltas, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"deltas must be a numeric array; got {type(deltas).__name__}") from exc
    if arr.ndim != 2:
        raise ValueError(f"deltas must have shape (T_gap, d); got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError("deltas must be finite (no NaN or inf)")
    if isinstance(epsilon, bool) or not isinstance(epsilon, numbers.Real):
        raise TypeError(f"epsilon must be a real number in [0, 1); got {type(epsilon).__name__}")
    if not 0.0 <= float(epsilon) < 1.0:
        raise ValueError(f"epsilon must lie in [0, 1); got {epsilon!r}")
    min_len = check_count("min_len", min_len)
    n, d = arr.shape
    if n == 0:
        return ()
    if tol is None:
        tol_arr = _noise_tolerance(arr)
    else:
        tol_arr = np.broadcast_to(np.asarray(tol, dtype=np.float64), (d,))
        if (tol_arr < 0).any() or not np.isfinite(tol_arr).all():
            raise ValueError(f"tol must be finite and >= 0; got {tol!r}")
    signs = np.where(np.abs(arr) > tol_arr, np.sign(arr), 0.0).astype(np.int64)
    patterns, codes = np.unique(signs, axis=0, return_inverse=True)
    codes = codes.ravel()
    onehot = np.zeros((n, patterns.shape[0]), dtype=np.int64)
    onehot[np.arange(n), codes] = 1
    prefix = np.vstack((np.zeros((1, patterns.shape[0]), np.int64), np.cumsum(onehot, axis=0)))
    need = 1.0 - float(epsilon)
    big = n + 1
    runs = np.full(n + 1, big, dtype=np.int64)
    pure = np.full(n + 1, -1, dtype=np.int64)
    parent = np.full(n + 1, -1, dtype=np.int64)
    runs[0], pure[0] = 0, 0
    for i in range(min_len, n + 1):
        j = np.arange(0, i - min_len + 1)
        counts = prefix[i] - prefix[j]
        maj = counts.max(axis=1)
        ok = (maj >= need * (i - j) - 1e-9) & (runs[j] < big)
        if not ok.any():
            continue
        cand_runs = np.where(ok, runs[j] + 1, big)
        best_runs = cand_runs.min()
        sel = np.flatnonzero(cand_runs == best_runs)
        score = pure[j[sel]] + maj[sel]
        pick = int(sel[np.argmax(score)])
        runs[i], pure[i], parent[i] = best_runs, int(score.max()), int(j[pick])
    if runs[n] >= big:
        counts = prefix[n]
        top = int(np.argmax(counts))
        return (SubGap(0, n, tuple(int(x) for x in patterns[top]), float(counts[top] / n)),)
    bounds = []
    i = n
    while i > 0:
        bounds.append((int(parent[i]), i))
        i = int(parent[i])
    out = []
    for a, b in reversed(bounds):
        counts = prefix[b] - prefix[a]
        top = int(np.argmax(counts))
        out.append(SubGap(a, b, tuple(int(x) for x in patterns[top]), float(counts[top] / (b - a))))
    return tuple(out)
