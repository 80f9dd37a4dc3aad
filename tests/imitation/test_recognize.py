import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sporadic.imitation import (
    DECODER_ALGORITHMS,
    VOTE_FLOOR,
    RecognitionModel,
    explained_segments,
    recognize,
    viterbi,
    worth_imitating,
)


def _kwargs(model, **changes):
    base = dict(
        log_emission=model.log_emission,
        step_votes=model.step_votes,
        applicability=model.applicability,
        transitions=model.transitions,
        mean_duration=model.mean_duration,
        log_prior=model.log_prior,
        skill_names=model.skill_names,
        theta=model.theta,
    )
    base.update(changes)
    return base


def _check_tiling(rec, model):
    """Gamma and Psi tile the episode; labels and regions agree with the records."""
    n_obs = model.n_steps
    owner = np.full(n_obs - 1, -2)
    for tr in rec.transitions:
        assert 0 <= tr.t_start < tr.t_end <= n_obs - 1
        assert (owner[tr.t_start : tr.t_end] == -2).all()
        owner[tr.t_start : tr.t_end] = tr.skill
        assert 0 <= tr.skill < model.n_skills
        assert 0 <= tr.s_from < model.n_regions and 0 <= tr.s_to < model.n_regions
        assert 0.0 <= tr.score <= 1.0
        assert rec.regions[tr.t_start] == tr.s_from and rec.regions[tr.t_end] == tr.s_to
    for gap in rec.missing_links:
        assert 0 <= gap.t_start < gap.t_end <= n_obs - 1
        assert (owner[gap.t_start : gap.t_end] == -2).all()
        owner[gap.t_start : gap.t_end] = -1
        assert gap.cause in ("votes", "transitions")
        assert rec.regions[gap.t_start] == gap.region_start
        assert rec.regions[gap.t_end] == gap.region_end
    assert (owner != -2).all(), "a step is in neither a transition nor a missing link"
    np.testing.assert_array_equal(rec.labels[:-1], owner)
    assert rec.labels[-1] == rec.labels[-2]
    assert rec.labels.shape == (n_obs,) and rec.regions.shape == (n_obs,)
    assert ((rec.regions >= 0) & (rec.regions < model.n_regions)).all()
    assert rec.segments[0][0] == 0 and rec.segments[-1][1] == n_obs - 1
    assert len(rec.segments) == len(rec.missing_links) + 1


# --------------------------------------------------------------------------- exactness


@pytest.mark.parametrize("kernel", ["numba", "numpy"])
@pytest.mark.parametrize("seed", range(12))
def test_viterbi_decoder_equals_brute_force_without_gaps(seed, kernel, helpers):
    rng = np.random.default_rng(seed)
    n_regions, n_skills = int(rng.integers(1, 4)), int(rng.integers(1, 3))
    n_obs = int(rng.integers(2, 5 if n_regions * n_skills > 3 else 6))
    model = helpers.random_model(
        seed, n_obs, n_regions, n_skills, theta=0.0, zero_rows=0.0, unit_duration=0.0
    )
    rec = recognize(model, decoding="viterbi", kernel=kernel)
    assert rec.missing_links == ()
    best = helpers.brute_force(model, 0, n_obs - 1)
    assert rec.log_likelihood == pytest.approx(best, rel=1e-10, abs=1e-10)
    ours = helpers.path_score(model, 0, rec.regions, rec.labels[:-1])
    assert ours == pytest.approx(best, rel=1e-10, abs=1e-10)
    _check_tiling(rec, model)


