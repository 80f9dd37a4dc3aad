"""AMPS-style split and merge on constructed cases."""

from __future__ import annotations

import numpy as np
import pytest

from sporadic.strategy import NearestNeighbourAbstraction, SplitMergeRules, StrategyLayer

GOOD, BAD = np.array([0.0, 3.0]), np.array([0.0, -3.0])


def bimodal_layer(start_prototypes, seed=0, n=60, location_matters=True):
    """Region 0 around the origin; skill 0 from there reaches GOOD (+1) when started at
    x < 0 and BAD (-1) when started at x >= 0 (or at random if not location_matters)."""
    ab = NearestNeighbourAbstraction(scale=[1.0, 1.0], novelty_radius=0.5)
    for p in start_prototypes:
        ab.add_prototype(np.asarray(p, dtype=float), region=0 if ab.n_regions_ else None)
    ab.add_prototype(GOOD)  # region 1
    ab.add_prototype(BAD)  # region 2
    layer = StrategyLayer(ab, n_skills=1, drive_names=("task",), gamma=0.9, extend_on_record=False)
    rng = np.random.default_rng(seed)
    for _ in range(n):
        o = np.array([rng.uniform(-0.5, 0.5), rng.uniform(-0.2, 0.2)])
        good = o[0] < 0 if location_matters else rng.random() < 0.5
        end = (GOOD if good else BAD) + rng.normal(0, 0.05, 2)
        layer.record(o, 0, end, [1.0 if good else -1.0], 1.0)
    return layer


@pytest.mark.parametrize(
    "protos",
    [[(0.0, 0.0)], [(-0.45, 0.0), (-0.15, 0.0), (0.15, 0.0), (0.45, 0.0)]],
    ids=["one-prototype", "four-prototypes"],
)
def test_region_with_location_dependent_outcome_splits(protos):
    layer = bimodal_layer(protos)
    layer.replan()
    v_before = layer.strategies.values_[0, 0]
    assert abs(v_before) < 0.3  # the mixed region is worth about 0
    rules = SplitMergeRules(alpha=0.01, min_samples=10)
    props = rules.propose_splits(layer.model, layer.strategies.values_, gamma=0.9)
    assert [p.region for p in props] == [0]
    assert props[0].action == 0 and props[0].p_value < 1e-6 and props[0].gain > 0.8
    rules.apply_splits(layer.abstraction, props)
    layer.replan()
    left = layer.region_of(np.array([-0.3, 0.0]))
    right = layer.region_of(np.array([0.3, 0.0]))
    assert left != right and {left, right} == {0, 3}
    V = layer.strategies.values_[0]
    # the new boundary is the bisector of sample centroids, so a few starts near x = 0
    # may land on the wrong side; the parts are nearly pure
    assert V[left] > 0.75 and V[right] < -0.75
    T0 = layer.model.transition(0).toarray()
    assert T0[left, 1] > 0.85 and T0[right, 2] > 0.85
    assert "split" in [e.kind for e in layer.abstraction.events_[-4:]]


def test_region_with_noise_that_does_not_depend_on_location_does_not_split():
    layer = bimodal_layer([(0.0, 0.0)], seed=1, n=80, location_matters=False)
    layer.replan()
    props = SplitMergeRules().propose_splits(layer.model, layer.strategies.values_, gamma=0.9)
    assert props == []


def test_too_few_samples_do_not_split():
    layer = bimodal_layer([(0.0, 0.0)], n=8)
    layer.replan()
    rules = SplitMergeRules(min_samples=10)
    assert rules.propose_splits(layer.model, layer.strategies.values_, gamma=0.9) == []


def chain_layer(rewards_b=1.0, reward_c_skill0=-1.0, c_same=False):
    """Regions A(0), B(1), C(2) on a line, goal G(3) and hazard H(4) far away."""
    ab = NearestNeighbourAbstraction(scale=[1.0], novelty_radius=0.6)
    ab.extend(np.array([[0.0], [1.0], [2.0], [10.0], [-10.0]]))
    layer = StrategyLayer(
        ab, n_skills=2, drive_names=("task", "energy"), gamma=0.9, extend_on_record=False
    )
    G, H = [10.0], [-10.0]
    for x, r0 in ((0.0, 1.0), (1.0, rewards_b)):
        for dx in (-0.2, 0.0, 0.2):
            layer.record([x + dx], 0, G, [r0, -0.1], 1.0)
            layer.record([x + dx], 1, H, [-1.0, -0.1], 1.0)
    for dx in (-0.2, 0.0, 0.2):
        if c_same:
            layer.record([2.0 + dx], 0, G, [1.04, -0.1], 1.0)
        else:
            layer.record([2.0 + dx], 0, H, [reward_c_skill0, -0.1], 1.0)
            layer.record([2.0 + dx], 1, G, [1.0, -0.1], 3.0)
    return layer


