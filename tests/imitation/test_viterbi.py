import itertools
import warnings

import numpy as np
import pytest
import scipy.sparse as sp
from hmmlearn.hmm import CategoricalHMM, GaussianHMM
from scipy.stats import norm

from sporadic.imitation import viterbi


def _random_hmm(rng, n_states, n_symbols, sparsity=0.0):
    start = rng.random(n_states) + 0.05
    trans = rng.random((n_states, n_states)) * (rng.random((n_states, n_states)) >= sparsity)
    trans[np.arange(n_states), rng.integers(n_states, size=n_states)] += 0.1
    emit = rng.random((n_states, n_symbols)) + 0.05
    return (
        start / start.sum(),
        trans / trans.sum(axis=1, keepdims=True),
        emit / emit.sum(axis=1, keepdims=True),
    )


def _brute_force(log_start, log_trans, log_e):
    n_obs, n_states = log_e.shape
    best, best_path = -np.inf, None
    for path in itertools.product(range(n_states), repeat=n_obs):
        score = log_start[path[0]] + sum(log_e[t, s] for t, s in enumerate(path))
        score += sum(log_trans[a, b] for a, b in itertools.pairwise(path))
        if score > best:
            best, best_path = score, path
    return np.array(best_path), best


def _path_score(log_start, log_trans, log_e, path):
    steps = np.arange(len(path))
    return log_start[path[0]] + log_e[steps, path].sum() + log_trans[path[:-1], path[1:]].sum()


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("n_states", [2, 5, 12])
def test_viterbi_matches_hmmlearn_categorical(seed, n_states):
    rng = np.random.default_rng(seed)
    start, trans, emit = _random_hmm(rng, n_states, 4)
    hmm = CategoricalHMM(n_components=n_states, n_features=4, init_params="", params="")
    hmm.startprob_, hmm.transmat_, hmm.emissionprob_ = start, trans, emit
    obs, _ = hmm.sample(200, random_state=seed)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ref_logprob, ref_path = hmm.decode(obs, algorithm="viterbi")
    log_e = np.log(emit[:, obs[:, 0]].T)
    path, logprob = viterbi(np.log(start), np.log(trans), log_e)
    assert logprob == pytest.approx(ref_logprob, rel=1e-12)
    # four symbols make exact ties common (reordered stretches with equal products); where
    # the paths differ, both must be optimal
    if not np.array_equal(path, ref_path):
        ours = _path_score(np.log(start), np.log(trans), log_e, path)
        theirs = _path_score(np.log(start), np.log(trans), log_e, ref_path)
        assert ours == pytest.approx(theirs, rel=1e-13)
        assert ours == pytest.approx(ref_logprob, rel=1e-12)


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("n_states", [2, 5, 12])
def test_viterbi_same_path_as_hmmlearn_gaussian(seed, n_states):
    rng = np.random.default_rng(100 + seed)
    start, trans, _ = _random_hmm(rng, n_states, 1)
    hmm = GaussianHMM(n_components=n_states, covariance_type="diag", init_params="", params="")
    hmm.startprob_, hmm.transmat_ = start, trans
    hmm.means_ = rng.normal(0.0, 2.0, size=(n_states, 2))
    hmm.covars_ = rng.uniform(0.5, 2.0, size=(n_states, 2))
    obs, _ = hmm.sample(300, random_state=seed)
    ref_logprob, ref_path = hmm.decode(obs, algorithm="viterbi")
    sd = np.sqrt(hmm.covars_[:, np.arange(2), np.arange(2)])
    log_e = norm.logpdf(obs[:, None, :], hmm.means_[None], sd[None]).sum(axis=2)
    path, logprob = viterbi(np.log(start), np.log(trans), log_e)
    np.testing.assert_array_equal(path, ref_path)
    assert logprob == pytest.approx(ref_logprob, rel=1e-10)


