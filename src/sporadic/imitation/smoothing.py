r"""Track smoothing that knows the sensor: a Rauch-Tung-Striebel smoother over pose and balls.

What the imitator sees of a demonstrator (:class:`~sporadic.world.ObservedEpisode`) is its
pose and the balls' positions with Gaussian noise of known standard deviation (the
observer's :class:`~sporadic.world.ObserverConfig`), and nothing where it was out of sight.
The imitator's estimate of the true track is the posterior of a linear-Gaussian motion
model given those observations, computed exactly by a Kalman filter and the
Rauch-Tung-Striebel (RTS) backward pass.

Model (every coordinate -- x, y, unwrapped yaw, each ball's x, y, z -- on its own)
    State :math:`z_t = (p_t, v_t)`, position and velocity; a constant-velocity model driven
    by white acceleration of spectral density :math:`q` (the motion model: how much a
    robot's or a ball's velocity can change per second), and observations of the position
    with noise :math:`r` (the sensor model) at the seen frames:

    .. math::

        z_{t+1} = F z_t + w_t,\quad F = \begin{pmatrix}1 & \Delta\\ 0 & 1\end{pmatrix},\quad
        w_t \sim N\!\left(0,\ q\begin{pmatrix}\Delta^3/3 & \Delta^2/2\\
        \Delta^2/2 & \Delta\end{pmatrix}\right),\qquad
        y_t = p_t + \epsilon_t,\ \epsilon_t \sim N(0, r^2)\ \text{(seen frames only)},

    with :math:`\Delta` the time between frames and a broad prior on :math:`z_1`
    (position standard deviation ``init_position_std``, velocity ``init_velocity_std``).

Filter and smoother
    The forward pass predicts :math:`(m^-_t, P^-_t)` and, at a seen frame, updates with the
    gain :math:`K = P^- H^\top / (H P^- H^\top + r^2)`; an unseen frame is a prediction
    only, so its variance grows with the time since the last sight. The backward pass
    :math:`G_t = P_t F^\top (P^-_{t+1})^{-1}`,
    :math:`m^s_t = m_t + G_t (m^s_{t+1} - m^-_{t+1})`,
    :math:`P^s_t = P_t + G_t (P^s_{t+1} - P^-_{t+1}) G_t^\top` gives the exact posterior
    marginals :math:`p(z_t | y_{1..T})`. Inside a gap the posterior bridges the two seen
    ends with a variance that grows towards the gap's middle; before the first and after the
    last seen frame it grows without bound. The tests hold the result to dense Gaussian
    conditioning of the whole track.

The perspective transform (:mod:`sporadic.imitation.perspective`) uses the posterior
means as the demonstrator's track and the posterior standard deviation of its position to
tell frames seen well enough from frames that are unknown.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["MotionModel", "TrackEstimate", "rts_smooth"]


@dataclass(frozen=True)
class MotionModel:
    r"""How fast the demonstrator's and the balls' velocities may change (white acceleration).

    Spectral densities :math:`q` of the constant-velocity model (see the module docstring);
    over one second a velocity wanders by about :math:`\sqrt{q}`. Chosen on the
    development seeds (docs/results.md, "Robustness").

    Attributes
    ----------
    xy : float
        The demonstrator's x and y (m²/s³).
    yaw : float
        Its unwrapped yaw (rad²/s³).
    ball : float
        Every ball coordinate (m²/s³).
    """

    xy: float = 0.5
    yaw: float = 2.0
    ball: float = 0.5

    def __post_init__(self) -> None:
        for name in ("xy", "yaw", "ball"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f"MotionModel.{name} must be a finite density >= 0; got {v!r}")


@dataclass(frozen=True, eq=False)
class TrackEstimate:
    """Posterior marginals of a smoothed track.

    Attributes
    ----------
    mean : ndarray of shape (T, C)
        Posterior mean of every coordinate's position.
    std : ndarray of shape (T, C)
        Its posterior standard deviation.
    velocity : ndarray of shape (T, C)
        Posterior mean of every coordinate's velocity (per s).
    samples : ndarray of shape (n, T, C) or None
        Draws of the positions from the joint posterior (``draws`` of :func:`rts_smooth`).
    """

    mean: np.ndarray
    std: np.ndarray
    velocity: np.ndarray
    samples: np.ndarray | None = None


def _per_channel(name: str, value: object, c: int) -> np.ndarray:
    a = np.broadcast_to(np.asarray(value, dtype=np.float64), (c,)).copy()
    if not (np.all(np.isfinite(a)) and np.all(a >= 0)):
        raise ValueError(f"{name} must be finite and >= 0 (one value or one per channel); got {a}")
    return a


def rts_smooth(
    times: object,
    values: object,
    seen: object,
    obs_std: object,
    accel_density: object,
    *,
    init_position_std: float = 1e3,
    init_velocity_std: float = 1.0,
    draws: int = 0,
    rng: np.random.Generator | None = None,
) -> TrackEstimate:
    r"""Posterior of a constant-velocity track given noisy positions at the seen frames.

    Parameters
    ----------
    times : array-like of shape (T,)
        Strictly increasing frame times (s).
    values : array-like of shape (T,) or (T, C)
        Observed positions; only the ``seen`` rows are read.
    seen : array-like of shape (T,) of bool
        Frames with an observation.
    obs_std : float or array-like of shape (C,)
        Observation noise standard deviation :math:`r` per channel (> 0 where seen; 0 is
        taken as 1e-9, a nearly exact sensor).
    accel_density : float or array-like of shape (C,)
        Spectral density :math:`q` of the white acceleration (units²/s³) per channel.
    init_position_std, init_velocity_std : float
        Prior standard deviations of the first frame's position and velocity (broad: the
        first observation decides).
    draws : int >= 0
        Number of joint posterior draws of the whole track (forward filtering, backward
        sampling: :math:`z_T \sim N(m_T, P_T)`, then
        :math:`z_t | z_{t+1} \sim N(m_t + G_t (z_{t+1} - m^-_{t+1}),
        P_t - G_t P^-_{t+1} G_t^\top)`).
    rng : numpy Generator, optional
        Source of the draws (needed when ``draws > 0``).

    Returns
    -------
    TrackEstimate
        With arrays of shape (T, C) (``(T, 1)`` for 1-D ``values``).

    Examples
    --------
    A still point seen with noise 0.1 at every frame: the smoothed variance in the middle of
    the track is far below the noise's.

    >>> t = np.arange(50) * 0.1
    >>> y = np.random.default_rng(0).normal(0.0, 0.1, 50)
    >>> est = rts_smooth(t, y, np.ones(50, bool), 0.1, 1e-6)
    >>> bool(est.std[25, 0] < 0.03), bool(abs(est.mean[25, 0]) < 0.05)
    (True, True)
    """
    t = np.asarray(times, dtype=np.float64).reshape(-1)
    y = np.asarray(values, dtype=np.float64)
    if y.ndim == 1:
        y = y[:, None]
    T = t.shape[0]
    if y.ndim != 2 or y.shape[0] != T:
        raise ValueError(f"values must have shape (T,) or (T, C) with T = {T}; got {y.shape}")
    if T < 1:
        raise ValueError("times is empty; a track needs at least one frame")
    if T > 1 and not np.all(np.diff(t) > 0):
        raise ValueError("times must be strictly increasing")
    ok = np.asarray(seen, dtype=bool).reshape(-1)
    if ok.shape != (T,):
        raise ValueError(f"seen must have shape ({T},); got {ok.shape}")
    if not ok.any():
        raise ValueError("no frame is seen; there is nothing to smooth")
    if not np.all(np.isfinite(y[ok])):
        raise ValueError("values must be finite at the seen frames")
    C = y.shape[1]
    r2 = np.maximum(_per_channel("obs_std", obs_std, C), 1e-9) ** 2
    q = _per_channel("accel_density", accel_density, C)
    for name, v in (("init_position_std", init_position_std),
                    ("init_velocity_std", init_velocity_std)):
        if not (np.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be finite and > 0; got {v!r}")

    cov = _covariances(t, ok, r2, q, float(init_position_std), float(init_velocity_std))
    k0, k1, g, fvar, svar = cov["k0"], cov["k1"], cov["g"], cov["fvar"], cov["svar"]
    # forward means (the gains do not depend on the data: cached above)
    mf = np.empty((T, 2, C))
    mp = np.empty((T, 2, C))
    first = int(np.flatnonzero(ok)[0])
    m0, m1 = y[first].copy(), np.zeros(C)
    for k in range(T):
        if k:
            m0 = m0 + (t[k] - t[k - 1]) * m1
        mp[k, 0], mp[k, 1] = m0, m1
        if ok[k]:
            inn = y[k] - m0
            m0 = m0 + k0[k] * inn
            m1 = m1 + k1[k] * inn
        mf[k, 0], mf[k, 1] = m0, m1
    ms = mf.copy()
    for k in range(T - 2, -1, -1):
        e0 = ms[k + 1, 0] - mp[k + 1, 0]
        e1 = ms[k + 1, 1] - mp[k + 1, 1]
        gk = g[k]
        ms[k, 0] = mf[k, 0] + gk[0] * e0 + gk[1] * e1
        ms[k, 1] = mf[k, 1] + gk[2] * e0 + gk[3] * e1
    samples = None
    if draws:
        if rng is None:
            raise ValueError("draws > 0 needs rng (a numpy Generator)")
        samples = _backward_sample(mf, mp, g, fvar, cov["bchol"], int(draws), rng)
    return TrackEstimate(
        mean=ms[:, 0].copy(),
        std=np.sqrt(np.maximum(svar[:, 0], 0.0)),
        velocity=ms[:, 1].copy(),
        samples=samples,
    )


_CACHE: dict = {}
_CACHE_SIZE = 8


def _chol(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Lower Cholesky factors (l00, l10, l11) of [[a, b], [b, c]] (round-off clipped at 0)."""
    l00 = np.sqrt(np.maximum(a, 0.0))
    l10 = np.where(l00 > 0, b / np.where(l00 > 0, l00, 1.0), 0.0)
    l11 = np.sqrt(np.maximum(c - l10 * l10, 0.0))
    return np.stack([l00, l10, l11])


