"""Experience log and SMDP model: counts and means against brute force, rebuilds, errors."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from sporadic.strategy import ExperienceLog, NearestNeighbourAbstraction, SMDPModel


def setup(n=300, seed=0, n_actions=3):
    rng = np.random.default_rng(seed)
    ab = NearestNeighbourAbstraction(scale=[1.0, 1.0], novelty_radius=0.6)
    ab.extend(rng.uniform(-2, 2, size=(40, 2)))
    log = ExperienceLog(obs_dim=2, n_drives=2)
    log.extend(
        rng.uniform(-2, 2, size=(n, 2)),
        rng.integers(0, n_actions, n),
        rng.uniform(-2, 2, size=(n, 2)),
        rng.normal(size=(n, 2)),
        rng.uniform(0.5, 5, n),
        weight=rng.uniform(0.2, 2, n),
    )
    return ab, log


def brute_force(log, ab, A):
    S = ab.n_regions_
    sf, st = ab.region_of(log.obs_from), ab.region_of(log.obs_to)
    C = np.zeros((A, S, S))
    W = np.zeros((S, A))
    Rs = np.zeros((S, A, log.n_drives))
    Ts = np.zeros((S, A))
    for i in range(len(log)):
        a, w = log.action[i], log.weight[i]
        C[a, sf[i], st[i]] += w
        W[sf[i], a] += w
        Rs[sf[i], a] += w * log.rewards[i]
        Ts[sf[i], a] += w * log.duration[i]
    with np.errstate(invalid="ignore", divide="ignore"):
        T = np.nan_to_num(C / C.sum(2, keepdims=True))
        return T, W, np.nan_to_num(Rs / W[:, :, None]), np.nan_to_num(Ts / W)


def test_model_equals_brute_force_counts_and_weighted_means():
    ab, log = setup()
    m = SMDPModel(n_actions=3).fit(log, ab)
    T, W, Rm, Tm = brute_force(log, ab, 3)
    for b in range(3):
        Tb = m.transition(b)
        assert isinstance(Tb, sp.csr_array) and Tb.shape == (ab.n_regions_,) * 2
        np.testing.assert_allclose(Tb.toarray(), T[b], atol=1e-12)
    np.testing.assert_allclose(m.visits_, W)
    np.testing.assert_allclose(m.mean_reward_, Rm, atol=1e-12)
    np.testing.assert_allclose(m.mean_duration_, Tm, atol=1e-12)
    rows = m.transitions_ @ np.ones(ab.n_regions_)
    tried = m.visits_.T.ravel() > 0
    np.testing.assert_allclose(rows[tried], 1.0)
    assert np.all(rows[~tried] == 0)


def test_incremental_update_equals_full_rebuild():
    ab, log = setup(n=100)
    m = SMDPModel(n_actions=3).fit(log, ab)
    rng = np.random.default_rng(9)
    for _ in range(3):
        log.append(
            rng.uniform(-2, 2, 2),
            int(rng.integers(3)),
            rng.uniform(-2, 2, 2),
            rng.normal(size=2),
            1.5,
        )
        m.update()
    fresh = SMDPModel(n_actions=3).fit(log, ab)
    np.testing.assert_allclose(m.counts_.toarray(), fresh.counts_.toarray(), atol=1e-12)
    np.testing.assert_allclose(m.mean_reward_, fresh.mean_reward_)
    np.testing.assert_array_equal(m.regions_from_, fresh.regions_from_)


def test_rebuild_after_split_and_merge_is_consistent():
    ab, log = setup()
    m = SMDPModel(n_actions=3).fit(log, ab)
    total = m.visits_.sum()
    r = int(np.argmax([ab.region_prototypes(i).size for i in range(ab.n_regions_)]))
    protos = ab.region_prototypes(r)
    if protos.size < 2:
        ab.add_prototype(ab.prototypes_[protos[0]] + 0.3, region=r)
        protos = ab.region_prototypes(r)
    ab.split(r, [protos[:1], protos[1:]])
    ab.merge(0, 1)
    m.update()  # the abstraction changed: full rebuild
    assert m.n_states_ == ab.n_regions_ and m.abstraction_version_ == ab.version_
    np.testing.assert_allclose(m.visits_.sum(), total)
    T, W, Rm, _ = brute_force(log, ab, 3)
    np.testing.assert_allclose(m.visits_, W)
    np.testing.assert_allclose(m.transition(1).toarray(), T[1], atol=1e-12)
    np.testing.assert_allclose(m.mean_reward_, Rm, atol=1e-12)


def test_add_action_and_unknown_skill():
    ab, log = setup(n=50, n_actions=2)
    m = SMDPModel(n_actions=2).fit(log, ab)
    before = m.transition(1).toarray()
    log.append([0.0, 0.0], 2, [1.0, 1.0], [1.0, 0.0], 1.0)
    with pytest.raises(ValueError, match=r"experience 50 uses skill 2 but the model has 2 skills"):
        m.update()
    assert m.add_action() == 2
    m.update()
    assert m.visits_.shape == (ab.n_regions_, 3)
    np.testing.assert_allclose(m.transition(1).toarray(), before)
    s0 = ab.region_of(np.array([0.0, 0.0]))
    assert m.visits_[s0, 2] == 1.0 and m.visits_[:, 2].sum() == 1.0
    with pytest.raises(ValueError, match=r"action: skill 3 does not exist; the model has 3"):
        m.transition(3)


def test_credit_adds_weighted_transition_between_regions():
    ab, log = setup(n=80)
    m = SMDPModel(n_actions=3).fit(log, ab)
    c_before = m.counts_.toarray()
    m.credit(2, 1, 5, rewards=[1.0, -0.5], duration=4.0, weight=0.25)
    S = ab.n_regions_
    diff = m.counts_.toarray() - c_before
    expected = np.zeros_like(diff)
    expected[1 * S + 2, 5] = 0.25
    np.testing.assert_allclose(diff, expected, atol=1e-12)
    assert log.source_mask("imitation").sum() == 1
    with pytest.raises(ValueError, match=r"s_to: unknown region 999"):
        m.credit(0, 0, 999, rewards=[0.0, 0.0], duration=1.0)
    with pytest.raises(ValueError, match=r"action: skill 7 does not exist"):
        m.credit(0, 7, 1, rewards=[0.0, 0.0], duration=1.0)
    with pytest.raises(ValueError, match=r"rewards: NaN reward for drive 1"):
        m.credit(0, 0, 1, rewards=[0.0, np.nan], duration=1.0)


def test_log_grows_and_validates():
    log = ExperienceLog(obs_dim=3, n_drives=1)
    for i in range(40):
        log.append(np.full(3, i), i % 2, np.full(3, i + 1), [float(i)], 1.0)
    assert len(log) == 40 and log.rewards[:, 0].tolist() == list(map(float, range(40)))
    with pytest.raises(ValueError, match=r"rewards: NaN reward for drive 0 in experience 0"):
        log.append(np.zeros(3), 0, np.zeros(3), [np.nan], 1.0)
    with pytest.raises(ValueError, match=r"obs_from: expected shape \(n, 3\)"):
        log.append(np.zeros(2), 0, np.zeros(3), [0.0], 1.0)
    with pytest.raises(ValueError, match=r"duration: expected 1 finite durations > 0"):
        log.append(np.zeros(3), 0, np.zeros(3), [0.0], 0.0)
    with pytest.raises(ValueError, match=r"source: expected one of \('own', 'imitation'\)"):
        log.append(np.zeros(3), 0, np.zeros(3), [0.0], 1.0, source="dream")
    with pytest.raises(ValueError, match=r"action: skill ids must be >= 0"):
        log.append(np.zeros(3), -1, np.zeros(3), [0.0], 1.0)
    with pytest.raises(ValueError, match=r"weight: expected finite weights > 0"):
        log.append(np.zeros(3), 0, np.zeros(3), [0.0], 1.0, weight=0.0)
    assert len(log) == 40
    back = ExperienceLog.from_state(log.get_state())
    for k, v in log.get_state().items():
        np.testing.assert_array_equal(getattr(back, k), v)


def test_unfitted_model_raises():
    with pytest.raises(ValueError, match=r"not built yet; call fit\(log, abstraction\)"):
        SMDPModel(n_actions=2).transition(0)


def test_estimator_checklist_fit_returns_self_and_refit_is_idempotent():
    ab, log = setup(n=60)
    m = SMDPModel(n_actions=3)
    assert m.fit(log, ab) is m
    first = (m.counts_.toarray().copy(), m.mean_reward_.copy(), m.visits_.copy())
    m.fit(log, ab)
    np.testing.assert_array_equal(m.counts_.toarray(), first[0])
    np.testing.assert_array_equal(m.mean_reward_, first[1])
    np.testing.assert_array_equal(m.visits_, first[2])
    assert m.n_actions == 3  # the hyperparameter is stored verbatim


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 120), st.integers(1, 4), st.integers(0, 2**31), st.integers(0, 4))
def test_property_transitions_stay_probabilities_through_changes(n, A, seed, n_changes):
    rng = np.random.default_rng(seed)
    ab = NearestNeighbourAbstraction(scale=[1.0, 1.0], novelty_radius=0.8)
    ab.extend(rng.uniform(-2, 2, size=(20, 2)))
    log = ExperienceLog(obs_dim=2, n_drives=1)
    log.extend(
        rng.uniform(-2, 2, (n, 2)),
        rng.integers(0, A, n),
        rng.uniform(-2, 2, (n, 2)),
        rng.normal(size=(n, 1)),
        rng.uniform(0.1, 3, n),
        weight=rng.uniform(0.1, 2, n),
    )
    m = SMDPModel(n_actions=A).fit(log, ab)
    for _ in range(n_changes):
        if rng.random() < 0.5 and ab.n_regions_ >= 2:
            r1, r2 = rng.choice(ab.n_regions_, 2, replace=False)
            ab.merge(int(r1), int(r2))
        else:
            r = int(rng.integers(ab.n_regions_))
            ab.add_prototype(rng.uniform(-2, 2, 2), region=r)
            p = ab.region_prototypes(r)
            ab.split(r, [p[:1], p[1:]])
        m.update()
        S = ab.n_regions_
        for b in range(A):
            T = m.transition(b).toarray()
            assert T.shape == (S, S) and np.all(T >= 0)
            sums = T.sum(1)
            tried = m.visits_[:, b] > 0
            np.testing.assert_allclose(sums[tried], 1.0)
            assert np.all(sums[~tried] == 0)
        np.testing.assert_allclose(m.visits_.sum(), log.weight.sum())
        assert np.all(m.mean_duration_[m.visits_ > 0] > 0)