def test_neighbours_with_same_greedy_skill_and_close_values_merge_without_loss():
    layer = chain_layer()
    layer.replan()
    pol0, V0 = layer.strategies.policies_.copy(), layer.strategies.values_.copy()
    assert pol0[:, 0].tolist() == pol0[:, 1].tolist() == [0, 0]
    assert pol0[0, 2] == 1  # C prefers the slow skill 1
    probe = np.linspace(-0.5, 2.5, 31)[:, None]
    reg0 = layer.region_of(probe)
    rules = SplitMergeRules(merge_epsilon=0.05)
    groups = rules.propose_merges(layer.abstraction, pol0, V0)
    assert [g.regions for g in groups] == [(0, 1)]
    mapping = rules.apply_merges(layer.abstraction, groups)
    assert mapping.tolist() == [0, 0, 1, 2, 3]
    layer.replan()
    reg1 = layer.region_of(probe)
    np.testing.assert_array_equal(reg1, mapping[reg0])
    V1, pol1 = layer.strategies.values_, layer.strategies.policies_
    # the policy's value does not drop anywhere, and it picks the same skills
    assert np.all(V1[:, reg1] >= V0[:, reg0] - 1e-9)
    np.testing.assert_array_equal(pol1[:, reg1], pol0[:, reg0])


def test_different_values_or_skills_do_not_merge():
    layer = chain_layer(rewards_b=0.5)
    layer.replan()
    groups = SplitMergeRules(merge_epsilon=0.05).propose_merges(
        layer.abstraction, layer.strategies.policies_, layer.strategies.values_
    )
    assert groups == []


def test_merge_groups_keep_their_value_range_within_epsilon():
    # A = 1.0, B = 1.0, C = 1.04 by skill 0; eps 0.03: A-B merge but C may not join
    layer = chain_layer(c_same=True)
    layer.replan()
    V = layer.strategies.values_
    assert V[0, 2] - V[0, 0] == pytest.approx(0.04, abs=1e-6)
    groups = SplitMergeRules(merge_epsilon=0.03).propose_merges(
        layer.abstraction, layer.strategies.policies_, V
    )
    assert [g.regions for g in groups] == [(0, 1)]
    groups = SplitMergeRules(merge_epsilon=0.05).propose_merges(
        layer.abstraction, layer.strategies.policies_, V
    )
    assert [g.regions for g in groups] == [(0, 1, 2)]


def test_layer_adapt_round_splits_then_merges():
    layer = bimodal_layer([(0.0, 0.0)])
    events = layer.adapt()
    kinds = [e.kind for e in events]
    assert "split" in kinds
    assert layer.region_of(np.array([-0.3, 0.0])) != layer.region_of(np.array([0.3, 0.0]))
    assert not layer.strategies_stale()


def test_stale_proposals_and_bad_arguments_raise():
    layer = bimodal_layer([(0.0, 0.0)])
    layer.replan()
    rules = SplitMergeRules()
    props = rules.propose_splits(layer.model, layer.strategies.values_, gamma=0.9)
    layer.abstraction.add_prototype(np.array([0.1, 0.1]), region=0)
    with pytest.raises(ValueError, match=r"proposal for region 0 is stale"):
        rules.apply_splits(layer.abstraction, props)
    with pytest.raises(ValueError, match=r"model is out of date"):
        rules.propose_splits(layer.model, layer.strategies.values_, gamma=0.9)
    layer.replan()
    with pytest.raises(ValueError, match=r"values: expected shape \(n_drives, n_regions\)"):
        rules.propose_splits(layer.model, np.zeros((2, 3)), gamma=0.9)
    with pytest.raises(ValueError, match=r"criterion: expected one of"):
        SplitMergeRules(criterion="vibes")
    with pytest.raises(ValueError, match=r"min_samples >= 2 \* min_part"):
        SplitMergeRules(min_samples=4, min_part=3)
