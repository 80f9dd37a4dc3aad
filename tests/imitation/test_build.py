"""Building the RECOGNIZE input from the imitator's knowledge: oracles, calibration, errors."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sporadic.imitation import RecognitionModel, recognize
from sporadic.imitation.build import (
    APPLICABILITY_FLOOR,
    ImitatorKnowledge,
    SkillVotes,
    applicability,
    build_recognition_model,
    change_noise,
    change_range,
    greedy_policy,
    marginal_log_emission,
    novel_rises,
    novel_steps,
    rising_steps,
    span_changes,
    value_noise,
    window_changes,
)
from sporadic.imitation.perspective import SubjectiveEpisode, perspective_transform
from sporadic.skills.errors import approach_ball_error, approach_goal_error
from sporadic.strategy import NearestNeighbourAbstraction, StrategyLayer
from sporadic.world import ObservedEpisode, ObserverConfig
from sporadic.world.perception import GRIP_POINT

FIELDS = ("ball_in_view", "w_b", "d_z", "d_c", "battery")
LOW = [0.0, 0.0, 0.0, 0.0, 0.0]
HIGH = [1.0, 0.5, 10.0, 10.0, 0.6]


# --------------------------------------------------------------------------- changes


@pytest.mark.parametrize("window", [1, 3, 9])
def test_window_changes_equal_a_brute_force_median(window):
    rng = np.random.default_rng(window)
    e = np.cumsum(rng.normal(-0.05, 0.1, size=40))
    d = np.diff(e)
    h = window // 2
    brute = [np.median(d[max(0, t - h): t + h + 1]) for t in range(d.size)]
    assert window_changes(e, window) == pytest.approx(brute)


def test_window_changes_reject_bad_input():
    with pytest.raises(ValueError, match="odd"):
        window_changes([1.0, 2.0, 3.0], window=4)
    with pytest.raises(ValueError, match="at least 2"):
        window_changes([1.0])
    with pytest.raises(ValueError, match="finite"):
        window_changes([1.0, np.nan, 2.0])


# --------------------------------------------------------------------------- votes


def _fitted_votes(rng, window=3):
    runs = [5.0 + np.cumsum(-rng.uniform(0.02, 0.08, size=40)) for _ in range(50)]
    return SkillVotes(window=window).fit(np.concatenate(runs), lengths=[40] * 50)


def test_votes_are_calibrated_posteriors_against_standing_still():
    """Steps of the skill and standing-still steps, seen with noise sigma, in equal parts:
    among the steps with vote p, a fraction p are the skill's (reliability)."""
    rng = np.random.default_rng(0)
    sv = _fitted_votes(rng, window=1)
    sigma = 0.03
    n = 40000
    is_skill = rng.random(n) < 0.5
    true = np.where(is_skill, rng.choice(sv.changes_, n), 0.0)
    seen = true + rng.normal(0.0, sigma, n)
    v = sv.vote(seen, sigma)
    bins = np.linspace(0, 1, 6)
    idx = np.clip(np.digitize(v, bins) - 1, 0, 4)
    for k in range(5):
        sel = idx == k
        if sel.sum() > 500:
            assert abs(is_skill[sel].mean() - v[sel].mean()) < 0.06


def test_votes_fall_with_less_progress_and_rise_with_less_noise():
    sv = _fitted_votes(np.random.default_rng(1))
    v = sv.vote(np.array([-0.08, -0.05, -0.01, 0.0, 0.05]), 0.01)
    assert np.all(np.diff(v) <= 1e-12)
    assert v[1] > 0.99 and v[3] < 0.05
    # the same small change is more telling when the observation is cleaner
    assert sv.vote([-0.02], 0.002)[0] > sv.vote([-0.02], 0.05)[0]


