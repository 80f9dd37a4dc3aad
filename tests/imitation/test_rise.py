"""The "worth imitating" rise test: its false-acceptance rate on flat well-being is its level."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sporadic.imitation import worth_imitating
from sporadic.imitation.rise import rise_test

N_EPISODES = 2000


def _false_acceptance(noise: float, level: float, n: int, rng: np.random.Generator,
                      drift: float = 0.0) -> float:
    base = 0.5 + drift * np.arange(n)
    hits = 0
    for _ in range(N_EPISODES):
        e = np.clip(base + rng.normal(0.0, noise, n), 0.0, 1.0)
        hits += rise_test(e, noise_std=noise, level=level).accepted
    return hits / N_EPISODES


@settings(max_examples=6, deadline=None, derandomize=True)
@given(noise=st.floats(0.002, 0.08), level=st.sampled_from([0.01, 0.05]),
       n=st.integers(20, 400), seed=st.integers(0, 2 ** 16))
def test_false_acceptance_on_flat_wellbeing_is_at_most_the_level(noise, level, n, seed):
    rate = _false_acceptance(noise, level, n, np.random.default_rng(seed))
    # binomial upper bound: level + 3 standard errors
    assert rate <= level + 3 * math.sqrt(level * (1 - level) / N_EPISODES)


def test_a_draining_battery_is_refused_and_the_reason_says_why():
    e = 0.5 - 2e-4 * np.arange(600) + np.random.default_rng(0).normal(0, 0.01, 600)
    t = rise_test(e, noise_std=0.01)
    assert not t.accepted
    assert "no rise beyond the observation noise" in t.reason and "sd 0.01" in t.reason
    assert _false_acceptance(0.01, 0.01, 600, np.random.default_rng(1), drift=-2e-5) < 0.002


@pytest.mark.parametrize("noise", [0.01, 0.02, 0.04])
def test_a_delivery_seen_in_the_last_frame_only_is_accepted(noise):
    # a delivery raises the well-being by 0.4 (DELIVERY_GAIN 0.8 over two drives)
    rng = np.random.default_rng(2)
    for _ in range(200):
        e = 0.5 + rng.normal(0, noise, 240)
        e[-1] += 0.4
        t = rise_test(e, noise_std=noise)
        assert t.accepted and t.last == 1 and t.first == 10, t.reason


def test_unseen_frames_are_not_used():
    e = np.full(50, 0.5)
    e[-5:] = 0.9           # filled in where it was not seen
    seen = np.ones(50, bool)
    seen[-5:] = False
    assert rise_test(e, noise_std=0.01).accepted
    assert not rise_test(e, seen=seen, noise_std=0.01).accepted
    t = rise_test(e, seen=np.eye(50, dtype=bool)[0], noise_std=0.01)
    assert not t.accepted and "seen in 1 frame" in t.reason


def test_zero_noise_is_alg1_as_printed_on_two_frames():
    assert worth_imitating([0.2, 0.6]) and not worth_imitating([0.6, 0.2])
    assert not worth_imitating([0.5, 0.5])


def test_rise_test_rejects_bad_arguments():
    with pytest.raises(ValueError, match="level"):
        rise_test([0.1, 0.2], level=0.0)
    with pytest.raises(ValueError, match="noise_std"):
        rise_test([0.1, 0.2], noise_std=-1.0)
    with pytest.raises(ValueError, match="stretch"):
        rise_test([0.1, 0.2], stretch=0)
    with pytest.raises(ValueError, match="seen"):
        rise_test([0.1, 0.2], seen=[True])
