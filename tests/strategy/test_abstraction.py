"""Nearest-neighbour abstraction: regions, novelty, emissions, split/merge consistency."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.special import logsumexp

from sporadic.strategy import NearestNeighbourAbstraction


def grid_abstraction():
    ab = NearestNeighbourAbstraction(scale=[2.0, 0.5], novelty_radius=0.3)
    ab.add_prototype(np.array([0.0, 0.0]))  # region 0
    ab.add_prototype(np.array([2.0, 0.0]))  # region 1
    ab.add_prototype(np.array([0.0, 0.5]), region=0)
    ab.add_prototype(np.array([4.0, 0.0]))  # region 2
    return ab


def test_region_of_is_the_nearest_prototype_in_normalised_space_brute_force():
    ab = grid_abstraction()
    rng = np.random.default_rng(0)
    obs = rng.uniform([-1, -1], [5, 1], size=(500, 2))
    z = (obs - 0.0) / np.array([2.0, 0.5])
    zp = ab.prototypes_ / np.array([2.0, 0.5])
    nearest = ((z[:, None, :] - zp[None]) ** 2).sum(-1).argmin(1)
    np.testing.assert_array_equal(ab.region_of(obs), ab.labels_[nearest])
    assert isinstance(ab.region_of(obs[0]), int)
    # normalised distances decide: x = 1.1 is 0.55 from prototype 0 and 0.45 from prototype 1
    assert ab.region_of(np.array([1.1, 0.0])) == 1


def test_extend_adds_only_novel_observations_sequentially():
    ab = NearestNeighbourAbstraction(scale=[1.0], novelty_radius=0.5)
    added = ab.extend(np.array([[0.0], [0.4], [0.6], [1.0], [1.2], [5.0]]))
    # 0.0 new; 0.4 within 0.5; 0.6 novel (0.6 > 0.5); 1.0 within of 0.6; 1.2 exactly 0.6 away
    assert ab.prototypes_[added].ravel().tolist() == [0.0, 0.6, 1.2, 5.0]
    assert ab.n_regions_ == 4
    d, _ = ab.nearest_prototype(np.array([[0.3], [3.0]]))
    np.testing.assert_allclose(d, [0.3, 1.8])
    # joining the nearest region instead
    ab2 = NearestNeighbourAbstraction(scale=[1.0], novelty_radius=0.5)
    ab2.extend(np.array([[0.0], [0.6], [1.2], [9.0]]), new_region=False)
    assert ab2.n_regions_ == 1 and ab2.labels_.tolist() == [0, 0, 0, 0]
    assert [e.kind for e in ab2.events_] == ["add_prototype"] * 4


def test_log_emission_is_a_proper_density_per_region():
    ab = NearestNeighbourAbstraction(scale=[2.0], offset=[1.0], novelty_radius=0.25)
    ab.add_prototype(np.array([0.0]))
    ab.add_prototype(np.array([0.5]), region=0)
    ab.add_prototype(np.array([3.0]))
    x = np.linspace(-10, 14, 48001)[:, None]
    dens = np.exp(ab.log_emission(x))
    integral = dens.sum(0) * (x[1, 0] - x[0, 0])
    np.testing.assert_allclose(integral, [1.0, 1.0], atol=1e-6)
    # falls with distance to the region's prototypes
    le = ab.log_emission(np.array([[3.0], [3.5], [4.5]]))
    assert le[0, 1] > le[1, 1] > le[2, 1]
    # equals the mixture written out by hand
    h = ab.effective_bandwidth
    z = (1.7 - 1.0) / 2.0
    mu = (np.array([0.0, 0.5]) - 1.0) / 2.0
    hand = np.log(np.mean(np.exp(-0.5 * (z - mu) ** 2 / h**2) / np.sqrt(2 * np.pi * h**2)) / 2.0)
    np.testing.assert_allclose(ab.log_emission(np.array([1.7]))[0], hand)


def test_log_emission_stays_finite_far_away_and_posterior_normalises():
    ab = grid_abstraction()
    far = np.array([[1e4, -1e4], [2.0, 0.0]])
    le = ab.log_emission(far)
    assert le.shape == (2, 3) and np.all(np.isfinite(le))
    lp = ab.log_region_posterior(far)
    np.testing.assert_allclose(logsumexp(lp, axis=1), 0.0, atol=1e-12)
    assert np.argmax(lp[1]) == 1


def test_log_emission_chunks_agree_with_one_block():
    ab = grid_abstraction()
    obs = np.random.default_rng(1).normal(size=(5000, 2))
    full = ab.log_emission(obs)
    np.testing.assert_allclose(full[4999], ab.log_emission(obs[4999]))
    np.testing.assert_allclose(full[:10], ab.log_emission(obs[:10]))


def test_split_gives_new_ids_and_keeps_other_regions():
    ab = grid_abstraction()
    obs = np.random.default_rng(2).uniform([-1, -1], [5, 1], size=(200, 2))
    before = ab.region_of(obs)
    ids = ab.split(0, [[2], [0]])  # prototype 2 keeps id 0, prototype 0 becomes region 3
    assert ids == [0, 3] and ab.n_regions_ == 4
    after = ab.region_of(obs)
    np.testing.assert_array_equal(after[before != 0], before[before != 0])
    assert set(after[before == 0]) <= {0, 3}
    ev = ab.events_[-1]
    assert ev.kind == "split" and ev.regions == (0, 3) and ev.version == ab.version_


def test_merge_relabels_contiguously_and_records_the_mapping():
    ab = grid_abstraction()
    ab.add_prototype(np.array([6.0, 0.0]))  # region 3
    obs = np.random.default_rng(3).uniform([-1, -1], [7, 1], size=(300, 2))
    before = ab.region_of(obs)
    kept, mapping = ab.merge(2, 1)
    assert kept == 1 and mapping.tolist() == [0, 1, 1, 2]
    np.testing.assert_array_equal(ab.region_of(obs), mapping[before])
    assert ab.n_regions_ == 3 and sorted(set(ab.labels_)) == [0, 1, 2]
    assert ab.events_[-1].mapping == (0, 1, 1, 2)


def test_neighbours_and_representative():
    ab = NearestNeighbourAbstraction(scale=[1.0], novelty_radius=0.5)
    ab.extend(np.array([[0.0], [0.9], [1.8], [10.0]]))
    assert ab.neighbours().tolist() == [[0, 1], [1, 2]]
    ab.add_prototype(np.array([1.0]), region=1)
    ab.add_prototype(np.array([1.1]), region=1)
    assert ab.representative(1).tolist() == [1.0]


def test_errors_name_the_argument():
    with pytest.raises(ValueError, match=r"scale: every entry must be finite and > 0"):
        NearestNeighbourAbstraction(scale=[1.0, 0.0])
    with pytest.raises(ValueError, match=r"novelty_radius: expected a positive float"):
        NearestNeighbourAbstraction(scale=[1.0], novelty_radius=-1)
    ab = NearestNeighbourAbstraction(scale=[1.0, 1.0])
    with pytest.raises(ValueError, match=r"no prototypes yet; call extend"):
        ab.region_of(np.zeros(2))
    ab.extend(np.zeros((1, 2)))
    with pytest.raises(ValueError, match=r"obs: expected shape \(2,\) or \(n, 2\); got \(3,\)"):
        ab.region_of(np.zeros(3))
    with pytest.raises(ValueError, match=r"obs: contains NaN"):
        ab.region_of(np.array([np.nan, 0.0]))
    with pytest.raises(ValueError, match=r"region: unknown region 4; the abstraction has 1"):
        ab.add_prototype(np.ones(2), region=4)
    ab.add_prototype(np.ones(2), region=0)
    with pytest.raises(ValueError, match=r"must partition the 2 prototypes of region 0"):
        ab.split(0, [[0], [0]])
    with pytest.raises(ValueError, match=r"a split needs >= 2 groups"):
        ab.split(0, [[0, 1]])
    with pytest.raises(ValueError, match=r"r1 and r2 are the same region 0"):
        ab.merge(0, 0)
    with pytest.raises(ValueError, match=r"high > low"):
        NearestNeighbourAbstraction.from_ranges([0, 1], [1, 1])


def test_state_round_trip():
    ab = grid_abstraction()
    ab.merge(0, 2)
    meta, arrays = ab.get_state()
    ab2 = NearestNeighbourAbstraction.from_state(meta, arrays)
    obs = np.random.default_rng(4).normal(size=(50, 2))
    np.testing.assert_array_equal(ab2.region_of(obs), ab.region_of(obs))
    np.testing.assert_array_equal(ab2.log_emission(obs), ab.log_emission(obs))
    assert ab2.events_ == ab.events_ and ab2.version_ == ab.version_


@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.tuples(st.floats(-5, 5), st.floats(-5, 5)), min_size=1, max_size=30),
    st.lists(st.sampled_from(["split", "merge"]), max_size=6),
    st.integers(0, 2**31),
)
def test_property_labels_stay_consistent_under_splits_and_merges(points, ops, seed):
    rng = np.random.default_rng(seed)
    ab = NearestNeighbourAbstraction(scale=[1.0, 1.0], novelty_radius=0.7)
    ab.extend(np.array(points))
    probe = rng.uniform(-6, 6, size=(64, 2))
    for op in ops:
        before = ab.region_of(probe)
        if op == "split":
            r = int(rng.integers(ab.n_regions_))
            protos = ab.region_prototypes(r)
            if protos.size < 2:
                continue
            ab.split(r, [protos[:1], protos[1:]])
            after = ab.region_of(probe)
            np.testing.assert_array_equal(after[before != r], before[before != r])
        elif ab.n_regions_ >= 2:
            r1, r2 = rng.choice(ab.n_regions_, 2, replace=False)
            _, mapping = ab.merge(int(r1), int(r2))
            np.testing.assert_array_equal(ab.region_of(probe), mapping[before])
        # regions are 0..n-1, none empty; emissions finite; posterior rows are distributions
        assert sorted(set(ab.labels_.tolist())) == list(range(ab.n_regions_))
        lp = ab.log_region_posterior(probe)
        assert np.all(np.isfinite(lp)) and np.allclose(np.exp(lp).sum(1), 1.0)
