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


# --------------------------------------------------------------------------- recorded episodes


@pytest.fixture(scope="module")
def recorded():
    from sporadic.experiments.paper import PaperConfig, observe_demonstration

    return observe_demonstration(None, 3, "lift", PaperConfig()).episode


def _observe(episode, scale, seed, lost=0.0):
    import dataclasses

    from sporadic.experiments.paper import lose_bursts
    from sporadic.world import ObserverConfig, observe_episode

    d = ObserverConfig()
    cfg = dataclasses.replace(d, pose_noise_xy=scale * d.pose_noise_xy,
                              pose_noise_yaw=scale * d.pose_noise_yaw,
                              ball_noise=scale * d.ball_noise,
                              wellbeing_noise=scale * d.wellbeing_noise)
    seen = observe_episode(episode, target=0, observer=None, config=cfg, seed=seed)
    if lost:
        seen = lose_bursts(seen, lost, (0.5, 2.0), np.random.default_rng(seed))
    return seen


@pytest.mark.parametrize("scale", [1, 2, 3, 4])
def test_smoothing_brings_a_recorded_track_closer_to_the_truth_at_every_noise_level(
        recorded, scale):
    from sporadic.imitation.smoothing import MotionModel

    truth = recorded.robot_pose[:, 0]
    m = MotionModel()
    for seed in range(3):
        seen = _observe(recorded, scale, seed)
        c = seen.config
        est = rts_smooth(seen.times, seen.pose[:, :2], seen.visible, c.pose_noise_xy, m.xy)
        raw = np.sqrt(np.mean((seen.pose[:, :2] - truth[:, :2]) ** 2))
        rts = np.sqrt(np.mean((est.mean - truth[:, :2]) ** 2))
        assert rts < 0.7 * raw, (scale, seed, rts, raw)
        # the posterior standard deviation is honest: about the error actually made
        assert 0.5 < rts / np.sqrt(np.mean(est.std ** 2)) < 2.0


@pytest.mark.parametrize("scale", [1, 3])
def test_subjective_observations_are_closer_to_the_noise_free_ones_with_the_rts_smoother(
        recorded, scale):
    from sporadic.imitation.perspective import perspective_transform

    exact = perspective_transform(_observe(recorded, 0, 0), floor_tolerance=0.05)
    for seed in range(2):
        seen = _observe(recorded, scale, seed, lost=0.2)
        raw = perspective_transform(seen, floor_tolerance=0.05, max_gap=20)
        rts = perspective_transform(seen, floor_tolerance=0.05, smoother="rts", max_std=1.0)
        # smoothing is judged where the demonstrator was seen (inside a gap neither guess
        # can know a turn it did not see; there the posterior spread says so, below)
        both = raw.valid & rts.valid & exact.valid & seen.visible
        assert both.mean() > 0.5
        for f in ("d_z", "theta_z"):
            err_raw = np.sqrt(np.mean((raw.field(f) - exact.field(f))[both] ** 2))
            err_rts = np.sqrt(np.mean((rts.field(f) - exact.field(f))[both] ** 2))
            assert err_rts < err_raw, (f, scale, seed, err_rts, err_raw)
        # unseen stretches: the posterior spread grows into the gap, frames beyond
        # max_std are unknown
        strict = perspective_transform(seen, smoother="rts", max_std=0.03 * scale)
        assert rts.track_std[~seen.visible].mean() > rts.track_std[seen.visible].mean()
        assert not strict.valid[~seen.visible].all() and strict.valid[seen.visible].mean() > 0.9
