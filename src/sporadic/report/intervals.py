"""Confidence intervals of a condition's metric over the seeds of a sweep.

Two intervals, chosen by what the trials measured (:func:`estimate`):

- a metric every trial reports as true/false (``reached``, ``link_found``...) is a count of
  successes k in n independent trials: its proportion p = k/n gets the Wilson score
  interval (Wilson 1927)

      (p + z²/2n ± z sqrt(p(1-p)/n + z²/4n²)) / (1 + z²/n),   z = Φ⁻¹((1+c)/2),

  which stays inside [0, 1] and is not empty at k = 0 or k = n, where the normal
  approximation is;
- any other number gets the Student t interval of the mean,
  mean ± t_{(1+c)/2, n-1} s / sqrt(n), s the sample standard deviation (ddof = 1).

Trials that report nothing for the metric (``None``, as ``seconds_to_goal`` of a learner
that never reached the goal) are counted apart (``n_missing``); the interval is over the
others, so a reader sees both numbers. One value gives no interval.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["METHODS", "Estimate", "estimate", "t_half_width", "t_interval", "wilson_interval"]

METHODS = {
    "t": "Student t interval of the mean over seeds",
    "wilson": "Wilson score interval of the proportion of trials",
}
"""How each interval is computed (the ``method`` of an :class:`Estimate`)."""


def _check_confidence(confidence: float) -> None:
    if not 0 < confidence < 1:
        raise ValueError(f"confidence must be in (0, 1), got {confidence}")


def t_half_width(std: Any, n: int, confidence: float = 0.95) -> Any:
    """Half-width t_{(1+c)/2, n-1} * std / sqrt(n) of a t interval; ``std`` may be an array.

    Examples
    --------
    >>> round(float(t_half_width(1.0, 4)), 4)
    1.5912
    """
    from scipy import stats

    _check_confidence(confidence)
    if n < 2:
        raise ValueError(f"a t interval needs n >= 2 values, got n={n}")
    return stats.t.ppf(0.5 + confidence / 2, n - 1) * np.asarray(std, dtype=float) / math.sqrt(n)


def t_interval(values: Sequence[float], confidence: float = 0.95) -> tuple[float, float, float]:
    """(mean, low, high): the Student t interval of the mean of ``values`` (n >= 2).

    Examples
    --------
    >>> m, lo, hi = t_interval([1.0, 2.0, 3.0])
    >>> m, round(lo, 4), round(hi, 4)
    (2.0, -0.4841, 4.4841)
    """
    v = np.asarray(values, dtype=float)
    if v.ndim != 1 or v.size < 2:
        raise ValueError(f"a t interval needs n >= 2 values, got {v.size}")
    if not np.all(np.isfinite(v)):
        raise ValueError(f"values must be finite, got {v.tolist()}")
    mean = float(v.mean())
    half = float(t_half_width(v.std(ddof=1), v.size, confidence))
    return mean, mean - half, mean + half


def wilson_interval(k: int, n: int, confidence: float = 0.95) -> tuple[float, float, float]:
    """(k/n, low, high): the Wilson score interval of a proportion of k successes in n.

    Examples
    --------
    >>> p, lo, hi = wilson_interval(0, 4)
    >>> p, lo, round(hi, 4)
    (0.0, 0.0, 0.4899)
    """
    from scipy import stats

    _check_confidence(confidence)
    if n < 1 or not 0 <= k <= n:
        raise ValueError(f"need 0 <= k <= n and n >= 1, got k={k}, n={n}")
    z = float(stats.norm.ppf(0.5 + confidence / 2))
    p = k / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    # exact at the ends (where the formula gives 0 and 1 up to rounding)
    lo = 0.0 if k == 0 else max(0.0, centre - half)
    hi = 1.0 if k == n else min(1.0, centre + half)
    return p, lo, hi


@dataclass(frozen=True)
class Estimate:
    """A condition's metric over its trials.

    Attributes
    ----------
    n : int
        Trials that reported a value (the interval is over these).
    n_missing : int
        Trials that reported nothing (``None``).
    mean : float or None
        Mean of the values (the proportion for true/false values).
    low, high : float or None
        The confidence interval; ``None`` with fewer than two values.
    method : str
        ``"t"`` or ``"wilson"`` (see :data:`METHODS`).
    """

    n: int
    n_missing: int
    mean: float | None
    low: float | None
    high: float | None
    method: str


def estimate(values: Sequence[Any], confidence: float = 0.95) -> Estimate | None:
    """The mean and confidence interval of one metric of one condition (module docstring).

    Parameters
    ----------
    values : sequence
        The metric of each trial: numbers, booleans or ``None``.
    confidence : float
        Coverage of the interval, in (0, 1).

    Returns
    -------
    Estimate, or None if a value is neither a number, a boolean nor ``None`` (not a metric
    to summarise: a name, a list...) or every value is ``None``.

    Examples
    --------
    >>> estimate([True, False, True, True]).method
    'wilson'
    >>> e = estimate([1.0, None, 3.0])
    >>> e.n, e.n_missing, e.mean, e.method
    (2, 1, 2.0, 't')
    """
    _check_confidence(confidence)
    if not all(v is None or isinstance(v, bool | int | float) for v in values):
        return None
    given = [v for v in values if v is not None]
    missing = len(values) - len(given)
    if not given:
        return None
    if all(isinstance(v, bool) for v in given):
        k, n = sum(given), len(given)
        p, lo, hi = wilson_interval(k, n, confidence)
        return Estimate(n, missing, p, lo, hi, "wilson")
    x = [float(v) for v in given]
    if len(x) < 2 or not all(math.isfinite(v) for v in x):
        mean = math.fsum(x) / len(x)
        return Estimate(len(x), missing, mean, None, None, "t")
    mean, lo, hi = t_interval(x, confidence)
    return Estimate(len(x), missing, mean, lo, hi, "t")