@pytest.mark.parametrize("kernel", ["numba", "numpy"])
@pytest.mark.parametrize("seed", range(8))
def test_viterbi_decoder_equals_brute_force_within_each_segment(seed, kernel, helpers):
    model = helpers.random_model(
        1000 + seed, 7, 2, 2, theta=0.35, zero_rows=0.0, unit_duration=0.0, exact_votes=0.0
    )
    rec = recognize(model, decoding="viterbi", min_gap=1, min_explained=1, kernel=kernel)
    segments, gaps = explained_segments(model.step_votes, 0.35, min_gap=1, min_explained=1)
    assert rec.segments == segments
    assert [(g.t_start, g.t_end) for g in rec.missing_links] == list(gaps)
    total = 0.0
    starts = {a for a, _ in gaps}
    for u, v in segments:
        # a segment a missing link follows ends its last skill's run (run_ends)
        best = helpers.brute_force(model, u, v, ends=v in starts)
        total += best
        ours = helpers.path_score(model, u, rec.regions[u : v + 1], rec.labels[u:v],
                                  ends=v in starts and best > -np.inf)
        assert ours == pytest.approx(best, rel=1e-10, abs=1e-10)
    assert rec.log_likelihood == pytest.approx(total, rel=1e-10, abs=1e-10)


@pytest.mark.parametrize("kernel", ["numba", "numpy"])
@pytest.mark.parametrize("seed", range(4))
def test_without_run_ends_a_segment_before_a_link_may_go_on(seed, kernel, helpers):
    model = helpers.random_model(
        1000 + seed, 7, 2, 2, theta=0.35, zero_rows=0.0, unit_duration=0.0, exact_votes=0.0
    )
    rec = recognize(model, decoding="viterbi", min_gap=1, min_explained=1, kernel=kernel,
                    run_ends=False)
    segments, _ = explained_segments(model.step_votes, 0.35, min_gap=1, min_explained=1)
    total = sum(helpers.brute_force(model, u, v) for u, v in segments)
    assert rec.log_likelihood == pytest.approx(total, rel=1e-10, abs=1e-10)


@pytest.mark.parametrize("seed", range(5))
def test_single_skill_viterbi_decoder_is_plain_viterbi_on_observation_transitions(seed, helpers):
    # with one skill the joint model is an HMM over regions with transmat A_0 and the vote
    # folded into the emission of the step's start
    model = helpers.random_model(seed, 40, 6, 1, theta=0.0, zero_rows=0.0, unit_duration=0.0)
    rec = recognize(model, decoding="viterbi")
    a0 = model.observation_transition(0).toarray()
    w = np.maximum(model.step_votes[:, 0][:, None] * model.applicability[:, 0], VOTE_FLOOR)
    log_e = model.log_emission.copy()
    log_e[:-1] += np.log(w)
    with np.errstate(divide="ignore"):
        path, logprob = viterbi(model.log_prior, np.log(a0), log_e)
    assert rec.log_likelihood == pytest.approx(logprob, rel=1e-12)
    np.testing.assert_array_equal(rec.regions, path)


def test_dead_end_becomes_a_transition_missing_link(helpers):
    # one skill, mean duration 1 and never tried from region 1: nothing can follow region 1
    trans = sp.csr_array(np.array([[0.0, 1.0], [0.0, 0.0]]))
    model = RecognitionModel(
        log_emission=np.log([[0.9, 0.1], [0.1, 0.9], [0.5, 0.5], [0.5, 0.5]]),
        step_votes=np.full((3, 1), 0.9),
        applicability=np.ones((2, 1)),
        transitions=[trans],
        mean_duration=np.ones((2, 1)),
        log_prior=np.log([0.5, 0.5]),
        skill_names=["only"],
        theta=0.5,
    )
    for decoding in DECODER_ALGORITHMS:
        rec = recognize(model, decoding=decoding)
        assert any(g.cause == "transitions" for g in rec.missing_links), decoding
        _check_tiling(rec, model)
    rec = recognize(model, decoding="viterbi")
    assert np.isfinite(rec.log_likelihood)
    assert rec.transitions[0][:3] == (0, 0, 1)


# --------------------------------------------------------------------------- synthetic truth


