import numpy as np
import pytest

from sporadic.imitation import recognize, recognize_argmax, recognize_greedy, viterbi


def test_argmax_baseline_labels_each_step_by_its_best_vote(helpers):
    model = helpers.random_model(3, 25, 4, 3, theta=0.4)
    rec = recognize_argmax(model)
    regions = np.argmax(model.log_prior + model.log_emission, axis=1)
    np.testing.assert_array_equal(rec.regions, regions)
    full = model.step_votes * model.applicability[regions[:-1]]
    expected = np.where(model.step_votes.max(axis=1) < 0.4, -1, np.argmax(full, axis=1))
    np.testing.assert_array_equal(rec.labels[:-1], expected)
    assert rec.decoding == "argmax" and rec.log_likelihood is None
    gaps = [(g.t_start, g.t_end) for g in rec.missing_links]
    low = np.flatnonzero(expected == -1)
    assert sum(b - a for a, b in gaps) == low.size  # raw rule: every low step, no smoothing


def test_greedy_baseline_is_plain_viterbi_on_the_greedy_skills_transitions(helpers):
    model = helpers.random_model(5, 30, 5, 3, theta=0.5, zero_rows=0.0, unit_duration=0.0)
    greedy = np.array([0, 2, 1, 1, 0])
    rec = recognize_greedy(model, greedy)
    a = np.zeros((5, 5))
    for s in range(5):
        a[s] = model.observation_transition(int(greedy[s])).toarray()[s]
    with np.errstate(divide="ignore"):
        path, logprob = viterbi(model.log_prior, np.log(a), model.log_emission)
    np.testing.assert_array_equal(rec.regions, path)
    np.testing.assert_array_equal(rec.labels[:-1], greedy[path[:-1]])
    assert rec.log_likelihood == pytest.approx(logprob)
    assert rec.missing_links == () and rec.decoding == "greedy"


@pytest.mark.parametrize("seed", range(3))
def test_recognize_beats_both_baselines_on_the_three_phase_episode(seed, helpers):
    model, truth_label, _ = helpers.three_phase_model(seed)
    greedy = np.zeros(model.n_regions, dtype=np.int64)  # the imitator's strategy: approach ball
    scores = {}
    for name, rec in [
        ("viterbi", recognize(model)),
        ("argmax", recognize_argmax(model)),
        ("greedy", recognize_greedy(model, greedy)),
    ]:
        scores[name] = np.mean(rec.labels[:-1] == truth_label[:-1])
    assert scores["viterbi"] >= scores["argmax"] >= scores["greedy"]
    assert scores["greedy"] < 0.5  # labels skill 0 throughout: can't see G nor the gap


def test_greedy_baseline_rejects_bad_policy(helpers):
    model = helpers.random_model(0, 5, 3, 2)
    with pytest.raises(ValueError, match="greedy"):
        recognize_greedy(model, np.array([0, 1]))
    with pytest.raises(ValueError, match="greedy"):
        recognize_greedy(model, np.array([0, 1, 2]))
    with pytest.raises(ValueError, match="greedy"):
        recognize_greedy(model, np.array([0.0, 1.0, 1.0]))
    with pytest.raises(TypeError, match="RecognitionModel"):
        recognize_argmax(None)
