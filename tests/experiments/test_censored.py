"""Kaplan-Meier times to a goal: against a hand-written estimator and the closed cases."""

import math

import numpy as np
import pytest
from scipy import stats

from sporadic.experiments.censored import ratio_bound, time_to_goal


def km_by_hand(times, reached, z):
    """Product-limit estimate and Greenwood's linear band at the distinct event times."""
    t, r = np.asarray(times, float), np.asarray(reached, bool)
    out, s, g = [], 1.0, 0.0
    for u in np.unique(t[r]):
        n = np.sum(t >= u)
        d = np.sum((t == u) & r)
        s *= 1 - d / n
        g += d / (n * (n - d)) if n > d else math.inf
        half = z * s * math.sqrt(g) if math.isfinite(g) else 0.0
        out.append((u, s, max(0.0, s - half), min(1.0, s + half)))
    return out


def first_at_or_below(rows, col, level=0.5):
    return next((row[0] for row in rows if row[col] <= level + 1e-12), math.inf)


@pytest.mark.parametrize("seed", range(5))
def test_median_and_interval_agree_with_a_hand_written_kaplan_meier(seed):
    rng = np.random.default_rng(seed)
    n = 20
    true = rng.exponential(2000.0, n)
    cap = rng.uniform(2500.0, 5000.0, n)
    times, reached = np.minimum(true, cap).round(), true <= cap
    est = time_to_goal(times, reached)
    rows = km_by_hand(times, reached, stats.norm.ppf(0.975))
    assert est.median == first_at_or_below(rows, 1)
    assert est.high == first_at_or_below(rows, 3)
    low = first_at_or_below(rows, 2)
    assert est.low == (low if math.isfinite(low) else times[~reached].min())
    assert est.low <= est.median <= est.high
    assert est.n_reached == reached.sum()


def test_without_censoring_the_median_is_the_sample_median():
    times = [5.0, 1.0, 3.0, 9.0, 7.0]
    assert time_to_goal(times, [True] * 5).median == 5.0


def test_censored_times_are_not_averaged_in():
    # three trials stopped at the cap: the mean of all five depends on the cap, the
    # Kaplan-Meier median does not
    a = time_to_goal([100, 200, 4000, 4000, 4000], [1, 1, 0, 0, 0])
    b = time_to_goal([100, 200, 9000, 9000, 9000], [1, 1, 0, 0, 0])
    assert not a.reached_median and not b.reached_median
    assert math.isinf(a.median) and math.isinf(a.high)
    assert str(a).startswith("> 4,000") and str(b).startswith("> 9,000")
    assert a.low == b.low == 100.0  # the band crosses 1/2 at the events, whatever the cap


def test_ratio_bound_of_a_learner_that_never_reached_the_goal():
    guided = time_to_goal([100.0 * k for k in range(1, 9)] + [4000.0] * 2, [True] * 8 + [False] * 2)
    never = time_to_goal([12000.0] * 10, [False] * 10)
    assert ratio_bound(never, guided) == pytest.approx(12000.0 / guided.high)
    assert "> 12,000" in str(never) and "0/10 reached" in str(never)
    # an unbounded interval bounds nothing
    wide = time_to_goal([100.0, 4000.0, 4000.0], [True, False, False])
    assert ratio_bound(never, wide) == 0.0


def test_bad_input_is_named():
    with pytest.raises(ValueError, match="one length"):
        time_to_goal([1.0, 2.0], [True])
    with pytest.raises(ValueError, match="finite"):
        time_to_goal([1.0, math.nan], [True, True])