@pytest.mark.parametrize("decoding", DECODER_ALGORITHMS)
@pytest.mark.parametrize("seed", range(4))
def test_three_phase_episode_recovers_b_gap_g(decoding, seed, helpers):
    model, truth_label, truth_region = helpers.three_phase_model(seed)
    rec = recognize(model, decoding=decoding)
    agree = np.mean(rec.labels[:-1] == truth_label[:-1])
    assert agree >= 0.9, (decoding, agree, rec.labels)
    long_gaps = [g for g in rec.missing_links if g.t_end - g.t_start >= 10]
    assert len(long_gaps) == 1
    gap = long_gaps[0]
    assert abs(gap.t_start - 30) <= 2 and abs(gap.t_end - 60) <= 2
    # the regions at the gap's ends are the true ones, up to one observation at a boundary
    assert gap.region_start in truth_region[gap.t_start - 1 : gap.t_start + 2]
    assert gap.region_end in truth_region[gap.t_end - 1 : gap.t_end + 2]
    assert rec.worth_imitating is True
    assert rec.label_names()[0] == "approach ball" and rec.label_names()[-1] == "approach goal"
    _check_tiling(rec, model)
    if decoding == "viterbi":
        assert len(rec.missing_links) == 1  # smoothing removes the single noisy dips
        assert np.mean(rec.regions == truth_region) >= 0.85
        skills = [tr.skill for tr in rec.transitions]
        assert skills[0] == 0 and skills[-1] == 1
        assert (0, 0, 1) in [tr[:3] for tr in rec.transitions]


def test_online_decoder_reports_every_dip_viterbi_smooths_it(helpers):
    model, _, _ = helpers.three_phase_model(0, noise_dips=0.0)
    votes = model.step_votes.copy()
    votes[10] = 0.0  # one unexplained step inside B
    noisy = RecognitionModel(**_kwargs(model, step_votes=votes))
    online = recognize(noisy, decoding="online")
    exact = recognize(noisy, decoding="viterbi")
    assert (10, 11) in [(g.t_start, g.t_end) for g in online.missing_links]
    assert (10, 11) not in [(g.t_start, g.t_end) for g in exact.missing_links]
    assert exact.labels[10] == 0
    raw = recognize(noisy, decoding="viterbi", min_gap=1, min_explained=1)
    assert [(g.t_start, g.t_end) for g in raw.missing_links] == [
        (g.t_start, g.t_end) for g in online.missing_links
    ]


def test_theta_override_and_extremes(helpers):
    model, _, _ = helpers.three_phase_model(1)
    assert recognize(model, theta=0.0).missing_links == ()
    everything = recognize(model, theta=1.0)
    assert (everything.labels == -1).all()
    assert len(everything.missing_links) == 1 and everything.transitions == ()
    assert everything.theta == 1.0


# --------------------------------------------------------------------------- properties


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    seed=st.integers(0, 2**31 - 1),
    n_obs=st.integers(2, 14),
    n_regions=st.integers(1, 4),
    n_skills=st.integers(1, 3),
    theta=st.floats(0.0, 1.0),
    min_gap=st.integers(1, 3),
    min_explained=st.integers(1, 3),
)
def test_no_decoder_crashes_and_outputs_stay_probabilities(
    helpers, seed, n_obs, n_regions, n_skills, theta, min_gap, min_explained
):
    model = helpers.random_model(seed, n_obs, n_regions, n_skills, theta=theta)
    for b in range(n_skills):
        a = model.observation_transition(b)
        assert (a.data >= 0).all() and (a.sum(axis=1) <= 1 + 1e-9).all()
    for decoding in DECODER_ALGORITHMS:
        rec = recognize(model, decoding=decoding, min_gap=min_gap, min_explained=min_explained)
        _check_tiling(rec, model)
        if decoding == "viterbi":
            assert np.isfinite(rec.log_likelihood)
        else:
            assert rec.log_likelihood is None


# --------------------------------------------------------------------------- segmentation


