r"""Novelty: the evidence that an observed step shows a skill the imitator does not have.

A vote weighs "my skill" against "standing still", and a skill that stalls (turning
against a ball in its paddles, pushing into the platform's side) is also seen standing
still: low votes alone do not tell an unknown skill from a known one that makes no
progress. The evidence of an unknown skill is progress the imitator's own skills never
made: over its own executions it records, for every one of its error functions, the
smallest and largest change over ``span`` steps (:func:`change_range`); an observed step
whose error falls over the ``span`` steps around it by more than the imitator's own
largest fall, beyond ``tolerance`` noise standard deviations
(:func:`~sporadic.imitation.step_votes.change_noise` with ``span``), is *novel*
(:func:`novel_steps`). A span, not a single step, because an error with a step (approach
goal's held-ball penalty) is as sensitive to noise as its step is high right at the step,
but not a few frames before and after it. A run of low votes is a missing link only if it
holds a novel step (:func:`~sporadic.imitation.explained_segments`). In the paper's
experiment the lift is such a step: the approach-goal error drops by its held-ball
penalty, which no approach of the imitator's (it cannot lift) ever did.

Evidence from perception fields (:func:`novel_rises`): an error function sees the world
through its own formula, and a change of one of its terms may hide in the range of the
others (across a stretch the demonstrator was not seen in, approach goal's held-ball
penalty falls by 1, as much as a long drive lowers its distance term). The imitator also
records how far its own life ever moved a perception field over each span length (the
ball's height ``h_b``: it never lifts, so never above the noise), and an observed rise of
that field beyond it, by ``tolerance`` noise standard deviations, is novel as well.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["NOVELTY_TOLERANCE", "change_range", "change_ranges", "novel_rises", "novel_steps",
           "rising_steps"]

NOVELTY_TOLERANCE: float = 4.0
"""Noise standard deviations by which a step's change must leave the own range to be novel."""


def change_range(errors: Any, lengths: Any = None, span: int = 1) -> np.ndarray:
    """Smallest and largest change of every error over ``span`` steps of the imitator's own life.

    Parameters
    ----------
    errors : array-like of shape (N, B)
        Every error function's value at every observation of each of its own executions,
        concatenated (whichever skill acted; NaN entries are ignored).
    lengths : array-like of int, optional
        Observations per execution (HMM style); None: one execution.
    span : int >= 1
        Steps over which the change is taken (only whole spans inside an execution).

    Returns
    -------
    ndarray of shape (B, 2)
        ``[min, max]`` of ``e[t + span] - e[t]`` per error function.

    Examples
    --------
    >>> change_range([[1.0, 2.0], [0.9, 2.0], [0.7, 1.5]]).round(2).tolist()
    [[-0.2, -0.1], [-0.5, 0.0]]
    >>> change_range([[1.0, 2.0], [0.9, 2.0], [0.7, 1.5]], span=2).round(2).tolist()
    [[-0.3, -0.3], [-0.5, -0.5]]
    """
    e = np.asarray(errors, dtype=np.float64)
    if e.ndim != 2:
        raise ValueError(f"errors must have shape (N, B); got {e.shape}")
    n = np.asarray([e.shape[0]] if lengths is None else lengths, dtype=np.int64)
    if n.sum() != e.shape[0] or (n < 1).any():
        raise ValueError(f"lengths must be positive and sum to len(errors) = {e.shape[0]}")
    if isinstance(span, bool) or not isinstance(span, int | np.integer) or span < 1:
        raise ValueError(f"span must be an int >= 1; got {span!r}")
    parts = [e[a + span:b] - e[a:b - span]
             for a, b in zip(np.r_[0, np.cumsum(n)[:-1]], np.cumsum(n), strict=True)
             if b - a > span]
    if not parts:
        raise ValueError(f"no execution is longer than span = {span} steps")
    d = np.concatenate(parts)
    ok = np.isfinite(d)
    if not ok.any(axis=0).all():
        raise ValueError("every error function needs at least one finite own change")
    lo = np.where(ok, d, np.inf).min(axis=0)
    hi = np.where(ok, d, -np.inf).max(axis=0)
    return np.column_stack([lo, hi])


def change_ranges(errors: Any, lengths: Any = None, max_span: int = 1) -> np.ndarray:
    """:func:`change_range` for every span ``1 .. max_span``, stacked: shape (S, B, 2).

    Row ``s - 1`` is the range over ``s`` steps. It stops (``S < max_span``) at the first
    span no execution is long enough for, or at which some error has no finite change.

    Examples
    --------
    >>> change_ranges([[1.0], [0.9], [0.7], [0.6]], max_span=5)[:, 0].round(2).tolist()
    [[-0.2, -0.1], [-0.3, -0.3], [-0.4, -0.4]]
    """
    if isinstance(max_span, bool) or not isinstance(max_span, int | np.integer) or max_span < 1:
        raise ValueError(f"max_span must be an int >= 1; got {max_span!r}")
    rows = [change_range(errors, lengths, span=1)]
    for s in range(2, int(max_span) + 1):
        try:
            rows.append(change_range(errors, lengths, span=s))
        except ValueError:
            break
    return np.stack(rows)