def test_votes_round_trip_and_errors(tmp_path):
    sv = _fitted_votes(np.random.default_rng(2))
    sv.save(tmp_path / "v.npz")
    back = SkillVotes.load(tmp_path / "v.npz")
    x = np.linspace(-0.1, 0.1, 11)
    assert back.vote(x, 0.01) == pytest.approx(sv.vote(x, 0.01))
    with pytest.raises(RuntimeError, match="not fitted"):
        SkillVotes().vote([0.0], 0.1)
    with pytest.raises(ValueError, match="progress"):
        SkillVotes(window=1).fit(np.arange(10.0))  # the error only ever rises
    with pytest.raises(ValueError, match="lengths"):
        SkillVotes().fit(np.arange(10.0), lengths=[3, 3])
    with pytest.raises(ValueError, match="finite"):
        sv.vote([np.nan], 0.1)


# --------------------------------------------------------------------------- emissions


def _abstraction(rng, n=30):
    ab = NearestNeighbourAbstraction.from_ranges(LOW, HIGH, novelty_radius=0.3)
    pts = rng.uniform(LOW, HIGH, size=(n, 5))
    pts[:, 0] = rng.integers(0, 2, n)
    ab.extend(pts)
    return ab


def test_marginal_emission_with_everything_seen_is_the_abstractions_emission():
    rng = np.random.default_rng(3)
    ab = _abstraction(rng)
    x = rng.uniform(LOW, HIGH, size=(12, 5))
    assert marginal_log_emission(ab, x, [True] * 5) == pytest.approx(ab.log_emission(x))


def test_marginal_emission_equals_the_abstraction_on_the_seen_dimensions():
    rng = np.random.default_rng(4)
    ab = _abstraction(rng)
    seen = [True, True, True, True, False]
    sub = NearestNeighbourAbstraction.from_ranges(LOW[:4], HIGH[:4], novelty_radius=0.3,
                                                  bandwidth=ab.effective_bandwidth)
    for r in range(ab.n_regions_):
        for p in ab.prototypes_[ab.labels_ == r]:
            sub.add_prototype(p[:4], region=r if r < sub.n_regions_ else None)
    x = rng.uniform(LOW, HIGH, size=(8, 5))
    x[:, 4] = np.nan  # the battery is not observed
    assert marginal_log_emission(ab, x, seen) == pytest.approx(sub.log_emission(x[:, :4]))


# --------------------------------------------------------------------------- SMDP parts


def test_applicability_formula():
    a = applicability(np.array([[0.0, 1.0, 9.0]]))
    assert a.tolist()[0] == pytest.approx([APPLICABILITY_FLOOR, 0.525, 0.905])
    with pytest.raises(ValueError):
        applicability(np.array([[-1.0]]))


def _knowledge(rng):
    ab = NearestNeighbourAbstraction.from_ranges(LOW, HIGH, novelty_radius=0.3)
    layer = StrategyLayer(ab, n_skills=2)
    for _ in range(40):
        start = np.array([1.0, rng.uniform(0.05, 0.2), rng.uniform(2, 8), 5.0, 0.5])
        mid = np.array([1.0, 0.47, start[2] + rng.normal(0, 0.3), 5.0, 0.5])
        end = np.array([1.0, 0.47, 0.9, 5.0, 0.5])
        layer.record(start, 0, mid, [0.0, 0.0], rng.uniform(3, 8))
        layer.record(mid, 1, end, [0.5, 0.0], rng.uniform(10, 20))
    layer.replan()
    votes = (_fitted_votes(rng), _fitted_votes(rng))
    return ImitatorKnowledge(layer, FIELDS, ("approach_ball", "approach_goal"),
                             (approach_ball_error, approach_goal_error), votes, 0.1)


def _subjective(rng, n=30):
    obs = np.zeros((n, 6))
    obs[:, 2] = np.linspace(0.1, 0.47, n)
    obs[:, 4] = np.linspace(6.0, 4.0, n)
    valid = np.ones(n, bool)
    valid[10:14] = False
    return SubjectiveEpisode(
        times=0.1 * np.arange(1, n + 1), obs=obs, ball_in_view=np.ones(n, bool),
        observed=valid.copy(), valid=valid, wellbeing=np.full(n, 0.5),
        charger=np.column_stack([np.full(n, 5.0), np.zeros(n)]),
    )