def _unknown_case():
    # seen: low votes at 2-4 with evidence at 3; unseen (neutral votes) at 5-8 and 12-14
    v = np.full((20, 1), 0.9)
    v[2:5] = 0.1
    unknown = np.zeros(20, bool)
    unknown[5:9] = unknown[12:15] = True
    v[unknown] = 0.5
    ev = np.zeros(20, bool)
    ev[3] = True
    return v, unknown, ev


def test_a_link_takes_in_an_unknown_stretch_only_where_its_evidence_is():
    v, unknown, ev = _unknown_case()
    # without the unknown mask the seen piece (3 steps) is shorter than min_gap
    assert explained_segments(v, 0.5, min_gap=5, min_explained=1, evidence=ev)[1] == ()
    # with it the piece reaches over the unseen stretch 5-8 to be long enough, but that
    # stretch lies at the link's edge, away from the evidence: it is trimmed again
    _, gaps = explained_segments(v, 0.5, min_gap=5, min_explained=1, evidence=ev,
                                 unknown=unknown, reach=1)
    assert gaps == ((2, 5),)
    # evidence inside the unseen stretch keeps it in the link
    ev2 = ev.copy()
    ev2[7] = True
    _, gaps = explained_segments(v, 0.5, min_gap=5, min_explained=1, evidence=ev2,
                                 unknown=unknown, reach=1)
    assert gaps == ((2, 9),)
    # a stretch that was only not seen, with no low vote and no evidence, is no link
    assert all(not (a <= 12 < b) for a, b in gaps)


def test_an_unseen_stretch_with_evidence_across_it_is_a_link():
    v = np.full((20, 1), 0.9)
    unknown = np.zeros(20, bool)
    unknown[6:14] = True
    v[unknown] = 0.5
    ev = np.zeros(20, bool)
    ev[6:14] = True
    _, gaps = explained_segments(v, 0.5, min_gap=5, min_explained=1, evidence=ev,
                                 unknown=unknown, reach=1)
    assert gaps == ((6, 14),)
    _, gaps = explained_segments(v, 0.5, min_gap=5, min_explained=1,
                                 evidence=np.zeros(20, bool), unknown=unknown, reach=1)
    assert gaps == ()


def test_novel_steps_across_an_unseen_stretch_use_the_own_rate():
    from sporadic.imitation.novelty import novel_steps

    # an error that falls 0.1 per step (the own largest fall over 3 steps: 0.3), unseen
    # at frames 10-19; across the gap (11 steps) the own skills could fall 1.1
    e = 5.0 - 0.1 * np.arange(30.0)
    seen = np.ones(30, bool)
    seen[10:20] = False
    slow = novel_steps(e[:, None], seen, [[-0.3, 0.3]], 0.01, span=3, across=True)
    assert not slow.any()
    # the same with a drop of 1.0 inside the gap: novel, found only across it
    e2 = e.copy()
    e2[15:] -= 1.0
    fast = novel_steps(e2[:, None], seen, [[-0.3, 0.3]], 0.01, span=3, across=True)
    assert fast[9:20].any() and not fast[:8].any() and not fast[21:].any()
    assert not novel_steps(e2[:, None], seen, [[-0.3, 0.3]], 0.01, span=3).any()


def test_change_ranges_are_change_range_per_span():
    from sporadic.imitation.novelty import change_range, change_ranges

    rng = np.random.default_rng(3)
    e = np.cumsum(rng.normal(size=(40, 2)), axis=0)
    lengths = [15, 25]
    cs = change_ranges(e, lengths, max_span=30)
    assert cs.shape == (24, 2, 2)  # no execution holds a whole span of 25 steps
    for s in (1, 7, 24):
        np.testing.assert_array_equal(cs[s - 1], change_range(e, lengths, span=s))


