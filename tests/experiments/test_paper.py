"""The paper's experiment on a tiny budget: training, observing, recognising, scoring, Fig. 5."""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest

from sporadic.experiments.paper import (
    METHODS,
    PaperConfig,
    TrainedImitator,
    episode_metrics,
    observe_demonstration,
    recognize_episode,
    summarize_metrics,
    train_imitator,
)
from sporadic.imitation import MissingLink

TINY = PaperConfig(approach_ball_traces=600, life_seconds=500.0, noise_draws=4)


@pytest.fixture(scope="module")
def imitator(tmp_path_factory):
    cache = tmp_path_factory.mktemp("imitators")
    return train_imitator(TINY, cache_dir=cache), cache


@pytest.fixture(scope="module")
def lift(imitator):
    return observe_demonstration(imitator[0], 3, "lift", TINY)


def test_trained_imitator_is_consistent_and_reloads_from_the_cache(imitator):
    imit, cache = imitator
    k = imit.knowledge
    k.check()
    assert k.skill_names == ("approach_ball", "approach_goal")
    assert all(n > 0 for n in imit.stats["calibration_steps"])
    again = train_imitator(TINY, cache_dir=cache)  # loaded, not retrained
    assert again.path == imit.path
    x = np.linspace(-0.1, 0.05, 7)
    for a, b in zip(imit.knowledge.votes, again.knowledge.votes, strict=True):
        assert a.vote(x, 0.01) == pytest.approx(b.vote(x, 0.01))
    assert isinstance(TrainedImitator.load(imit.path), TrainedImitator)
    # the own change range (the evidence of a missing link) survives the round trip
    lo, hi = imit.knowledge.change_range.T
    assert (lo < 0).all() and (hi > 0).all()
    np.testing.assert_allclose(again.knowledge.change_range, imit.knowledge.change_range)
    # and so does the range per span length (row vote_window - 1 is the change range)
    cs = imit.knowledge.change_by_span
    np.testing.assert_allclose(again.knowledge.change_by_span, cs)
    np.testing.assert_allclose(cs[TINY.vote_window - 1], imit.knowledge.change_range)
    # the own changes of the ball's height: the imitator never lifts, so it never rose
    assert imit.knowledge.novelty_fields == again.knowledge.novelty_fields == ("h_b",)
    fs = imit.knowledge.field_by_span
    np.testing.assert_allclose(again.knowledge.field_by_span, fs)
    assert fs.shape[1:] == (1, 2) and fs.shape[0] >= TINY.vote_window
    assert fs[:, 0, 1].max() < 0.01


def test_observed_demonstration_shows_all_three_skills_and_no_labels(lift):
    assert lift.delivered
    assert {"approach_ball", "lift_ball", "approach_goal"} <= set(lift.labels.tolist())
    fields = {f.name for f in dataclasses.fields(lift.observed)}
    assert fields == {"times", "visible", "pose", "balls", "wellbeing", "target", "observer",
                      "config"}
    assert lift.observed.visible_fraction > 0.5
    # the episode ends where the well-being rose: Alg. 1's condition e_1 < e_T
    assert lift.episode.wellbeing[-1, 0] > lift.episode.wellbeing[0, 0]


def test_observing_is_deterministic(imitator, lift):
    again = observe_demonstration(imitator[0], 3, "lift", TINY)
    assert np.array_equal(again.observed.pose, lift.observed.pose)
    assert np.array_equal(again.labels, lift.labels)


def test_recognition_of_a_real_lift_finds_a_missing_link_over_the_lift(imitator, lift):
    res = recognize_episode(imitator[0], lift, METHODS, TINY)
    T = len(lift.episode)
    for m in METHODS:
        assert res[m].recognition.labels.shape == (T,)
    for decoder in ("viterbi", "online"):
        m = res[decoder].metrics
        assert m["link_found"], m
        assert m["link_iou"] > 0.4, m
    # the greedy baseline cannot declare a missing link at all
    assert res["greedy"].metrics["n_links"] == 0


