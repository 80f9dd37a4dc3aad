"""The guided-exploration experiment: registry, config, imitator, demonstrators, sweep resume."""

import json

import numpy as np
import pytest

from sporadic.experiments import guided as G
from sporadic.experiments.config import ConfigError, resolve_config
from sporadic.experiments.paper import PaperConfig, train_imitator
from sporadic.experiments.registry import get, sweep_experiment
from sporadic.report.fig_learning import curve_on_grid, mean_band, plot_learning_curves

TINY = dict(approach_ball_traces=250, life_seconds=150.0)


@pytest.fixture(scope="module")
def tiny_cache(tmp_path_factory):
    """A small trained imitator, cached once for the module."""
    cache = tmp_path_factory.mktemp("imitators")
    train_imitator(PaperConfig(**TINY), cache_dir=cache)
    return cache


def test_registered_with_the_four_conditions():
    exp = get("guided")
    assert exp.config_cls is G.GuidedConfig
    assert tuple(exp.conditions) == G.CONDITIONS
    assert all(exp.conditions[c] == {"condition": c} for c in G.CONDITIONS)


def test_config_checks_the_condition():
    cfg = resolve_config(G.GuidedConfig, overrides=["condition=unguided", "budget=10"])
    assert cfg.condition == "unguided" and cfg.budget == 10.0
    with pytest.raises(ConfigError, match="condition"):
        resolve_config(G.GuidedConfig, overrides=["condition=lucky"])
    assert cfg.exploration().delta_high == cfg.delta_high


def test_held_ball_field_keeps_regions_values_and_makes_a_held_ball_novel(tiny_cache):
    imi = train_imitator(PaperConfig(**TINY), cache_dir=tiny_cache)
    new = G.with_held_ball_field(imi)
    old_l, new_l = imi.knowledge.layer, new.knowledge.layer
    assert new.knowledge.fields == (*imi.knowledge.fields, "h_b")
    assert new_l.abstraction.n_regions_ == old_l.abstraction.n_regions_
    np.testing.assert_array_equal(new_l.abstraction.labels_, old_l.abstraction.labels_)
    old_l.replan()
    np.testing.assert_allclose(new_l.strategies.values_, old_l.strategies.values_)
    assert len(new_l.log) == len(old_l.log)
    assert G.with_held_ball_field(new) is new  # already there: unchanged
    held = np.r_[new_l.abstraction.prototypes_[0, :-1], 0.38]
    held[0] = 0.0  # the ball out of view, up in the gripper
    ab = new_l.abstraction
    z = ab.normalise(ab.prototypes_) - ab.normalise(held)
    assert np.sqrt((z**2).sum(axis=1)).min() > ab.novelty_radius


def test_learning_curve_figure(tmp_path):
    c1 = [{"seconds": 0, "success": 0.0}, {"seconds": 300, "success": 0.9}]
    c2 = [{"seconds": 0, "success": 0.0}, {"seconds": 500, "success": 0.8}]
    grid = np.array([0.0, 299.0, 400.0, 600.0])
    vals = np.stack([curve_on_grid(c, grid) for c in (c1, c2)])
    np.testing.assert_allclose(vals, [[0, 0, 0.9, 0.9], [0, 0, 0, 0.8]])
    m, lo, hi = mean_band(vals)
    from scipy import stats

    half = stats.t.ppf(0.975, 1) * vals.std(axis=0, ddof=1) / np.sqrt(2)
    np.testing.assert_allclose(m, vals.mean(axis=0))
    np.testing.assert_allclose(hi, np.clip(m + half, 0, 1))
    path = plot_learning_curves({"guided": [c1, c2], "unguided": [c2]}, tmp_path / "lc.png",
                                cap=1000.0)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(ValueError, match="must not decrease"):
        curve_on_grid([{"seconds": 5, "success": 0}, {"seconds": 1, "success": 1}], grid)


def test_sweep_resumes_without_redoing_finished_seeds(tiny_cache, tmp_path):
    cfg = G.GuidedConfig(condition="unguided", cache_dir=str(tiny_cache), budget=8.0,
                         tries_per_batch=2, n_test=1, test_time=4.0, practice_time=0.0,
                         own_time=10.0, follow_time=(0.0, 5.0), **TINY)
    out = tmp_path / "sweep"
    first = sweep_experiment("guided", cfg, [0], out, conditions=["unguided"], backend="serial",
                             progress=False, console=False)
    assert first.n_run == 1 and first.n_skipped == 0
    rec0 = json.loads(next((out / "trials").glob("unguided-s0-*.json")).read_text())
    m = rec0["metrics"]
    assert m["condition_name"] == "unguided" and not m["reached"]
    assert m["seconds_censored"] == 8.0  # censored at the cap
    assert m["curve"][0]["seconds"] == 0.0 and m["curve"][-1]["seconds"] >= 8.0
    again = sweep_experiment("guided", cfg, [0, 1], out, conditions=["unguided"],
                             backend="serial", progress=False, console=False)
    assert again.n_skipped == 1 and again.n_run == 1  # seed 0 was not redone
    rec0b = json.loads(next((out / "trials").glob("unguided-s0-*.json")).read_text())
    assert rec0b["finished_at"] == rec0["finished_at"]


def test_the_initial_imitator_cannot_deliver(tiny_cache):
    """Why the learning curve may start at 0 unmeasured: no initial skill raises the ball."""
    from sporadic.skills.explore import place_ball_in_view
    from sporadic.strategy.episodes import delivery_trials

    cfg = G.GuidedConfig(**TINY)
    imi = G.with_held_ball_field(train_imitator(cfg.paper(), cache_dir=tiny_cache))
    agent = G._agent(imi, cfg)
    res = delivery_trials(agent, 2, seed=np.random.default_rng(0), time_limit=40.0,
                          reset=place_ball_in_view)
    assert not res.success.any()
    assert max(agent.world.perceive(0).h_b, 0.0) < 0.05
