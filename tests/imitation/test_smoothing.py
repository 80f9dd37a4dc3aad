"""The RTS track smoother: exact against dense Gaussian conditioning, better than the raw track."""

from __future__ import annotations

import numpy as np
import pytest

from sporadic.imitation.smoothing import rts_smooth


def _dense_posterior(t, y, seen, r, q, p0, v0):
    """Posterior of the positions by conditioning the joint Gaussian of the whole track."""
    T = t.shape[0]
    first = int(np.flatnonzero(seen)[0])
    mu0 = np.array([y[first], 0.0])
    # z = M w, w = (z_1, noise_2, ..., noise_T), all independent
    M = np.zeros((2 * T, 2 * T))
    cov_w = np.zeros((2 * T, 2 * T))
    cov_w[:2, :2] = np.diag([p0 ** 2, v0 ** 2])
    M[:2, :2] = np.eye(2)
    for k in range(1, T):
        d = t[k] - t[k - 1]
        F = np.array([[1.0, d], [0.0, 1.0]])
        M[2 * k:2 * k + 2] = F @ M[2 * k - 2:2 * k]
        M[2 * k:2 * k + 2, 2 * k:2 * k + 2] += np.eye(2)
        cov_w[2 * k:2 * k + 2, 2 * k:2 * k + 2] = q * np.array(
            [[d ** 3 / 3, d ** 2 / 2], [d ** 2 / 2, d]])
    mean = M[:, :2] @ mu0
    cov = M @ cov_w @ M.T
    H = np.zeros((int(seen.sum()), 2 * T))
    H[np.arange(H.shape[0]), 2 * np.flatnonzero(seen)] = 1.0
    S = H @ cov @ H.T + r ** 2 * np.eye(H.shape[0])
    K = np.linalg.solve(S, H @ cov).T
    post_mean = mean + K @ (y[seen] - H @ mean)
    post_cov = cov - K @ H @ cov
    return post_mean[::2], np.sqrt(np.diag(post_cov)[::2]), post_cov[::2, ::2]


@pytest.mark.parametrize("q", [1e-3, 0.5, 20.0])
def test_rts_equals_dense_gaussian_conditioning_with_gaps(q):
    rng = np.random.default_rng(3)
    T = 40
    t = np.cumsum(rng.uniform(0.05, 0.15, T))
    seen = np.ones(T, bool)
    seen[:3] = False      # before the first sight
    seen[12:20] = False   # a gap
    seen[-4:] = False     # after the last sight
    y = np.cumsum(rng.normal(0, 0.1, T))
    est = rts_smooth(t, y, seen, 0.05, q, init_position_std=10.0, init_velocity_std=1.0)
    mean, std, _ = _dense_posterior(t, y, seen, 0.05, q, 10.0, 1.0)
    np.testing.assert_allclose(est.mean[:, 0], mean, rtol=1e-7, atol=1e-8)
    np.testing.assert_allclose(est.std[:, 0], std, rtol=1e-6, atol=1e-8)
    # the bridge: its variance peaks inside the gap (far above the seen frames' unless the
    # motion is nearly deterministic) and grows without bound past the last sight
    gap = est.std[11:21, 0]
    assert gap.argmax() in range(3, 7)
    if q >= 0.5:
        assert gap.max() > 2 * est.std[8, 0]
    assert np.all(np.diff(est.std[-5:, 0]) > 0)


def test_rts_channels_are_independent_and_each_exact():
    rng = np.random.default_rng(5)
    T = 25
    t = np.arange(T) * 0.1
    seen = rng.random(T) > 0.3
    seen[0] = True
    y = rng.normal(0, 1, (T, 3))
    r, q = np.array([0.02, 0.1, 0.5]), np.array([0.5, 2.0, 1e-2])
    est = rts_smooth(t, y, seen, r, q, init_position_std=5.0)
    for c in range(3):
        one = rts_smooth(t, y[:, c], seen, r[c], q[c], init_position_std=5.0)
        np.testing.assert_allclose(est.mean[:, c], one.mean[:, 0], rtol=1e-12)
        mean, std, _ = _dense_posterior(t, y[:, c], seen, r[c], q[c], 5.0, 1.0)
        np.testing.assert_allclose(est.mean[:, c], mean, rtol=1e-7, atol=1e-8)
        np.testing.assert_allclose(est.std[:, c], std, rtol=1e-6, atol=1e-8)


def test_rts_posterior_draws_have_the_exact_posterior_covariance():
    rng = np.random.default_rng(8)
    T = 12
    t = np.arange(T) * 0.1
    seen = np.ones(T, bool)
    seen[4:8] = False
    y = rng.normal(0, 0.2, T)
    est = rts_smooth(t, y, seen, 0.05, 1.0, init_position_std=3.0, draws=20000,
                     rng=np.random.default_rng(0))
    mean, _, cov = _dense_posterior(t, y, seen, 0.05, 1.0, 3.0, 1.0)
    s = est.samples[:, :, 0]
    np.testing.assert_allclose(s.mean(axis=0), mean, atol=4 * np.sqrt(cov.diagonal().max() / 2e4))
    np.testing.assert_allclose(np.cov(s.T), cov, atol=0.05 * cov.diagonal().max())


def test_rts_rejects_bad_input_with_clear_errors():
    t = np.arange(3) * 0.1
    with pytest.raises(ValueError, match="no frame is seen"):
        rts_smooth(t, np.zeros(3), np.zeros(3, bool), 0.1, 1.0)
    with pytest.raises(ValueError, match="strictly increasing"):
        rts_smooth(t[::-1], np.zeros(3), np.ones(3, bool), 0.1, 1.0)
    with pytest.raises(ValueError, match="accel_density"):
        rts_smooth(t, np.zeros(3), np.ones(3, bool), 0.1, -1.0)
    with pytest.raises(ValueError, match="rng"):
        rts_smooth(t, np.zeros(3), np.ones(3, bool), 0.1, 1.0, draws=2)