def test_viterbi_sparse_equals_dense_and_hmmlearn_with_impossible_transitions():
    rng = np.random.default_rng(3)
    start, trans, emit = _random_hmm(rng, 30, 6, sparsity=0.8)
    hmm = CategoricalHMM(n_components=30, n_features=6, init_params="", params="")
    hmm.startprob_, hmm.transmat_, hmm.emissionprob_ = start, trans, emit
    obs, _ = hmm.sample(300, random_state=0)
    ref_logprob, ref_path = hmm.decode(obs, algorithm="viterbi")
    log_e = np.log(emit[:, obs[:, 0]].T)
    with np.errstate(divide="ignore"):
        dense = np.log(trans)
    coo = sp.coo_array(trans)
    log_sparse = sp.csr_array((np.log(coo.data), (coo.row, coo.col)), shape=trans.shape)
    paths = []
    for lt in (dense, log_sparse):
        path, logprob = viterbi(np.log(start), lt, log_e)
        assert logprob == pytest.approx(ref_logprob, rel=1e-12)
        paths.append(path)
    np.testing.assert_array_equal(paths[0], paths[1])
    assert _path_score(np.log(start), dense, log_e, paths[0]) == pytest.approx(ref_logprob)


def test_viterbi_textbook_healthy_fever():
    # Wikipedia "Viterbi algorithm": normal, cold, dizzy -> Healthy, Healthy, Fever, p = 0.01512
    start = np.log([0.6, 0.4])
    trans = np.log([[0.7, 0.3], [0.4, 0.6]])
    emit = np.array([[0.5, 0.4, 0.1], [0.1, 0.3, 0.6]])
    path, logprob = viterbi(start, trans, np.log(emit[:, [0, 1, 2]].T))
    assert path.tolist() == [0, 0, 1]
    assert np.exp(logprob) == pytest.approx(0.01512)


@pytest.mark.parametrize("seed", range(20))
def test_viterbi_equals_brute_force_on_tiny_models(seed):
    rng = np.random.default_rng(seed)
    n_states, n_obs = int(rng.integers(1, 4)), int(rng.integers(1, 6))
    log_start = np.log(rng.dirichlet(np.ones(n_states)))
    trans = rng.random((n_states, n_states)) * (rng.random((n_states, n_states)) < 0.7)
    trans[:, 0] += 1e-3  # keep one path possible
    with np.errstate(divide="ignore"):
        log_trans = np.log(trans / trans.sum(axis=1, keepdims=True))
    log_e = rng.normal(size=(n_obs, n_states))
    ref_path, ref = _brute_force(log_start, log_trans, log_e)
    path, logprob = viterbi(log_start, log_trans, log_e)
    assert logprob == pytest.approx(ref, rel=1e-12, abs=1e-12)
    np.testing.assert_array_equal(path, ref_path)


def test_viterbi_impossible_episode_returns_minus_inf():
    log_trans = np.array([[-np.inf, 0.0], [-np.inf, 0.0]])  # always go to state 1
    log_e = np.array([[0.0, 0.0], [0.0, -np.inf]])  # ... which cannot emit o_2
    _, logprob = viterbi(np.log([0.5, 0.5]), log_trans, log_e)
    assert logprob == -np.inf


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((np.zeros(0), np.zeros((0, 0)), np.zeros((1, 0))), "log_startprob"),
        ((np.log([0.5, 0.5]), np.zeros((3, 3)), np.zeros((2, 2))), "log_transmat"),
        ((np.log([0.5, 0.5]), np.zeros((2, 2)), np.zeros((2, 3))), "log_emission"),
        ((np.array([np.nan, 0.0]), np.zeros((2, 2)), np.zeros((2, 2))), "log_startprob"),
        ((np.log([0.5, 0.5]), np.full((2, 2), np.nan), np.zeros((2, 2))), "log_transmat"),
        ((np.log([0.5, 0.5]), sp.csr_array(np.ones((3, 3))), np.zeros((2, 2))), "log_transmat"),
        ((np.log([0.5, 0.5]), np.zeros((2, 2)), np.full((2, 2), np.inf)), "log_emission"),
    ],
)
def test_viterbi_bad_input_names_the_argument(args, match):
    with pytest.raises(ValueError, match=match):
        viterbi(*args)
