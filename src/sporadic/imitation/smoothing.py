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
        :math:`z_t | z_{t+1} \sim N(m_t + G_t (z_{t+1} - m^-_{t+1}), P_t - G_t P^-_{t+1} G_t^\top)`).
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

    # states (T, C, 2), covariances (T, C, 2, 2); predicted (-) and filtered
    m_pred = np.zeros((T, C, 2))
    p_pred = np.zeros((T, C, 2, 2))
    m_filt = np.zeros((T, C, 2))
    p_filt = np.zeros((T, C, 2, 2))
    first = int(np.flatnonzero(ok)[0])
    m = np.stack([y[first], np.zeros(C)], axis=1)
    p = np.zeros((C, 2, 2))
    p[:, 0, 0] = init_position_std ** 2
    p[:, 1, 1] = init_velocity_std ** 2
    fs = np.zeros((T, 2, 2))
    for k in range(T):
        if k:
            d = t[k] - t[k - 1]
            f = np.array([[1.0, d], [0.0, 1.0]])
            fs[k] = f
            m = m @ f.T
            p = f @ p @ f.T
            p[:, 0, 0] += q * d ** 3 / 3.0
            p[:, 0, 1] += q * d ** 2 / 2.0
            p[:, 1, 0] += q * d ** 2 / 2.0
            p[:, 1, 1] += q * d
        m_pred[k], p_pred[k] = m, p
        if ok[k]:
            s = p[:, 0, 0] + r2
            gain = p[:, :, 0] / s[:, None]  # (C, 2)
            m = m + gain * (y[k] - m[:, 0])[:, None]
            p = p - gain[:, :, None] * p[:, 0, :][:, None, :]
            p = 0.5 * (p + np.swapaxes(p, 1, 2))
        m_filt[k], p_filt[k] = m, p

    m_s = m_filt.copy()
    p_s = p_filt.copy()
    for k in range(T - 2, -1, -1):
        g = p_filt[k] @ fs[k + 1].T @ np.linalg.inv(p_pred[k + 1])  # (C, 2, 2)
        m_s[k] = m_filt[k] + np.einsum("cij,cj->ci", g, m_s[k + 1] - m_pred[k + 1])
        p = p_filt[k] + g @ (p_s[k + 1] - p_pred[k + 1]) @ np.swapaxes(g, 1, 2)
        p_s[k] = 0.5 * (p + np.swapaxes(p, 1, 2))
    samples = None
    if draws:
        if rng is None:
            raise ValueError("draws > 0 needs rng (a numpy Generator)")
        samples = _backward_sample(m_filt, p_filt, m_pred, p_pred, fs, int(draws), rng)
    return TrackEstimate(
        mean=m_s[:, :, 0],
        std=np.sqrt(np.maximum(p_s[:, :, 0, 0], 0.0)),
        velocity=m_s[:, :, 1],
        samples=samples,
    )


def _chol2(p: np.ndarray) -> np.ndarray:
    """Lower Cholesky factors of (..., 2, 2) covariances (clipped at 0 for round-off)."""
    a = np.sqrt(np.maximum(p[..., 0, 0], 0.0))
    b = np.where(a > 0, p[..., 1, 0] / np.where(a > 0, a, 1.0), 0.0)
    c = np.sqrt(np.maximum(p[..., 1, 1] - b * b, 0.0))
    out = np.zeros(p.shape)
    out[..., 0, 0], out[..., 1, 0], out[..., 1, 1] = a, b, c
    return out


def _backward_sample(m_filt, p_filt, m_pred, p_pred, fs, n, rng):
    T, C, _ = m_filt.shape
    out = np.empty((n, T, C))
    z = m_filt[-1] + np.einsum("cij,ncj->nci", _chol2(p_filt[-1]), rng.standard_normal((n, C, 2)))
    out[:, -1] = z[..., 0]
    for k in range(T - 2, -1, -1):
        g = p_filt[k] @ fs[k + 1].T @ np.linalg.inv(p_pred[k + 1])
        mean = m_filt[k] + np.einsum("cij,ncj->nci", g, z - m_pred[k + 1])
        cov = p_filt[k] - g @ p_pred[k + 1] @ np.swapaxes(g, 1, 2)
        cov = 0.5 * (cov + np.swapaxes(cov, 1, 2))
        z = mean + np.einsum("cij,ncj->nci", _chol2(cov), rng.standard_normal((n, C, 2)))
        out[:, k] = z[..., 0]
    return out