def test_novel_steps_across_use_the_own_range_of_that_length():
    from sporadic.imitation.novelty import novel_steps

    # own skills: at most 0.3 over 3 steps, but never more than 0.6 over 11 (they do not
    # keep their fastest rate): a fall of 1.0 across an 11-step unseen stretch is beyond the
    # linear bound's 1.1 only with the range of that length
    e = 5.0 - 0.05 * np.arange(30.0)
    e[15:] -= 0.5
    seen = np.ones(30, bool)
    seen[10:20] = False
    by_span = np.array([[[-0.055 * s, 0.1]] for s in range(1, 12)])
    by_span[2] = [[-0.3, 0.3]]
    by_span[10] = [[-0.6, 0.6]]
    lin = novel_steps(e[:, None], seen, [[-0.3, 0.3]], 0.01, span=3, across=True)
    assert not lin.any()
    own = novel_steps(e[:, None], seen, [[-0.3, 0.3]], 0.01, span=3, across=True,
                      by_span=by_span)
    assert own[9:20].any() and not own[:8].any() and not own[21:].any()
    # spans longer than the recorded ones fall back to the longest one's rate
    short = by_span[:5]
    far = novel_steps(e[:, None], seen, [[-0.3, 0.3]], 0.01, span=3, across=True,
                      by_span=short)
    assert far[9:20].any() == bool(-1.0 < -0.275 * 11 / 5 - 0.04)
    # seen spans are unchanged by by_span
    full = np.ones(30, bool)
    np.testing.assert_array_equal(
        novel_steps(e[:, None], full, [[-0.3, 0.3]], 0.01, span=3, across=True, by_span=by_span),
        novel_steps(e[:, None], full, [[-0.3, 0.3]], 0.01, span=3))


def test_a_short_explained_run_between_a_low_piece_and_an_unseen_stretch_joins_them():
    from sporadic.imitation.segments import reach_over_unknown

    #        low low ok ok unseen x4 ok ...
    low = np.zeros(12, bool)
    low[1:3] = True
    unknown = np.zeros(12, bool)
    unknown[5:9] = True
    joined = reach_over_unknown(low, unknown, None, join=2)
    assert joined.tolist() == [False] + [True] * 8 + [False] * 3
    # without the join (or with a longer explained run) the unseen stretch stays apart
    assert reach_over_unknown(low, unknown, None, join=0).tolist() == low.tolist()
    assert reach_over_unknown(low, unknown, None, join=1).tolist() == low.tolist()
    # two explained runs next to an unseen stretch but no low step: no link
    assert not reach_over_unknown(np.zeros(12, bool), unknown, None, join=2).any()
    # explained_segments joins runs shorter than min_explained
    v = np.full((12, 1), 0.9)
    v[low] = 0.1
    v[unknown] = 0.5
    ev = np.zeros(12, bool)
    ev[6] = True
    _, gaps = explained_segments(v, 0.5, min_gap=5, min_explained=3, evidence=ev,
                                 unknown=unknown, reach=1)
    assert gaps == ((1, 9),)
    _, gaps = explained_segments(v, 0.5, min_gap=5, min_explained=1, evidence=ev,
                                 unknown=unknown, reach=1)
    assert gaps == ()


def test_explained_segments_smoothing_rules():
    v = np.array([0.9, 0.9, 0.1, 0.9, 0.1, 0.1, 0.1, 0.9, 0.1, 0.1, 0.9, 0.9, 0.9])[:, None]
    # raw rule: every low step is a gap
    _, gaps = explained_segments(v, 0.5, min_gap=1, min_explained=1)
    assert gaps == ((2, 3), (4, 7), (8, 10))
    # one lucky step (7) inside a gap is swallowed, one noisy step (2) is ignored
    segs, gaps = explained_segments(v, 0.5, min_gap=2, min_explained=2)
    assert gaps == ((4, 10),)
    assert segs == ((0, 4), (10, 13))