def test_build_gives_a_valid_model_with_uninformative_invalid_frames():
    rng = np.random.default_rng(5)
    k = _knowledge(rng)
    sub = _subjective(rng)
    m = build_recognition_model(k, sub, noise=0.01, theta=0.4)
    assert isinstance(m, RecognitionModel)
    S, B, T = k.layer.abstraction.n_regions_, 2, len(sub)
    assert m.log_emission.shape == (T, S) and m.step_votes.shape == (T - 1, B)
    assert np.all((m.step_votes >= 0) & (m.step_votes <= 1))
    assert np.all((m.applicability > 0) & (m.applicability <= 1))
    assert np.all(m.mean_duration >= 1)
    assert np.exp(m.log_prior).sum() == pytest.approx(1.0)
    for b in range(B):
        rows = m.transitions[b].sum(axis=1)
        assert np.all((np.abs(rows - 1) < 1e-9) | (np.abs(rows) < 1e-9))
    # frames 10..13 unseen: same emission for every region, neutral votes around them
    assert np.all(m.log_emission[10:14] == 0.0)
    assert np.all(m.step_votes[9:14] == pytest.approx(0.4))
    # durations are the SMDP's seconds in observation steps, shrunk to the skill's mean
    model = k.layer.model
    n, d = model.visits_, model.mean_duration_ / 0.1
    overall = (n * d).sum(axis=0) / n.sum(axis=0)
    assert m.mean_duration == pytest.approx(
        np.maximum((n * d + overall) / (n + 1.0), 1.0))
    # transitions: add-1/2 smoothing over the regions where the skill was tried
    for b in range(B):
        t = model.transition(b).toarray()
        want = np.where(n[:, b:b + 1] > 0, (n[:, b:b + 1] * t + 0.5) / (n[:, b:b + 1] + 0.5 * S),
                        0.0)
        assert m.transitions[b].toarray() == pytest.approx(want)
    rec = recognize(m, decoding="viterbi")
    assert rec.labels.shape == (T,)
    greedy = greedy_policy(k.layer, (1.0, 0.0))
    assert greedy.shape == (S,) and np.all((greedy >= 0) & (greedy < B))


def test_build_rejects_bad_input():
    rng = np.random.default_rng(6)
    k = _knowledge(rng)
    sub = _subjective(rng)
    with pytest.raises(ValueError, match="at least 2"):
        build_recognition_model(k, sub.window(0, 1))
    bad = dataclasses.replace(sub, obs=np.where(np.arange(len(sub))[:, None] == 3, np.nan,
                                                sub.obs))
    with pytest.raises(ValueError, match="NaN"):
        build_recognition_model(k, bad)
    with pytest.raises(ValueError, match="dimensions"):
        build_recognition_model(dataclasses.replace(k, fields=FIELDS[:4]), sub)
    with pytest.raises(ValueError, match="skills"):
        build_recognition_model(dataclasses.replace(k, skill_names=("a", "b", "c")), sub)
    more = dataclasses.replace(
        k, skill_names=("a", "b", "c"), error_fns=k.error_fns + (approach_ball_error,),
        votes=k.votes + (k.votes[0],))
    with pytest.raises(ValueError, match="mismatched skills"):
        build_recognition_model(more, sub)
    with pytest.raises(TypeError, match="SubjectiveEpisode"):
        build_recognition_model(k, sub.obs)


def test_change_noise_is_zero_without_noise_and_grows_with_it():
    n = 40
    t = 0.1 * np.arange(1, n + 1)
    pose = np.column_stack([np.linspace(-3, -1, n), np.full(n, -2.0), np.zeros(n)])
    balls = np.tile([[[0.5, -2.0, 0.11]]], (n, 1, 1))

    def episode(cfg):
        return ObservedEpisode(times=t, visible=np.ones(n, bool), pose=pose, balls=balls,
                               wellbeing=np.full(n, 0.5), config=cfg)

    fns = (approach_ball_error, approach_goal_error)
    quiet = ObserverConfig(pose_noise_xy=0.0, pose_noise_yaw=0.0, ball_noise=0.0,
                           wellbeing_noise=0.0)
    zero = change_noise(episode(quiet), perspective_transform, fns, window=3, rng=0)
    assert zero.shape == (n - 1, 2) and np.allclose(zero, 0.0)
    loud = change_noise(episode(ObserverConfig()), perspective_transform, fns, window=3, rng=0)
    assert np.all(loud[:, 1] > 1e-3)
    louder = change_noise(episode(ObserverConfig(pose_noise_xy=0.08)), perspective_transform,
                          fns, window=3, rng=0)
    assert louder[:, 1].mean() > 2 * loud[:, 1].mean()