def test_skillset_control_runs_the_imitators_own_skills(imitator):
    from sporadic.skills.demonstrators import SkillsetDemonstrator
    from sporadic.world import World

    imit = imitator[0]
    demo = SkillsetDemonstrator.from_world(World(), approach_ball=imit.approach_ball)
    assert demo.skills["approach_ball"] is imit.approach_ball
    cfg = dataclasses.replace(TINY, max_steps=300)
    ep = observe_demonstration(imit, 3, "skillset", cfg)
    assert set(ep.labels.tolist()) <= {"approach_ball", "approach_goal"}
    assert "approach_ball" in set(ep.labels.tolist())
    assert not ep.delivered  # it cannot lift, so it never delivers
    # the imitator's own skill object is not used (a copy is): its state is untouched
    assert observe_demonstration(imit, 3, "skillset", cfg).labels.tolist() == ep.labels.tolist()


def test_link_evidence_only_removes_missing_links(imitator, lift):
    with_ev = recognize_episode(imitator[0], lift, ("viterbi",), TINY)["viterbi"]
    without = recognize_episode(imitator[0], lift, ("viterbi",),
                                dataclasses.replace(TINY, link_evidence=False))["viterbi"]
    assert with_ev.model.novelty is not None and without.model.novelty is None
    def vote_links(r):
        return {(g.t_start, g.t_end) for g in r.recognition.missing_links if g.cause == "votes"}

    assert vote_links(with_ev) <= vote_links(without)
    # the lift drops the approach-goal error by its held-ball penalty: novel, so it stays
    assert with_ev.metrics["link_found"]


def test_metrics_match_a_hand_count():
    labels = np.array(["approach_ball"] * 5 + ["lift_ball"] * 4 + ["approach_goal"] * 6)
    # steps t -> t+1 are labelled by labels[t+1]: B steps 0-3, lift 4-7, G 8-13
    rec = SimpleNamespace(
        labels=np.array([0, 0, 0, 0, 0, -1, -1, -1, -1, -1, 1, 1, 1, 1, 1]),
        skill_names=("approach_ball", "approach_goal"),
        missing_links=(MissingLink(5, 10, 0, 1, "votes"),),
    )
    m = episode_metrics(rec, labels)
    assert m["recall_B"] == 1.0  # steps 0-3 are all B
    assert m["recall_link"] == pytest.approx(3 / 4)  # steps 5, 6, 7 of 4-7
    assert m["recall_G"] == pytest.approx(4 / 6)  # steps 10-13 of 8-13
    assert m["agreement"] == pytest.approx((1 + 3 / 4 + 4 / 6) / 3)
    assert m["link_found"] and m["extra_links"] == 0
    assert m["link_iou"] == pytest.approx(3 / 6)  # [5, 10) vs [4, 8)
    push = episode_metrics(rec, np.array(["approach_ball"] * 8 + ["push_ball"] * 7))
    assert push["false_link"] is True
    s = summarize_metrics([m, push])
    assert s["false_links"] == 1.0 and s["link_found"] == 1.0 and s["n_lift"] == 1


def test_fig5_is_drawn_from_a_real_run(imitator, lift, tmp_path):
    from sporadic.report.fig5 import plot_fig5

    res = recognize_episode(imitator[0], lift, ("viterbi", "online"), TINY)
    path = plot_fig5(lift.labels, {m: res[m].recognition for m in res}, tmp_path / "f.png")
    import matplotlib.image as mpimg

    img = mpimg.imread(path)
    assert img.ndim == 3 and img.shape[0] > 100 and img.shape[1] > 400
    with pytest.raises(ValueError, match="labels"):
        plot_fig5(lift.labels[:-3], {m: res[m].recognition for m in res}, tmp_path / "g.png")


def test_bad_arguments_give_clear_errors(imitator, lift):
    with pytest.raises(ValueError, match="variant"):
        observe_demonstration(imitator[0], 0, "juggle", TINY)
    with pytest.raises(ValueError, match="methods"):
        recognize_episode(imitator[0], lift, ("viterbi", "magic"), TINY)