def _brute_force_evidence_gaps(v, theta, min_gap, min_explained, evidence, reach):
    """The smoothing rules step by step on a plain list, then the evidence rule."""
    low = [bool(x < theta) for x in v.max(axis=1)]
    n = len(low)

    def runs(flag):
        out, t = [], 0
        while t < n:
            if low[t] == flag:
                u = t
                while t < n and low[t] == flag:
                    t += 1
                out.append((u, t))
            else:
                t += 1
        return out

    for a, b in runs(True):
        if b - a < min_gap:
            low[a:b] = [False] * (b - a)
    if any(low):
        for a, b in runs(False):
            if b - a < min_explained and a > 0 and b < n:
                low[a:b] = [True] * (b - a)
    for a, b in runs(True):
        if not any(evidence[k] for k in range(max(0, a - reach), min(n, b + reach))):
            low[a:b] = [False] * (b - a)
    return tuple(runs(True))


@settings(max_examples=200, deadline=None)
@given(st.data())
def test_explained_segments_with_evidence_equals_brute_force(data):
    n = data.draw(st.integers(1, 25))
    v = np.array(data.draw(st.lists(st.sampled_from([0.1, 0.9]), min_size=n, max_size=n)))[:, None]
    ev = np.array(data.draw(st.lists(st.booleans(), min_size=n, max_size=n)), dtype=bool)
    min_gap, min_explained = data.draw(st.integers(1, 4)), data.draw(st.integers(1, 3))
    reach = data.draw(st.integers(0, 3))
    segs, gaps = explained_segments(v, 0.5, min_gap=min_gap, min_explained=min_explained,
                                    evidence=ev, reach=reach)
    assert gaps == _brute_force_evidence_gaps(v, 0.5, min_gap, min_explained, ev, reach)
    # the segments are what lies between the gaps
    assert len(segs) == len(gaps) + 1


def test_a_run_of_low_votes_without_evidence_is_explained_and_decoded():
    v = np.full((12, 2), 0.05)
    v[:4, 0] = 0.9
    v[8:, 1] = 0.9
    none = np.zeros(12, dtype=bool)
    segs, gaps = explained_segments(v, 0.5, min_gap=2, min_explained=1, evidence=none)
    assert gaps == () and segs == ((0, 12),)
    near = none.copy()
    near[9] = True  # one step after the run [4, 8): within reach 2, not within reach 1
    assert explained_segments(v, 0.5, min_gap=2, evidence=near, reach=1)[1] == ()
    assert explained_segments(v, 0.5, min_gap=2, evidence=near, reach=2)[1] == ((4, 8),)
    T = 13
    log_e = np.log(np.full((T, 2), 0.5))
    kw = dict(log_emission=log_e, step_votes=v, applicability=np.ones((2, 2)),
              transitions=[sp.csr_array(np.array([[0.5, 0.5], [0.5, 0.5]]))] * 2,
              mean_duration=np.full((2, 2), 4.0), log_prior=np.log([0.5, 0.5]),
              skill_names=["a", "b"])
    plain = recognize(RecognitionModel(**kw), min_gap=2, min_explained=1)
    assert [(g.t_start, g.t_end) for g in plain.missing_links] == [(4, 8)]
    model = RecognitionModel(**kw, novelty=none)
    rec = recognize(model, min_gap=2, min_explained=1)
    assert rec.missing_links == ()
    _check_tiling(rec, model)
    # the online decoder (Alg. 1 as printed) ignores the evidence
    online = recognize(model, decoding="online")
    assert [(g.t_start, g.t_end) for g in online.missing_links] == [(4, 8)]
    rec = recognize(RecognitionModel(**kw, novelty=near), min_gap=2, evidence_reach=2)
    assert [(g.t_start, g.t_end) for g in rec.missing_links] == [(4, 8)]
    # ... unless asked to apply the same condition: no evidence, no link
    online = recognize(model, decoding="online", online_evidence=True)
    assert online.missing_links == ()
    _check_tiling(online, model)
    with_near = RecognitionModel(**kw, novelty=near)
    for reach, links in ((1, []), (2, [(4, 8)])):
        online = recognize(with_near, decoding="online", online_evidence=True,
                           evidence_reach=reach)
        assert [(g.t_start, g.t_end) for g in online.missing_links] == links


