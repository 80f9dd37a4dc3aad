r"""Times to a goal with censoring: Kaplan-Meier estimates and the ratios they bound.

A learner is run until its task success reaches a goal (80 %) or a cap on its experience is
spent. A trial that reached the goal gives its time; one that did not gives only "more than
what it spent" -- a right-censored time. Averaging censored times with the others (or
dividing one such mean by another) estimates nothing: it depends on the cap. The
Kaplan-Meier estimator uses both kinds (:func:`scipy.stats.ecdf` on
:class:`scipy.stats.CensoredData`), and its survival function

.. math:: \hat S(t) = \prod_{t_i \le t} \left(1 - \frac{d_i}{n_i}\right)

(:math:`d_i` trials reaching the goal at :math:`t_i`, :math:`n_i` still running) gives the
median time to the goal, :math:`\hat m = \inf\{t: \hat S(t) \le 1/2\}`, with the
confidence interval of Brookmeyer and Crowley: the times at which the pointwise band of
:math:`\hat S` (Greenwood's formula) crosses 1/2. Where fewer than half of the trials
reached the goal the median is not reached: it is only known to exceed the largest observed
time, and its interval's upper end is ``inf``; where no trial reached the goal the band is
undefined and its lower end is taken as the smallest censoring time.

A ratio of two learners' median times is stated as a bound only:
:func:`ratio_bound` gives ``low_a / high_b``, which holds where both intervals hold.

Examples
--------
>>> est = time_to_goal([100.0 * k for k in range(1, 9)] + [4000.0] * 2, [True] * 8 + [False] * 2)
>>> est.median, est.low, est.high, est.n_reached
(500.0, 300.0, 800.0, 8)
>>> never = time_to_goal([4000.0] * 3, [False] * 3)
>>> never.median, never.low
(inf, 4000.0)
>>> ratio_bound(never, est)  # the never-reaching learner's median is >= 5x longer
5.0
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["TimeToGoal", "ratio_bound", "time_to_goal"]


@dataclass(frozen=True)
class TimeToGoal:
    """Kaplan-Meier summary of the times to a goal of ``n`` trials."""

    n: int
    """Trials."""
    n_reached: int
    """Trials that reached the goal (the others are censored)."""
    median: float
    """Kaplan-Meier median time to the goal (``inf``: fewer than half reached it)."""
    low: float
    """Lower end of the median's confidence interval (the smallest censoring time when the
    median is not reached)."""
    high: float
    """Upper end of the median's confidence interval (``inf`` when the band never falls to
    one half within the observed times)."""
    min_censored: float
    """Smallest censoring time (``inf`` without censored trials)."""
    last: float
    """Largest observed time: a median not reached exceeds it."""
    confidence: float
    """Confidence level of the interval."""

    @property
    def reached_median(self) -> bool:
        """Whether the median is estimated (at least half of the trials reached the goal)."""
        return math.isfinite(self.median)

    def __str__(self) -> str:
        def f(x: float) -> str:
            return "inf" if math.isinf(x) else f"{x:,.0f}"

        head = f"{f(self.median)}" if self.reached_median else f"> {f(self.last)}"
        return (f"{head} [{f(self.low)}, {f(self.high)}] ({self.n_reached}/{self.n} reached, "
                f"{self.n - self.n_reached} censored)")


def _first_crossing(times: np.ndarray, sf: np.ndarray, level: float) -> float:
    """The first time at which the step function ``sf`` is at or below ``level``.

    Greenwood's band is undefined (NaN) only where the estimate is 0: read as 0.
    """
    idx = np.flatnonzero(np.nan_to_num(sf, nan=0.0) <= level + 1e-12)
    return float(times[idx[0]]) if idx.size else math.inf


def time_to_goal(times: Sequence[float], reached: Sequence[bool], *,
                 confidence: float = 0.95) -> TimeToGoal:
    """Kaplan-Meier median time to the goal with its confidence interval.

    Parameters
    ----------
    times : sequence of float, shape (n,)
        Per trial: the time at which it reached the goal, or (``reached`` False) the time it
        had spent when it stopped without reaching it (its censoring time).
    reached : sequence of bool, shape (n,)
        Whether each trial reached the goal.
    confidence : float
        Confidence level of the median's interval.

    Returns
    -------
    TimeToGoal
    """
    t = np.asarray(times, dtype=np.float64)
    r = np.asarray(reached, dtype=bool)
    if t.ndim != 1 or t.shape != r.shape or t.size == 0:
        raise ValueError(f"times and reached must be non-empty 1-d sequences of one length; "
                         f"got shapes {t.shape} and {r.shape}")
    if not np.all(np.isfinite(t)) or np.any(t < 0):
        raise ValueError(f"times must be finite and >= 0; got {t.tolist()}")
    if not 0 < confidence < 1:
        raise ValueError(f"confidence must be in (0, 1); got {confidence}")
    min_cens = float(t[~r].min()) if np.any(~r) else math.inf
    if not r.any():
        return TimeToGoal(int(t.size), 0, math.inf, min_cens, math.inf, min_cens,
                          float(t.max()), confidence)
    from scipy import stats  # here, not at import: scipy.stats loads in about 1 s

    res = stats.ecdf(stats.CensoredData(uncensored=t[r], right=t[~r]))
    q = res.sf.quantiles
    with warnings.catch_warnings():
        # scipy warns where Greenwood's band is undefined (S = 0 at the last event)
        warnings.simplefilter("ignore", RuntimeWarning)
        band = res.sf.confidence_interval(confidence)
    median = _first_crossing(q, res.sf.probabilities, 0.5)
    low = _first_crossing(q, band.low.probabilities, 0.5)
    high = _first_crossing(q, band.high.probabilities, 0.5)
    if math.isinf(low):
        low = min_cens  # the band stays above 1/2 while observed: beyond the censoring
    return TimeToGoal(int(t.size), int(r.sum()), median, low, high, min_cens, float(t.max()),
                      confidence)


def ratio_bound(a: TimeToGoal, b: TimeToGoal) -> float:
    """Lower bound of the ratio of median times ``a / b``: ``a.low / b.high``.

    It holds where both confidence intervals hold (at least ``2 * confidence - 1`` by
    Bonferroni). 0 when ``b``'s interval is unbounded above (nothing is bounded).
    """
    if math.isinf(b.high) or b.high <= 0:
        return 0.0
    return a.low / b.high
