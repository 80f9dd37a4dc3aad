r"""A rise that is real: Alg. 1's "worth imitating" (:math:`e_1 < e_T`) as a one-sided test.

Alg. 1 takes an episode as worth imitating when the demonstrator's well-being rose,
:math:`e_1 < e_T`. Seen from outside, every :math:`e_t` carries the observer's noise
(standard deviation :math:`\sigma`, :class:`~sporadic.world.ObserverConfig`), and two
single noisy samples compare the wrong way half of the time when nothing changed. The
rise is therefore tested against what the noise explains.

Test
    Let :math:`\bar e_F` be the mean of the first :math:`m` seen well-beings (``stretch``,
    at most half of the seen frames) and :math:`\bar e_{L,k}` the mean of the last
    :math:`k` seen ones, :math:`k = 1 .. m` (a delivery may come at the very end of what
    was seen, so the last stretch's length is not fixed in advance). Under
    :math:`H_0` (no rise: the well-being is flat, the seen values are the same level plus
    independent :math:`N(0, \sigma^2)` noise)

    .. math::

        z_k = \frac{\bar e_{L,k} - \bar e_F}{\sigma \sqrt{1/m + 1/k}} \sim N(0, 1),

    and the rise is accepted when :math:`\max_k z_k > \Phi^{-1}(1 - \alpha / m)`: a
    one-sided test at level :math:`\alpha` (``level``), Bonferroni-corrected over the
    :math:`m` lengths, so its false-acceptance rate on flat well-being is at most
    :math:`\alpha`. A well-being that falls (a battery draining) only lowers the
    :math:`z_k`. With :math:`\sigma = 0` (a perfect sensor) the rise is accepted when some
    :math:`\bar e_{L,k} > \bar e_F`.

The result (:class:`RiseTest`) says why an episode was refused.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.special import ndtri

__all__ = ["RISE_LEVEL", "RISE_STRETCH", "RiseTest", "rise_test"]

RISE_LEVEL = 0.01
r"""Default level :math:`\alpha` of the one-sided test."""
RISE_STRETCH = 10
"""Default length (seen frames, 1 s at 10 Hz) of the first stretch and the longest last one."""


@dataclass(frozen=True)
class RiseTest:
    r"""Outcome of :func:`rise_test`.

    Attributes
    ----------
    accepted : bool
        The well-being rose beyond what the noise explains (worth imitating).
    reason : str
        Why, in words.
    rise : float
        :math:`\bar e_{L,k} - \bar e_F` at the most significant ``k``.
    z : float
        Its :math:`z_k` (inf with zero noise and a rise, -inf or 0 without).
    critical : float
        :math:`\Phi^{-1}(1 - \alpha / m)`.
    level : float
        :math:`\alpha`.
    first, last : int
        :math:`m` and the most significant :math:`k` (seen frames).
    """

    accepted: bool
    reason: str
    rise: float
    z: float
    critical: float
    level: float
    first: int
    last: int


def rise_test(
    wellbeing: object,
    seen: object = None,
    noise_std: float = 0.0,
    *,
    level: float = RISE_LEVEL,
    stretch: int = RISE_STRETCH,
) -> RiseTest:
    r"""Test that the well-being rose beyond observation noise (see the module docstring).

    Parameters
    ----------
    wellbeing : array-like of shape (T,)
        The demonstrator's observed well-being.
    seen : array-like of shape (T,) of bool, optional
        Frames where it was seen (others, filled in, are not used); default all.
    noise_std : float >= 0
        Standard deviation of the noise on each seen value.
    level : float in (0, 1)
        :math:`\alpha`.
    stretch : int >= 1
        :math:`m`, the first stretch's length and the longest last one (capped at half the
        seen frames).

    Returns
    -------
    RiseTest

    Examples
    --------
    >>> flat = 0.5 + 0.01 * np.random.default_rng(0).standard_normal(200)
    >>> rise_test(flat, noise_std=0.01).accepted
    False
    >>> delivered = flat.copy(); delivered[-1] += 0.4
    >>> t = rise_test(delivered, noise_std=0.01)
    >>> t.accepted, t.last
    (True, 1)
    """
    try:
        e = np.asarray(wellbeing, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(
            f"wellbeing must be a numeric 1-D array; got {type(wellbeing).__name__}"
        ) from exc
    if e.ndim != 1 or e.size < 2:
        raise ValueError(
            f"wellbeing must be a 1-D array with at least 2 entries (e_1 and e_T); "
            f"got shape {e.shape}"
        )
    ok = np.ones(e.size, bool) if seen is None else np.asarray(seen, dtype=bool).reshape(-1)
    if ok.shape != e.shape:
        raise ValueError(f"seen must have the shape of wellbeing {e.shape}; got {ok.shape}")
    if not np.isfinite(e[ok]).all():
        raise ValueError("wellbeing must be finite (no NaN or inf)")
    if not (math.isfinite(noise_std) and noise_std >= 0):
        raise ValueError(f"noise_std must be a finite standard deviation >= 0; got {noise_std!r}")
    if not 0.0 < level < 1.0:
        raise ValueError(f"level must lie in (0, 1); got {level!r}")
    if isinstance(stretch, bool) or not isinstance(stretch, int | np.integer) or stretch < 1:
        raise ValueError(f"stretch must be an int >= 1 (seen frames); got {stretch!r}")
    v = e[ok]
    if v.size < 2:
        return RiseTest(False, f"the well-being was seen in {v.size} frame(s); a rise needs "
                        "at least 2", 0.0, -math.inf, math.inf, level, 0, 0)
    m = int(min(stretch, v.size // 2))
    crit = float(-ndtri(level / m))  # the normal's isf, without importing scipy.stats
    first = float(v[:m].mean())
    k = np.arange(1, m + 1)
    last = np.cumsum(v[::-1][:m]) / k
    rise = last - first
    if noise_std > 0:
        z = rise / (noise_std * np.sqrt(1.0 / m + 1.0 / k))
    else:
        z = np.where(rise > 0, math.inf, np.where(rise < 0, -math.inf, 0.0))
    best = int(np.argmax(z))
    zb, rb = float(z[best]), float(rise[best])
    accepted = zb > crit
    span = f"the first {m} and the last {best + 1} seen frame(s)"
    if accepted:
        reason = (f"the well-being rose by {rb:.3f} between {span} (z = {zb:.2f} > {crit:.2f}, "
                  f"one-sided level {level})")
    else:
        reason = (f"no rise beyond the observation noise (sd {noise_std:.3g}): best z = "
                  f"{zb:.2f} <= {crit:.2f} (one-sided level {level}, change {rb:+.3f} between "
                  f"{span})")
    return RiseTest(bool(accepted), reason, rb, zb, crit, float(level), m, best + 1)
