"""The sweep report's confidence intervals against scipy's own."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from sporadic.report.fig_learning import mean_band
from sporadic.report.intervals import estimate, t_half_width, t_interval, wilson_interval


@pytest.mark.parametrize("n", [2, 3, 5, 30])
@pytest.mark.parametrize("confidence", [0.9, 0.95, 0.99])
def test_t_interval_is_scipys_t_interval_of_the_mean(n, confidence):
    x = np.random.default_rng(n).normal(3.0, 2.0, size=n)
    mean, lo, hi = t_interval(x.tolist(), confidence)
    want = stats.t.interval(confidence, n - 1, loc=x.mean(), scale=stats.sem(x))
    assert mean == pytest.approx(x.mean(), rel=1e-12)
    assert (lo, hi) == pytest.approx(want, rel=1e-12, abs=1e-12)


@settings(max_examples=200, deadline=None)
@given(st.integers(1, 400).flatmap(lambda n: st.tuples(st.integers(0, n), st.just(n))),
       st.sampled_from([0.8, 0.9, 0.95, 0.99]))
def test_wilson_interval_is_scipys_wilson_interval(kn, confidence):
    k, n = kn
    p, lo, hi = wilson_interval(k, n, confidence)
    ci = stats.binomtest(k, n).proportion_ci(confidence_level=confidence, method="wilson")
    assert p == k / n
    assert lo == pytest.approx(ci.low, abs=1e-12)
    assert hi == pytest.approx(ci.high, abs=1e-12)
    assert 0.0 <= lo <= p <= hi <= 1.0


def test_wilson_interval_is_not_empty_at_none_and_all():
    _, lo, hi = wilson_interval(0, 5)
    assert lo == 0.0 and hi > 0.4
    _, lo, hi = wilson_interval(5, 5)
    assert lo < 0.6 and hi == 1.0


def test_estimate_picks_wilson_for_yes_no_and_t_for_numbers_and_counts_the_missing():
    yes_no = estimate([True, False, True, True, None])
    ci = stats.binomtest(3, 4).proportion_ci(method="wilson")
    assert (yes_no.method, yes_no.n, yes_no.n_missing, yes_no.mean) == ("wilson", 4, 1, 0.75)
    assert (yes_no.low, yes_no.high) == pytest.approx((ci.low, ci.high), abs=1e-12)
    nums = estimate([1, 2.5, None, 4])
    want = stats.t.interval(0.95, 2, loc=2.5, scale=stats.sem([1, 2.5, 4]))
    assert (nums.method, nums.n, nums.n_missing) == ("t", 3, 1)
    assert (nums.low, nums.high) == pytest.approx(want, rel=1e-12)


def test_estimate_gives_no_interval_for_one_value_and_nothing_for_text_or_all_missing():
    one = estimate([2.0, None])
    assert (one.mean, one.low, one.high, one.n) == (2.0, None, None, 1)
    assert estimate(["guided", "guided"]) is None
    assert estimate([None, None]) is None
    assert estimate([1.0, math.inf]).low is None


def test_t_interval_refuses_what_has_no_interval():
    with pytest.raises(ValueError, match="n >= 2"):
        t_interval([1.0])
    with pytest.raises(ValueError, match="finite"):
        t_interval([1.0, math.nan])
    with pytest.raises(ValueError, match="confidence"):
        t_half_width(1.0, 3, confidence=1.0)
    with pytest.raises(ValueError, match="k <= n"):
        wilson_interval(4, 3)


def test_the_curve_band_is_the_t_interval_at_every_point():
    v = np.random.default_rng(0).normal(size=(4, 7))
    m, lo, hi = mean_band(v, clip=None)
    for j in range(v.shape[1]):
        mean, a, b = t_interval(v[:, j].tolist())
        assert (m[j], lo[j], hi[j]) == pytest.approx((mean, a, b), rel=1e-12, abs=1e-12)
    _, lo, hi = mean_band(np.abs(v) / 10)
    assert lo.min() >= 0.0 and hi.max() <= 1.0
