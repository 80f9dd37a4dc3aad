"""Per-drive strategies, the choice by motivation, the layer, and persistence."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sporadic.strategy import (
    FORMAT_VERSION,
    DriveStrategies,
    NearestNeighbourAbstraction,
    StrategyLayer,
    load_strategy,
    save_strategy,
    value_iteration,
)

HOME, TARGET, CHARGER = [0.0], [5.0], [-5.0]


def two_drive_layer(choice="dominant"):
    """From HOME, skill 0 delivers (task +1, energy -0.5), skill 1 charges (task 0,
    energy +1); both come back HOME afterwards with skill 2 (no reward)."""
    ab = NearestNeighbourAbstraction(scale=[1.0], novelty_radius=0.5)
    layer = StrategyLayer(ab, n_skills=3, drive_names=("task", "energy"), gamma=0.9, choice=choice)
    for _ in range(3):
        layer.record(HOME, 0, TARGET, [1.0, -0.5], 2.0)
        layer.record(HOME, 1, CHARGER, [0.0, 1.0], 2.0)
        layer.record(TARGET, 2, HOME, [0.0, 0.0], 1.0)
        layer.record(CHARGER, 2, HOME, [0.0, 0.0], 1.0)
    return layer.replan()


def test_each_drive_has_its_own_value_iteration_solution():
    layer = two_drive_layer()
    m, st = layer.model, layer.strategies
    for d in range(2):
        ref = value_iteration(
            m.transitions_,
            m.mean_reward_[:, :, d],
            m.mean_duration_,
            gamma=0.9,
            tol=1e-6,
            stopping="sup",
        )
        np.testing.assert_array_equal(st.values_[d], ref.values)
        np.testing.assert_array_equal(st.policies_[d], ref.policy)
    home = layer.region_of(np.array(HOME))
    assert st.policies_[:, home].tolist() == [0, 1]  # task delivers, energy charges


def test_choice_follows_the_most_motivated_drive():
    layer = two_drive_layer("dominant")
    assert layer.choose(np.array(HOME), [0.9, 0.2]) == 0
    assert layer.choose(np.array(HOME), [0.1, 0.8]) == 1
    assert layer.choose(np.array(HOME), [0.5, 0.5]) == 0  # tie: the first drive


def test_weighted_choice_maximises_motivation_weighted_q():
    layer = two_drive_layer("weighted")
    st = layer.strategies
    home = layer.region_of(np.array(HOME))
    for m in ([0.9, 0.2], [0.1, 0.8], [0.5, 0.5], [0.7, 0.3], [0.55, 0.45]):
        score = np.asarray(m) @ st.q_[:, home, :]
        expected = int(np.nanargmax(np.where(np.isfinite(score), score, np.nan)))
        assert layer.choose(np.array(HOME), m) == expected


def test_region_without_tried_skills_gives_minus_one():
    layer = two_drive_layer()
    layer.abstraction.add_prototype(np.array([20.0]))
    layer.replan()
    assert layer.choose(np.array([20.0]), [1.0, 0.0]) == -1


def test_choose_errors():
    layer = two_drive_layer()
    with pytest.raises(ValueError, match=r"motivations: expected 2 finite values >= 0"):
        layer.strategies.choose(0, [0.5])
    with pytest.raises(ValueError, match=r"region: unknown region 9"):
        layer.strategies.choose(9, [0.5, 0.5])
    with pytest.raises(ValueError, match=r"not fitted; call fit\(model\) first"):
        DriveStrategies().choose(0, [0.5, 0.5])
    with pytest.raises(ValueError, match=r"skill: skill 3 does not exist; there are 3"):
        layer.record(HOME, 3, TARGET, [0.0, 0.0], 1.0)
    with pytest.raises(ValueError, match=r"choice: expected one of \('dominant', 'weighted'\)"):
        DriveStrategies(choice="mood")


def test_new_skill_is_untried_until_recorded_and_then_planned_with():
    layer = two_drive_layer()
    b = layer.add_skill()
    assert b == 3
    layer.replan()
    home = layer.region_of(np.array(HOME))
    assert np.isneginf(layer.strategies.q_[0, home, b])
    for _ in range(2):
        layer.record(HOME, b, TARGET, [3.0, 0.0], 1.0)
    assert layer.choose(np.array(HOME), [1.0, 0.0]) == b


def test_persistence_round_trip(tmp_path):
    layer = two_drive_layer("weighted")
    layer.abstraction.merge(1, 2)  # some history in the events
    layer.model.credit(0, 0, 1, rewards=[0.5, 0.0], duration=2.0, weight=0.3)
    layer.replan()
    save_strategy(layer, tmp_path / "s")
    meta = json.loads((tmp_path / "s" / "strategy.json").read_text())
    assert meta["format"] == "sporadic.strategy" and meta["version"] == FORMAT_VERSION
    back = load_strategy(tmp_path / "s")
    np.testing.assert_array_equal(back.abstraction.prototypes_, layer.abstraction.prototypes_)
    assert back.abstraction.events_ == layer.abstraction.events_
    for k, v in layer.log.get_state().items():
        np.testing.assert_array_equal(back.log.get_state()[k], v)
    np.testing.assert_array_equal(back.model.counts_.toarray(), layer.model.counts_.toarray())
    np.testing.assert_array_equal(back.model.mean_duration_, layer.model.mean_duration_)
    np.testing.assert_array_equal(back.strategies.q_, layer.strategies.q_)
    np.testing.assert_array_equal(back.strategies.policies_, layer.strategies.policies_)
    assert back.strategies.choice == "weighted" and not back.strategies_stale()
    # the loaded layer keeps working: replanning from the loaded log gives the same values
    back.model.fit(back.log, back.abstraction)
    back.strategies.fit(back.model)
    np.testing.assert_allclose(back.strategies.values_, layer.strategies.values_)
    for m in ([0.2, 0.9], [0.9, 0.1]):
        assert back.choose(np.array(HOME), m) == layer.choose(np.array(HOME), m)


def test_persistence_of_an_empty_layer_and_bad_files(tmp_path):
    layer = StrategyLayer(NearestNeighbourAbstraction(scale=[1.0, 2.0]), n_skills=2)
    back = load_strategy(save_strategy(layer, tmp_path / "empty"))
    assert len(back.log) == 0 and back.abstraction.n_regions_ == 0
    with pytest.raises(ValueError, match=r"does not hold a saved strategy"):
        load_strategy(tmp_path / "nothing")
    p = tmp_path / "empty" / "strategy.json"
    meta = json.loads(p.read_text())
    meta["version"] = 99
    p.write_text(json.dumps(meta))
    with pytest.raises(ValueError, match=r"format version 99 is not supported"):
        load_strategy(tmp_path / "empty")