def _across_limit(by_span: np.ndarray, m: np.ndarray, col: int) -> np.ndarray:
    """The own range's ``col`` end over ``m`` steps (T - 1, B), linear beyond the last span."""
    S = by_span.shape[0]
    k = np.clip(m, 1, S) - 1
    out = by_span[k, :, col]
    far = m > S
    return np.where(far[:, None], by_span[S - 1, :, col][None, :] * (m / S)[:, None], out)


def _checked_series(x: Any, x_name: str, mask: Any, mask_name: str, noise: Any,
                    tolerance: float, *, steps: bool) -> tuple[np.ndarray, np.ndarray, Any]:
    """The checked arguments of :func:`novel_steps` and :func:`novel_rises`.

    ``x`` as (T >= 2, K) floats, ``mask`` as (T,) bools and ``noise`` broadcast per step
    (``steps``: (T - 1, K), one per step between frames) or per frame ((T, K)); ValueError
    naming the argument otherwise, and for a ``tolerance`` that is not finite and >= 0.
    """
    a = np.asarray(x, dtype=np.float64)
    if a.ndim != 2 or a.shape[0] < 2:
        raise ValueError(f"{x_name} must have shape (T >= 2, {'B' if steps else 'F'}); "
                         f"got {a.shape}")
    T, K = a.shape
    ok = np.asarray(mask, dtype=bool).reshape(-1)
    if ok.shape != (T,):
        raise ValueError(f"{mask_name} must have shape (T,) = ({T},); got {ok.shape}")
    sd = np.broadcast_to(np.asarray(noise, dtype=np.float64), (T - 1 if steps else T, K))
    if not (np.all(np.isfinite(sd)) and np.all(sd >= 0)):
        raise ValueError("noise must be finite and >= 0")
    if not (math.isfinite(tolerance) and tolerance >= 0):
        raise ValueError(f"tolerance must be a finite number >= 0; got {tolerance!r}")
    return a, ok, sd