def test_evidence_arguments_are_checked():
    v = np.full((5, 1), 0.1)
    with pytest.raises(ValueError, match="evidence"):
        explained_segments(v, 0.5, evidence=np.zeros(4, dtype=bool))
    with pytest.raises(ValueError, match="evidence"):
        explained_segments(v, 0.5, evidence=np.zeros(5))
    with pytest.raises(ValueError, match="reach"):
        explained_segments(v, 0.5, evidence=np.zeros(5, dtype=bool), reach=-1)
    kw = dict(log_emission=np.zeros((6, 1)), step_votes=v, applicability=np.ones((1, 1)),
              transitions=[sp.csr_array(np.ones((1, 1)))], mean_duration=np.full((1, 1), 2.0),
              log_prior=np.zeros(1), skill_names=["a"])
    with pytest.raises(ValueError, match="novelty"):
        RecognitionModel(**kw, novelty=np.zeros(6, dtype=bool))
    with pytest.raises(TypeError, match="evidence_reach"):
        recognize(RecognitionModel(**kw), evidence_reach=1.5)


def test_explained_segments_all_unexplained_gives_single_observation_segments():
    segs, gaps = explained_segments(np.zeros((5, 2)), 0.5)
    assert gaps == ((0, 5),) and segs == ((0, 0), (5, 5))


def test_worth_imitating_checks_e1_below_et():
    assert worth_imitating([0.1, 0.0, 0.2]) is True
    assert worth_imitating(np.array([0.3, 0.9, 0.3])) is False
    with pytest.raises(ValueError, match="wellbeing"):
        worth_imitating([0.5])
    with pytest.raises(ValueError, match="wellbeing"):
        worth_imitating([0.5, np.nan])


def test_recognition_reports_not_worth_imitating(helpers):
    model, _, _ = helpers.three_phase_model(0)
    falling = RecognitionModel(**_kwargs(model, wellbeing=np.linspace(0.9, 0.2, model.n_steps)))
    assert recognize(falling).worth_imitating is False
    assert recognize(RecognitionModel(**_kwargs(model))).worth_imitating is None


# --------------------------------------------------------------------------- bad input


def _good(helpers):
    return helpers.random_model(0, 6, 3, 2)


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (
            lambda m: {"log_emission": m.log_emission[:1], "step_votes": m.step_votes[:0]},
            "at least 2",
        ),
        (
            lambda m: {"log_emission": np.where(np.eye(6, 3) > 0, np.nan, m.log_emission)},
            "log_emission.*NaN",
        ),
        (lambda m: {"step_votes": np.full_like(m.step_votes, np.nan)}, "step_votes.*NaN"),
        (lambda m: {"step_votes": m.step_votes[:-1]}, "step_votes"),
        (lambda m: {"step_votes": m.step_votes + 1.0}, "step_votes.*\\[0, 1\\]"),
        (lambda m: {"applicability": m.applicability[:2]}, "applicability.*\\(3, 2\\)"),
        (lambda m: {"applicability": -m.applicability}, "applicability"),
        (lambda m: {"mean_duration": m.mean_duration[:2]}, "mean_duration"),
        (lambda m: {"mean_duration": np.full((3, 2), 0.5)}, "mean_duration.*>= 1"),
        (lambda m: {"log_prior": m.log_prior[:2]}, "log_prior"),
        (lambda m: {"log_prior": m.log_prior - 1.0}, "log_prior.*sum to 1"),
        (lambda m: {"transitions": m.transitions[:1]}, "transitions.*B = 2"),
        (
            lambda m: {"transitions": [sp.csr_array(np.ones((2, 2)) / 2)] * 2},
            "transitions\\[0\\].*\\(3, 3\\)",
        ),
        (
            lambda m: {"transitions": [sp.csr_array(np.full((3, 3), 0.5))] * 2},
            "transitions\\[0\\].*row 0",
        ),
        (lambda m: {"skill_names": ["a"]}, "skill_names"),
        (lambda m: {"skill_names": ["a", "a"]}, "skill_names.*distinct"),
        (lambda m: {"theta": 1.5}, "theta"),
        (lambda m: {"theta": -0.1}, "theta"),
        (lambda m: {"wellbeing": np.zeros(3)}, "wellbeing"),
    ],
)
def test_bad_model_raises_naming_the_field(helpers, change, match):
    model = _good(helpers)
    with pytest.raises(ValueError, match=match):
        RecognitionModel(**_kwargs(model, **change(model)))