# --------------------------------------------------------------------------- novelty


def test_span_changes_and_change_range_match_brute_force():
    rng = np.random.default_rng(3)
    e = rng.normal(size=(40, 2)).cumsum(axis=0)
    lengths = [7, 1, 12, 20]
    for span in (1, 3, 9):
        d = span_changes(e, span)
        for t in range(39):
            a = min(max(t - span // 2, 0), 39)
            b = min(a + span, 39)
            assert d[t] == pytest.approx(e[b] - e[a])
        own = [e[k + span] - e[k] for a0, n in zip(np.cumsum([0] + lengths[:-1]), lengths,
                                                  strict=True)
               for k in range(a0, a0 + n - span)]
        got = change_range(e, lengths, span=span)
        assert got[:, 0] == pytest.approx(np.min(own, axis=0))
        assert got[:, 1] == pytest.approx(np.max(own, axis=0))
    with_nan = e.copy()
    with_nan[0, 1] = np.nan  # a skill's error missing at one step is ignored
    assert np.isfinite(change_range(with_nan)).all()
    with pytest.raises(ValueError, match="lengths"):
        change_range(e, [5, 5])
    with pytest.raises(ValueError, match="span"):
        change_range(e, span=40)


def test_novel_steps_flag_progress_beyond_the_own_range_only():
    # an error falling at most 0.1 per own step; observed: steady, then a drop of 1
    e = np.array([3.0, 2.95, 2.9, 1.9, 1.85, 1.8, 2.8, 2.75])[:, None]
    own = np.array([[-0.1, 0.1]])
    valid = np.ones(8, dtype=bool)
    assert novel_steps(e, valid, own, 0.01).tolist() == [False, False, True, False, False,
                                                         False, False]
    # a rise as large is a failure, not a skill: novel only both ways
    both = novel_steps(e, valid, own, 0.01, both_ways=True)
    assert both.tolist() == [False, False, True, False, False, True, False]
    # within the noise it is not novel
    assert not novel_steps(e, valid, own, 0.3).any()
    # a span of 3 steps (clipped to the episode) sees the drop from the steps around it too
    assert novel_steps(e, valid, own * 3, 0.01, span=3).tolist()[:5] == [True, True, True,
                                                                       True, False]
    # an invalid frame at an end of the span: no information
    valid[3] = False
    assert not novel_steps(e, valid, own, 0.01)[2]
    with pytest.raises(ValueError, match="own_range"):
        novel_steps(e, valid, [[0.1, -0.1]], 0.01)
    with pytest.raises(ValueError, match="tolerance"):
        novel_steps(e, valid, own, 0.01, tolerance=-1.0)


# --------------------------------------------------------------------------- field evidence

H_B = 3  # column of h_b in OBS_FIELDS


def _own_flat(S=30):
    """The own life never moved the field: its largest rise over any span is 0."""
    return np.zeros((S, 1, 2))


def test_novel_rises_flag_a_lift_across_an_unseen_stretch_and_nothing_flat():
    # the ball's height: on the floor, then held up at 0.39; frames 12-22 not seen
    h = np.where(np.arange(40) < 16, 0.0, 0.39)[:, None]
    seen = np.ones(40, bool)
    seen[12:23] = False
    got = novel_rises(h, seen, _own_flat(), 0.01, span=9, across=True)
    # exactly the steps of the unseen stretch (frames 11 -> 23): the rise is there only
    assert np.flatnonzero(got).tolist() == list(range(11, 23))
    # not across the stretch: spans reaching into it from one side do not count
    assert not novel_rises(h, seen, _own_flat(), 0.01, span=9).any()
    # a flat field, one that falls (a ball set down) or one that rises within the noise
    # (4 sd of sqrt(2) x 0.1) is no evidence
    assert not novel_rises(np.zeros((40, 1)), seen, _own_flat(), 0.01, span=9,
                           across=True).any()
    assert not novel_rises(0.39 - h, seen, _own_flat(), 0.01, span=9, across=True).any()
    assert not novel_rises(h, seen, _own_flat(), 0.1, span=9, across=True).any()
    # a rise the own life also made (0.5 over 11 steps or more) is no evidence either
    own = np.zeros((30, 1, 2))
    own[10:, 0, 1] = 0.5
    assert not novel_rises(h, seen, own, 0.01, span=9, across=True).any()
    # seen, the rise is novel over the spans of 9 steps that hold it
    every = novel_rises(h, np.ones(40, bool), _own_flat(), 0.01, span=9)
    assert np.flatnonzero(every).tolist() == list(range(11, 20))
    # a margin the perception does not resolve (the transform's floor_tolerance, 0.05 m):
    # a lift (0.39) is still novel, a rise of 0.03 that the noise estimate missed is not
    assert np.flatnonzero(novel_rises(h, seen, _own_flat(), 0.01, span=9, across=True,
                                      margin=0.05)).tolist() == list(range(11, 23))
    spike = np.where(np.arange(40) == 30, 0.03, 0.0)[:, None]
    assert novel_rises(spike, np.ones(40, bool), _own_flat(), 0.001, span=9).any()
    assert not novel_rises(spike, np.ones(40, bool), _own_flat(), 0.001, span=9,
                           margin=0.05).any()
    with pytest.raises(ValueError, match="margin"):
        novel_rises(h, seen, _own_flat(), 0.01, margin=-0.1)
    with pytest.raises(ValueError, match="by_span"):
        novel_rises(h, seen, np.zeros((30, 2, 2)), 0.01)
    with pytest.raises(ValueError, match="noise"):
        novel_rises(h, seen, _own_flat(), -1.0)


def test_value_noise_is_zero_without_noise_and_holds_the_held_balls_height_noise():
    n = 30
    t = 0.1 * np.arange(1, n + 1)
    pose = np.column_stack([np.linspace(-3, -2, n), np.full(n, -2.0), np.zeros(n)])
    grip = pose[:, :2] + np.array(GRIP_POINT)
    held = np.column_stack([grip, np.full(n, 0.5)])[:, None, :]  # a ball up in the gripper
    floor = np.tile([[[3.0, 2.0, 0.11]]], (n, 1, 1))  # a ball far away on the floor

    def episode(cfg, balls):
        return ObservedEpisode(times=t, visible=np.ones(n, bool), pose=pose, balls=balls,
                               wellbeing=np.full(n, 0.5), config=cfg)

    def hb(obs):
        return obs[:, H_B]

    quiet = ObserverConfig(pose_noise_xy=0.0, pose_noise_yaw=0.0, ball_noise=0.0,
                           wellbeing_noise=0.0)
    assert np.allclose(value_noise(episode(quiet, held), perspective_transform, [hb], rng=0), 0)
    # far from the gripper h_b is 0 whatever the noise
    assert np.allclose(value_noise(episode(ObserverConfig(), floor), perspective_transform,
                                   [hb], rng=0), 0.0)
    one = value_noise(episode(ObserverConfig(), held), perspective_transform, [hb], rng=0)
    assert one.shape == (n, 1) and np.all(one > 0.002)
    # the ball's noise is 0.02 per coordinate: the spread of its height is about that or
    # less (unsmoothed: the transform's defaults smooth nothing)
    assert 0.01 < np.sqrt(np.mean(one ** 2)) < 0.04
    # over a window the variance is the mean of the frames' variances (cut at the ends)
    three = value_noise(episode(ObserverConfig(), held), perspective_transform, [hb],
                        window=3, rng=0)
    v = one[:, 0] ** 2
    want = [v[max(k - 1, 0):k + 2].mean() for k in range(n)]
    assert three[:, 0] ** 2 == pytest.approx(want)


def _lift_unseen(n=40, lift=True):
    """A synthetic episode: the demonstrator drives, the ball goes up while it is not seen."""
    obs = np.zeros((n, 6))
    obs[:, 4] = np.linspace(6.0, 4.0, n)
    if lift:
        obs[16:, H_B] = 0.39
    seen = np.ones(n, bool)
    seen[12:23] = False
    return SubjectiveEpisode(
        times=0.1 * np.arange(1, n + 1), obs=obs, ball_in_view=np.zeros(n, bool),
        observed=seen.copy(), valid=seen, wellbeing=np.full(n, 0.5),
        charger=np.column_stack([np.full(n, 5.0), np.zeros(n)]),
    )


def test_a_ball_raised_while_unseen_is_evidence_of_a_missing_link():
    rng = np.random.default_rng(7)
    # the own range of the errors is wide (a drop of approach goal's held-ball penalty
    # across the stretch is within it): only the ball's height can tell
    k = dataclasses.replace(_knowledge(rng), change_range=np.array([[-3.0, 3.0]] * 2),
                            novelty_fields=("h_b",), field_by_span=_own_flat())
    for lift in (True, False):
        sub = _lift_unseen(lift=lift)
        plain = build_recognition_model(k, sub, noise=0.01, novelty_noise=0.01, novelty_span=9)
        assert not plain.novelty.any()
        m = build_recognition_model(k, sub, noise=0.01, novelty_noise=0.01, novelty_span=9,
                                    field_noise=0.01)
        assert m.novelty.any() == lift
        if lift:
            assert np.flatnonzero(m.novelty).tolist() == list(range(11, 23))
        rec = recognize(m, decoding="viterbi", min_gap=5, min_explained=1, evidence_reach=4)
        links = [(g.t_start, g.t_end) for g in rec.missing_links]
        assert bool(links) == lift
        if lift:
            assert links == [(11, 23)]
        assert not recognize(plain, decoding="viterbi", min_gap=5, min_explained=1,
                             evidence_reach=4).missing_links


def test_a_rise_within_the_field_margin_is_no_evidence():
    rng = np.random.default_rng(7)
    k = dataclasses.replace(_knowledge(rng), change_range=np.array([[-3.0, 3.0]] * 2),
                            novelty_fields=("h_b",), field_by_span=_own_flat())
    sub = _lift_unseen()
    small = dataclasses.replace(sub, obs=np.where(np.arange(6) == H_B, sub.obs * 0.03 / 0.39,
                                                  sub.obs))
    kw = dict(noise=0.01, novelty_noise=0.01, novelty_span=9, field_noise=0.001)
    # a rise of 0.03 m (a noise spike the floor clip let through, smoothed) is evidence
    # without a margin, not with the transform's floor tolerance (0.05 m); the lift is
    assert build_recognition_model(k, small, **kw).novelty.any()
    assert not build_recognition_model(k, small, **kw, field_margin=0.05).novelty.any()
    lifted = build_recognition_model(k, sub, **kw, field_margin=0.05)
    assert np.flatnonzero(lifted.novelty).tolist() == list(range(11, 23))


def test_field_evidence_arguments_are_checked():
    rng = np.random.default_rng(8)
    k = dataclasses.replace(_knowledge(rng), change_range=np.array([[-3.0, 3.0]] * 2))
    sub = _lift_unseen()
    with pytest.raises(ValueError, match="novelty_fields is empty"):
        build_recognition_model(k, sub, novelty_noise=0.01, field_noise=0.01)
    kf = dataclasses.replace(k, novelty_fields=("h_b",), field_by_span=_own_flat())
    with pytest.raises(ValueError, match="needs novelty_noise"):
        build_recognition_model(kf, sub, field_noise=0.01)
    with pytest.raises(ValueError, match="field_by_span"):
        build_recognition_model(dataclasses.replace(kf, field_by_span=None), sub)
    with pytest.raises(ValueError, match="field_by_span"):
        build_recognition_model(dataclasses.replace(k, field_by_span=_own_flat()), sub)


def test_rising_steps_are_the_steps_of_a_seen_rise_only():
    # h_b rises from the floor over frames 20-30 (0.039 per step), seen throughout
    h = (np.clip(np.arange(50.0) - 20, 0, 10) * 0.039)[:, None]
    seen = np.ones(50, bool)
    inside = rising_steps(h, seen, _own_flat(), 0.01, span=9)
    centred = novel_rises(h, seen, _own_flat(), 0.01, span=9)
    # the centred spans also flag steps before and after the rise; inside does not
    assert set(np.flatnonzero(inside)) <= set(range(20, 30)) < set(np.flatnonzero(centred))
    assert set(range(22, 28)) <= set(np.flatnonzero(inside))
    # with less noise every step of the rise is inside (each side's span holds one step of
    # it, 0.039, more than 4 sd)
    assert np.flatnonzero(rising_steps(h, seen, _own_flat(), 0.001, span=9)).tolist() == list(
        range(20, 30))
    # nothing inside a flat field, a fall, or a rise the noise explains
    assert not rising_steps(np.zeros((50, 1)), seen, _own_flat(), 0.01, span=9).any()
    assert not rising_steps(0.39 - h, seen, _own_flat(), 0.01, span=9).any()
    assert not rising_steps(h, seen, _own_flat(), 0.2, span=9).any()
    # with a margin of 0.05, a step is inside when each side's span holds more than that:
    # the rise's first and last step are not
    assert np.flatnonzero(rising_steps(h, seen, _own_flat(), 0.001, span=9,
                                       margin=0.05)).tolist() == list(range(21, 29))
    # a rise not seen (frames 18-32 lost) has no step inside it that was seen
    seen[18:33] = False
    assert not rising_steps(h, seen, _own_flat(), 0.01, span=9).any()


def test_field_votes_put_no_own_skill_at_the_steps_of_a_seen_lift():
    rng = np.random.default_rng(9)
    k = dataclasses.replace(_knowledge(rng), change_range=np.array([[-3.0, 3.0]] * 2),
                            novelty_fields=("h_b",), field_by_span=_own_flat())
    n = 50
    obs = np.zeros((n, 6))
    obs[:, 4] = 4.0  # the demonstrator stands still and lifts the ball over frames 20-30
    obs[:, H_B] = np.clip(np.arange(n) - 20, 0, 10) * 0.039
    sub = SubjectiveEpisode(
        times=0.1 * np.arange(1, n + 1), obs=obs, ball_in_view=np.zeros(n, bool),
        observed=np.ones(n, bool), valid=np.ones(n, bool), wellbeing=np.full(n, 0.5),
        charger=np.column_stack([np.full(n, 5.0), np.zeros(n)]))
    kw = dict(noise=0.01, novelty_noise=0.01, novelty_span=9, field_noise=0.001)
    plain = build_recognition_model(k, sub, **kw)
    m = build_recognition_model(k, sub, **kw, field_votes=True)
    rising = np.arange(20, 30)
    assert np.all(m.step_votes[rising] == 0.0)
    others = np.setdiff1d(np.arange(n - 1), rising)
    np.testing.assert_array_equal(m.step_votes[others], plain.step_votes[others])
    np.testing.assert_array_equal(m.novelty, plain.novelty)
    rec = recognize(m, decoding="viterbi", min_gap=5, min_explained=1, evidence_reach=4)
    assert any(g.t_start <= 20 and 30 <= g.t_end for g in rec.missing_links)
    # a flat field changes no vote
    flat = dataclasses.replace(sub, obs=np.where(np.arange(6) == H_B, 0.0, obs))
    np.testing.assert_array_equal(
        build_recognition_model(k, flat, **kw, field_votes=True).step_votes,
        build_recognition_model(k, flat, **kw).step_votes)
    with pytest.raises(ValueError, match="field_votes needs field_noise"):
        build_recognition_model(k, sub, noise=0.01, novelty_noise=0.01, field_votes=True)
