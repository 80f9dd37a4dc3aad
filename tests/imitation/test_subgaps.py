import numpy as np
import pytest

from sporadic.imitation import homogeneous_subgaps


def _lift_then_turn(rng, n_lift=20, n_turn=15, noise=0.002):
    """o = (x_b, y_b, w_b, h_b, d_z, theta_z): first h_b rises, then theta_z and d_z fall."""
    deltas = rng.normal(0.0, noise, size=(n_lift + n_turn, 6))
    deltas[:n_lift, 3] += 0.02
    deltas[n_lift:, 5] -= 0.05
    deltas[n_lift:, 4] -= 0.03
    return deltas


@pytest.mark.parametrize("seed", range(10))
def test_gap_needing_two_skills_splits_into_two_subgaps(seed):
    deltas = _lift_then_turn(np.random.default_rng(seed))
    subs = homogeneous_subgaps(deltas, epsilon=0.1, min_len=3)
    assert len(subs) == 2
    first, second = subs
    assert first.start == 0 and second.end == 35 and first.end == second.start
    assert abs(first.end - 20) <= 1
    assert first.signature == (0, 0, 0, 1, 0, 0)
    assert second.signature == (0, 0, 0, 0, -1, -1)
    assert min(first.purity, second.purity) >= 0.9


def test_homogeneous_gap_stays_one_subgap_despite_a_few_odd_steps():
    rng = np.random.default_rng(0)
    deltas = rng.normal(0.0, 0.002, size=(40, 6))
    deltas[:, 3] += 0.02
    deltas[[7, 23], 1] += 0.5  # two odd steps (5 % < epsilon)
    subs = homogeneous_subgaps(deltas, epsilon=0.1, min_len=3)
    assert len(subs) == 1
    assert subs[0].signature == (0, 0, 0, 1, 0, 0)
    assert 0.9 <= subs[0].purity <= 38 / 40


def test_three_phases_give_three_subgaps_and_epsilon_zero_is_strict():
    deltas = np.zeros((30, 2))
    deltas[:10, 0] = 1.0
    deltas[10:20, 1] = 1.0
    deltas[20:, 0] = -1.0
    subs = homogeneous_subgaps(deltas, epsilon=0.0, min_len=2, tol=0.5)
    assert [(g.start, g.end, g.signature) for g in subs] == [
        (0, 10, (1, 0)),
        (10, 20, (0, 1)),
        (20, 30, (-1, 0)),
    ]


def test_short_or_mixed_gap_comes_back_whole():
    assert homogeneous_subgaps(np.zeros((2, 3)), 0.1, min_len=3)[0][:2] == (0, 2)
    assert homogeneous_subgaps(np.zeros((0, 3)), 0.1, 3) == ()
    alternating = np.zeros((12, 1))
    alternating[::2, 0] = 1.0
    alternating[1::2, 0] = -1.0
    (whole,) = homogeneous_subgaps(alternating, 0.1, min_len=4, tol=0.5)
    assert (whole.start, whole.end) == (0, 12) and whole.purity == 0.5


def test_subgaps_bad_input():
    with pytest.raises(ValueError, match="deltas"):
        homogeneous_subgaps(np.zeros(5), 0.1, 3)
    with pytest.raises(ValueError, match="deltas"):
        homogeneous_subgaps(np.full((4, 2), np.nan), 0.1, 3)
    with pytest.raises(ValueError, match="epsilon"):
        homogeneous_subgaps(np.zeros((4, 2)), 1.0, 3)
    with pytest.raises(ValueError, match="min_len"):
        homogeneous_subgaps(np.zeros((4, 2)), 0.1, 0)
    with pytest.raises(ValueError, match="tol"):
        homogeneous_subgaps(np.zeros((4, 2)), 0.1, 2, tol=-1.0)
