import importlib
import itertools
import warnings

import numpy as np
import pytest
import scipy.sparse as sp
from hmmlearn import _hmmc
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


# ------------------------------------------------------------------ the two kernels agree

V = importlib.import_module("sporadic.imitation.viterbi")


def _tie_heavy_hmm(rng, n_states, n_obs):
    """Log-probabilities from few distinct values: exact ties between paths and predecessors,
    impossible transitions, states nobody can enter."""
    trans = rng.choice([0.0, 0.25, 0.5], size=(n_states, n_states))
    trans[np.arange(n_states), rng.integers(n_states, size=n_states)] += 0.25
    if n_states > 2:
        trans[:, -1] = 0.0  # the last state has no in-edges
    with np.errstate(divide="ignore"):
        log_trans = np.log(trans / trans.sum(axis=1, keepdims=True))
        log_e = np.log(rng.choice([0.0, 0.5, 1.0], size=(n_obs, n_states), p=[0.1, 0.6, 0.3]))
    return np.log(np.full(n_states, 1.0 / n_states)), log_trans, log_e


@pytest.mark.parametrize("seed", range(25))
def test_stored_and_back_pointer_kernels_agree_bit_for_bit(seed, monkeypatch):
    rng = np.random.default_rng(seed)
    n_states, n_obs = int(rng.integers(1, 25)), int(rng.integers(1, 120))
    if seed % 2:
        log_start, log_trans, log_e = _tie_heavy_hmm(rng, n_states, n_obs)
    else:
        start, trans, _ = _random_hmm(rng, n_states, 3, sparsity=float(rng.uniform(0, 0.9)))
        log_start = np.log(start)
        with np.errstate(divide="ignore"):
            log_trans = np.log(trans)
        log_e = rng.normal(size=(n_obs, n_states))
    stored = viterbi(log_start, log_trans, log_e)
    monkeypatch.setattr(V, "_STORED_BYTES", 0)  # every episode on back-pointers
    pointers = viterbi(log_start, log_trans, log_e)
    np.testing.assert_array_equal(stored[0], pointers[0])
    assert stored[1] == pointers[1] or (np.isneginf(stored[1]) and np.isneginf(pointers[1]))


def test_the_tie_heavy_models_do_contain_ties():
    # otherwise the bit-for-bit test above would prove little about the tie-breaking rule
    ties = 0
    for seed in range(1, 25, 2):
        rng = np.random.default_rng(seed)
        n_states, n_obs = int(rng.integers(1, 25)), int(rng.integers(1, 120))
        log_start, log_trans, log_e = _tie_heavy_hmm(rng, n_states, n_obs)
        v = log_start + log_e[0]
        for t in range(1, n_obs):
            cand = v[:, None] + log_trans
            best = cand.max(axis=0)
            ties += int(((cand == best) & np.isfinite(best)).sum(axis=0).clip(1).sum() - n_states)
            v = best + log_e[t]
    assert ties >= 100


@pytest.mark.parametrize("seed", range(4))
def test_stored_kernel_path_is_optimal_and_matches_hmmlearn_on_a_sparse_model(seed):
    # the benchmark's kind of model: ~10 successors per state, long episode
    rng = np.random.default_rng(seed)
    n_states, n_obs = 60, 2000
    rows = np.repeat(np.arange(n_states), 10)
    cols = np.concatenate([rng.choice(n_states, 10, replace=False) for _ in range(n_states)])
    trans = sp.csr_array((rng.random(rows.size) + 0.05, (rows, cols)), shape=(n_states,) * 2)
    trans = sp.csr_array(sp.diags_array(1.0 / trans.sum(axis=1)) @ trans)
    dense = trans.toarray()
    start = np.full(n_states, 1.0 / n_states)
    log_e = rng.normal(-2.0, 1.0, size=(n_obs, n_states))
    coo = sp.coo_array(trans)
    log_sparse = sp.csr_array((np.log(coo.data), (coo.row, coo.col)), shape=trans.shape)
    path, logprob = viterbi(np.log(start), log_sparse, log_e)
    # hmmlearn's compiled kernel takes probabilities and log-likelihoods
    ref_logprob, ref_path = _hmmc.viterbi(start, dense, log_e)
    assert logprob == pytest.approx(ref_logprob, rel=1e-12)
    np.testing.assert_array_equal(path, ref_path)
    with np.errstate(divide="ignore"):
        score = _path_score(np.log(start), np.log(dense), log_e, path)
    assert score == pytest.approx(logprob, rel=1e-12)