def novel_steps(
    errors: Any,
    valid: Any,
    own_range: Any,
    noise: Any,
    tolerance: float = NOVELTY_TOLERANCE,
    span: int = 1,
    both_ways: bool = False,
    across: bool = False,
    by_span: Any = None,
) -> np.ndarray:
    r"""Steps whose error progress none of the imitator's own executions ever made (see Novelty).

    Step t is novel when, for some error b, its change over the ``span`` steps centred on it
    (:func:`span_changes`) lies below ``own_range[b, 0] - tolerance * noise[t, b]`` (more
    progress than the imitator ever made: the demonstrator got somewhere its skills do not
    get), and both ends of the span are valid frames (an invalid frame carries no
    information). An error that rises faster than ever in the imitator's life (a ball lost
    from view, seen from another robot's side) is a failure, not a skill, and counts only
    with ``both_ways``: then also a change above ``own_range[b, 1] + tolerance * noise[t, b]``
    is novel.

    With ``across``, a span with an invalid end reaches out to the nearest valid frames on
    either side (across a stretch the demonstrator was not seen in), and the own range is
    scaled by the stretched span's length over ``span``: the imitator's own skills never
    changed an error faster than that rate, so a change across an unseen stretch beyond it
    happened there, whatever the demonstrator did in between. Spans with both ends valid
    are unchanged. With ``by_span`` (:func:`change_ranges` of the same executions), a
    stretched span of ``m`` steps is held against the imitator's own range over ``m``
    steps instead (its skills rarely keep their fastest rate for long), scaled linearly
    only beyond the longest recorded span.

    Parameters
    ----------
    errors : array-like of shape (T, B)
        The error functions on the observed episode.
    valid : array-like of shape (T,) of bool
        Which frames were seen.
    own_range : array-like of shape (B, 2)
        :func:`change_range` of the imitator's own executions over the same ``span``.
    noise : float or array-like of shape (T - 1, B)
        Noise standard deviation of each span change (:func:`change_noise` with ``span``).
    tolerance : float >= 0
        Noise standard deviations by which a change must leave the own range.
    span : int >= 1
        Steps of each change (the ``span`` of ``own_range`` and ``noise``).
    both_ways : bool
        Also count changes above the own range.
    across : bool
        Stretch spans with an invalid end over the unseen stretch (see above).
    by_span : array-like of shape (S, B, 2), optional
        :func:`change_ranges` of the own executions: the own range per span length, for
        stretched spans (only with ``across``; row ``span - 1`` should be ``own_range``).

    Returns
    -------
    ndarray of shape (T - 1,) of bool

    Examples
    --------
    An error that falls by 0.1 per own step at most, then drops by 1 at once:

    >>> e = np.array([[3.0], [2.95], [2.9], [1.9], [1.85]])
    >>> novel_steps(e, np.ones(5, bool), [[-0.1, 0.1]], 0.01).tolist()
    [False, False, True, False]

    The drop unseen (frames 2 and 3 lost), found across the gap:

    >>> seen = np.array([True, True, False, False, True])
    >>> novel_steps(e, seen, [[-0.1, 0.1]], 0.01).tolist()
    [False, False, False, False]
    >>> novel_steps(e, seen, [[-0.1, 0.1]], 0.01, across=True).tolist()
    [False, True, True, True]
    """
    e, ok, sd = _checked_series(errors, "errors", valid, "valid", noise, tolerance, steps=True)
    T, B = e.shape
    lim = np.asarray(own_range, dtype=np.float64)
    if lim.shape != (B, 2) or not np.all(lim[:, 0] <= lim[:, 1]):
        raise ValueError(f"own_range must be (B, 2) = ({B}, 2) [min, max] rows; got {lim}")
    t = np.arange(T - 1)
    a = np.clip(t - span // 2, 0, T - 1)
    b = np.clip(a + span, 0, T - 1)
    scale = np.ones((T - 1, 1))
    if across:
        idx = np.arange(T)
        before = np.maximum.accumulate(np.where(ok, idx, -1))  # last valid frame <= i
        after = np.minimum.accumulate(np.where(ok, idx, T)[::-1])[::-1]  # first valid >= i
        a, b = before[a], after[b]
        good = (a >= 0) & (b < T)
        a, b = np.where(good, a, 0), np.where(good, b, T - 1)
        scale = np.maximum(1.0, (b - a) / span)[:, None]
    low, high = lim[:, 0] * scale, lim[:, 1] * scale
    if across and by_span is not None:
        bs = np.asarray(by_span, dtype=np.float64)
        if bs.ndim != 3 or bs.shape[1:] != (B, 2) or bs.shape[0] < 1:
            raise ValueError(f"by_span must have shape (S, {B}, 2); got {bs.shape}")
        m = b - a
        stretched = (m > span)[:, None]
        low = np.where(stretched, _across_limit(bs, m, 0), low)
        high = np.where(stretched, _across_limit(bs, m, 1), high)
    d = e[b] - e[a]
    out = d < low - tolerance * sd
    if both_ways:
        out |= d > high + tolerance * sd
    return out.any(axis=1) & ok[a] & ok[b]


def novel_rises(
    values: Any,
    seen: Any,
    by_span: Any,
    noise: Any,
    tolerance: float = NOVELTY_TOLERANCE,
    span: int = 1,
    across: bool = False,
    margin: float = 0.0,
) -> np.ndarray:
    r"""Steps over which a perception field rose beyond anything the imitator's own life did.

    The field's change between two seen frames a < b is held against the own largest rise
    over ``b - a`` steps (``by_span``, linear beyond its longest span) plus ``margin`` plus
    ``tolerance`` times its noise :math:`\sqrt{\sigma_a^2 + \sigma_b^2}` (``noise``: per
    frame, from :func:`~sporadic.imitation.step_votes.value_noise`). The ``margin`` is a
    rise the perception itself does not resolve: the perspective transform puts a ball
    seen less than ``floor_tolerance`` above the floor on it, so a noise spike it lets
    through, smoothed, raises ``h_b`` by up to that much at frames whose bootstrap spread
    is near 0. Two kinds of pairs:

    * the ``span`` steps centred on step t, both ends seen: step t is novel if the field
      rose beyond that (as :func:`novel_steps` for the errors);
    * with ``across``, the two seen frames around each stretch not seen: every step of the
      stretch is novel if the field rose across it beyond that (the rise happened while
      the demonstrator was not seen, and only there; a span reaching into the stretch from
      one side is not counted, so the evidence stays where the rise was).

    A fall is not counted: what the imitator cannot do is raise the field (the ball's height
    ``h_b``: it cannot lift); a ball set down again ends what a rise began.

    Parameters
    ----------
    values : array-like of shape (T, F)
        The fields on the observed episode.
    seen : array-like of shape (T,) of bool
        Which frames were seen (frames bridged by interpolation are not).
    by_span : array-like of shape (S, F, 2)
        :func:`change_ranges` of the fields over the imitator's own life.
    noise : float or array-like of shape (T, F)
        Noise standard deviation of each field at each frame.
    tolerance : float >= 0
        Noise standard deviations by which a rise must exceed the own largest.
    span : int >= 1
        Steps of the centred spans.
    across : bool
        Also the rises across stretches not seen.
    margin : float >= 0
        Added to the own largest rise (in the field's units).

    Returns
    -------
    ndarray of shape (T - 1,) of bool

    Examples
    --------
    The own life never raised the field by more than 0.01; the demonstrator raises it by
    0.4, partly while unseen (frames 3 and 4):

    >>> own = change_ranges([[0.0], [0.01], [0.0], [0.0], [0.01], [0.0]], max_span=5)
    >>> h = np.array([[0.0], [0.0], [0.1], [0.3], [0.4], [0.4], [0.4]])
    >>> seen = np.array([True, True, True, False, False, True, True])
    >>> novel_rises(h, seen, own, 0.01, span=1).astype(int).tolist()
    [0, 1, 0, 0, 0, 0]
    >>> novel_rises(h, seen, own, 0.01, span=1, across=True).astype(int).tolist()
    [0, 1, 1, 1, 1, 0]
    >>> novel_rises(np.zeros((7, 1)), seen, own, 0.01, span=1, across=True).any()
    np.False_
    """
    v, ok, sd = _checked_series(values, "values", seen, "seen", noise, tolerance, steps=False)
    T, F = v.shape
    bs = np.asarray(by_span, dtype=np.float64)
    if bs.ndim != 3 or bs.shape[1:] != (F, 2) or bs.shape[0] < 1:
        raise ValueError(f"by_span must have shape (S, {F}, 2); got {bs.shape}")
    if isinstance(span, bool) or not isinstance(span, int | np.integer) or span < 1:
        raise ValueError(f"span must be an int >= 1; got {span!r}")
    if not (math.isfinite(margin) and margin >= 0):
        raise ValueError(f"margin must be a finite number >= 0; got {margin!r}")

    def risen(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        m = np.maximum(b - a, 1)
        own = _across_limit(bs, m, 1) + margin
        thr = own + tolerance * np.sqrt(sd[a] ** 2 + sd[b] ** 2)
        return ((v[b] - v[a]) > thr).any(axis=1)

    t = np.arange(T - 1)
    a = np.clip(t - span // 2, 0, T - 1)
    b = np.clip(a + span, 0, T - 1)
    out = risen(a, b) & ok[a] & ok[b] & (b > a)
    if across:
        idx = np.flatnonzero(ok)
        if idx.size >= 2:
            g0, g1 = idx[:-1], idx[1:]
            gap = g1 - g0 > 1
            g0, g1 = g0[gap], g1[gap]
            up = risen(g0, g1)
            for lo, hi in zip(g0[up], g1[up], strict=True):
                out[lo:hi] = True
    return out


def rising_steps(
    values: Any,
    seen: Any,
    by_span: Any,
    noise: Any,
    tolerance: float = NOVELTY_TOLERANCE,
    span: int = 1,
    margin: float = 0.0,
) -> np.ndarray:
    """Steps inside a seen rise of a field beyond the own (:func:`novel_rises` on both sides).

    Step t is inside when the field rose beyond the own range (as in :func:`novel_rises`,
    both ends seen) over the ``span`` steps ending just after it, ``[t + 1 - span, t + 1]``,
    and over the ``span`` steps starting at it, ``[t, t + span]``. The centred span of
    :func:`novel_rises` flags about ``span / 2`` steps on either side of a rise as well;
    these are not inside. Steps within ``span / 2`` of the episode's ends are never inside.

    Examples
    --------
    A rise over frames 10-16 (steps 10-15), seen throughout:

    >>> h = np.clip((np.arange(30.0) - 10) / 6, 0, 1)[:, None] * 0.4
    >>> own = np.zeros((10, 1, 2))
    >>> np.flatnonzero(rising_steps(h, np.ones(30, bool), own, 0.01, span=5)).tolist()
    [10, 11, 12, 13, 14, 15]
    >>> np.flatnonzero(novel_rises(h, np.ones(30, bool), own, 0.01, span=5)).tolist()
    [8, 9, 10, 11, 12, 13, 14, 15, 16, 17]
    """
    centred = novel_rises(values, seen, by_span, noise, tolerance, span, margin=margin)
    out = np.zeros_like(centred)
    h = span // 2
    n = centred.shape[0]
    # the span ending just after step t is the one centred on t - back, the span starting
    # at t the one centred on t + ahead
    back, ahead = span - 1 - h, h
    if n > back + ahead:
        out[back:n - ahead] = centred[:n - back - ahead] & centred[back + ahead:]
    return out