def test_bad_recognize_arguments(helpers):
    model = _good(helpers)
    with pytest.raises(ValueError, match="decoding='forward' is not one of"):
        recognize(model, decoding="forward")
    with pytest.raises(TypeError, match="decoding"):
        recognize(model, decoding=1)
    with pytest.raises(ValueError, match="theta"):
        recognize(model, theta=2.0)
    with pytest.raises(ValueError, match="min_gap"):
        recognize(model, min_gap=0)
    with pytest.raises(TypeError, match="RecognitionModel"):
        recognize({"log_emission": model.log_emission})
    with pytest.raises(TypeError, match="skill_names"):
        RecognitionModel(**_kwargs(model, skill_names="ab"))


def test_model_arrays_are_read_only_copies(helpers):
    model = _good(helpers)
    votes = np.array(model.step_votes)
    copy = RecognitionModel(**_kwargs(model, step_votes=votes))
    votes[:] = 0.0
    assert copy.step_votes.max() > 0.0
    with pytest.raises(ValueError):
        copy.step_votes[0, 0] = 1.0
    rec = recognize(copy)
    with pytest.raises(ValueError):
        rec.labels[0] = 5


def test_recognition_is_deterministic(helpers):
    model = helpers.random_model(7, 30, 4, 3)
    for decoding in DECODER_ALGORITHMS:
        a, b = recognize(model, decoding=decoding), recognize(model, decoding=decoding)
        np.testing.assert_array_equal(a.labels, b.labels)
        np.testing.assert_array_equal(a.regions, b.regions)
        assert a.transitions == b.transitions and a.missing_links == b.missing_links


@pytest.mark.parametrize("kernel", ["numba", "numpy"])
def test_the_skill_before_a_missing_link_is_the_one_whose_runs_end_there(kernel):
    # both skills explain the first 20 steps (votes near 1, skill 1 a little higher), then
    # a link; skill 0's runs end in region 0 (where the episode is), skill 1's in region 1
    T = 40
    votes = np.full((T - 1, 2), 0.05)
    votes[:20, 0], votes[:20, 1] = 0.95, 0.99
    votes[30:, 0] = 0.95
    log_e = np.log(np.tile([0.9, 0.1], (T, 1)))
    t0 = sp.csr_array(np.array([[1.0, 0.0], [0.0, 1.0]]))
    t1 = sp.csr_array(np.array([[0.02, 0.98], [0.0, 1.0]]))
    model = RecognitionModel(
        log_emission=log_e, step_votes=votes, applicability=np.ones((2, 2)),
        transitions=[t0, t1], mean_duration=np.full((2, 2), 30.0),
        log_prior=np.log([0.5, 0.5]), skill_names=["approach ball", "approach goal"])
    ended = recognize(model, min_gap=5, kernel=kernel)
    assert [(g.t_start, g.t_end) for g in ended.missing_links] == [(20, 30)]
    assert set(ended.labels[:20].tolist()) == {0}
    # without the rule the run may go on, and the higher votes win
    going_on = recognize(model, min_gap=5, kernel=kernel, run_ends=False)
    assert set(going_on.labels[:20].tolist()) == {1}