def _sandwich(g, da, db, dc):
    """Entries (00, 01, 11) of G D G^T for G = g (4, C) row-major and symmetric D."""
    g00, g01, g10, g11 = g
    h00, h01 = g00 * da + g01 * db, g00 * db + g01 * dc
    h10, h11 = g10 * da + g11 * db, g10 * db + g11 * dc
    return h00 * g00 + h01 * g01, h00 * g10 + h01 * g11, h10 * g10 + h11 * g11


def _covariances(t, ok, r2, q, p0, v0) -> dict:
    """Filter gains, smoother gains and variances of the model.

    They depend on the frame times and the seen mask, never on the data, so repeated calls
    on one episode (the posterior draws of the vote noise) share them.
    """
    key = (t.tobytes(), ok.tobytes(), r2.tobytes(), q.tobytes(), p0, v0)
    hit = _CACHE.get(key)
    if hit is not None:
        return hit
    T, C = t.shape[0], r2.shape[0]
    pa, pb, pc = (np.empty((T, C)) for _ in range(3))
    fa, fb, fc = (np.empty((T, C)) for _ in range(3))
    k0, k1 = np.zeros((T, C)), np.zeros((T, C))
    a, b, c = np.full(C, p0 * p0), np.zeros(C), np.full(C, v0 * v0)
    for k in range(T):
        if k:
            d = t[k] - t[k - 1]
            a = a + 2 * d * b + d * d * c + q * d ** 3 / 3.0
            b = b + d * c + q * d * d / 2.0
            c = c + q * d
        pa[k], pb[k], pc[k] = a, b, c
        if ok[k]:
            s = a + r2
            k0[k], k1[k] = a / s, b / s
            a, b, c = a - k0[k] * a, b - k0[k] * b, c - k1[k] * b
        fa[k], fb[k], fc[k] = a, b, c
    g = np.zeros((T, 4, C))
    sa, sb, sc = fa.copy(), fb.copy(), fc.copy()
    bchol = np.zeros((T, 3, C))
    for k in range(T - 2, -1, -1):
        d = t[k + 1] - t[k]
        m00, m01, m10, m11 = fa[k] + d * fb[k], fb[k], fb[k] + d * fc[k], fc[k]
        det = pa[k + 1] * pc[k + 1] - pb[k + 1] ** 2
        g00 = (m00 * pc[k + 1] - m01 * pb[k + 1]) / det
        g01 = (m01 * pa[k + 1] - m00 * pb[k + 1]) / det
        g10 = (m10 * pc[k + 1] - m11 * pb[k + 1]) / det
        g11 = (m11 * pa[k + 1] - m10 * pb[k + 1]) / det
        g[k] = g00, g01, g10, g11
        xa, xb, xc = _sandwich(g[k], sa[k + 1] - pa[k + 1], sb[k + 1] - pb[k + 1],
                               sc[k + 1] - pc[k + 1])
        sa[k], sb[k], sc[k] = fa[k] + xa, fb[k] + xb, fc[k] + xc
        ya, yb, yc = _sandwich(g[k], pa[k + 1], pb[k + 1], pc[k + 1])
        bchol[k] = _chol(fa[k] - ya, fb[k] - yb, fc[k] - yc)
    bchol[T - 1] = _chol(fa[-1], fb[-1], fc[-1])
    out = {"k0": k0, "k1": k1, "g": g, "fvar": np.stack([fa, fb, fc], axis=1),
           "svar": np.stack([sa, sb, sc], axis=1), "bchol": bchol}
    if len(_CACHE) >= _CACHE_SIZE:
        _CACHE.pop(next(iter(_CACHE)))
    _CACHE[key] = out
    return out


def _backward_sample(mf, mp, g, fvar, bchol, n, rng):
    """Forward filtering, backward sampling: n joint posterior draws of the positions."""
    T, _, C = mf.shape
    out = np.empty((n, T, C))
    eps = rng.standard_normal((T, 2, n, C))
    lc = bchol[-1]
    z0 = mf[-1, 0] + lc[0] * eps[-1, 0]
    z1 = mf[-1, 1] + lc[1] * eps[-1, 0] + lc[2] * eps[-1, 1]
    out[:, -1] = z0
    for k in range(T - 2, -1, -1):
        e0, e1 = z0 - mp[k + 1, 0], z1 - mp[k + 1, 1]
        gk, lc = g[k], bchol[k]
        m0 = mf[k, 0] + gk[0] * e0 + gk[1] * e1
        m1 = mf[k, 1] + gk[2] * e0 + gk[3] * e1
        z0 = m0 + lc[0] * eps[k, 0]
        z1 = m1 + lc[1] * eps[k, 0] + lc[2] * eps[k, 1]
        out[:, k] = z0
    return out
