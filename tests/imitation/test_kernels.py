"""The optimised max-plus kernels and joint Viterbi against straightforward dense references.

The decoders' results must not depend on how the hot loop is written: the stored-score and the
back-pointer implementations of ``_joint_viterbi`` in numpy, the compiled one (numba, ``_jit``)
and a plain dense implementation of the same recursion (same floating-point operations in the
same order) must give the same path and the same score *bit for bit*, also on models full of
exact ties and dead ends.
"""

import importlib

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.special import logsumexp

from sporadic.imitation import VOTE_FLOOR, RecognitionModel, recognize
from sporadic.imitation._kernels import DegreeBlocks, MaxPlusOperator

# the module, not the function of the same name that sporadic.imitation re-exports
R = importlib.import_module("sporadic.imitation.recognize")
K = importlib.import_module("sporadic.imitation._kernels")


# --------------------------------------------------------------------------- MaxPlusOperator


def _random_operator(rng, n_dest, n_src, density):
    dense = np.where(
        rng.random((n_src, n_dest)) < density, rng.normal(size=(n_src, n_dest)), -np.inf
    )
    dense[rng.random((n_src, n_dest)) < 0.05] = -np.inf
    if rng.random() < 0.5:  # exact ties between edges
        dense = np.round(dense)
    src, dest = np.nonzero(np.isfinite(dense))
    return MaxPlusOperator(dest, src, dense[src, dest], n_dest, n_src), dense


@pytest.mark.parametrize("seed", range(30))
def test_operator_maxima_and_best_source_equal_the_padded_argmax_and_dense_max(seed):
    rng = np.random.default_rng(seed)
    n_dest, n_src = int(rng.integers(1, 30)), int(rng.integers(1, 40))
    op, dense = _random_operator(rng, n_dest, n_src, float(rng.uniform(0.0, 0.6)))
    x = rng.normal(size=n_src)
    x[rng.random(n_src) < 0.2] = -np.inf
    if rng.random() < 0.5:
        x = np.round(x)
    pos = np.empty(n_dest, dtype=np.intp)
    m_pad = np.empty(n_dest)
    op.argmax(x, pos, m_pad)
    m_flat = np.full(n_dest, np.nan)
    op.maxima(x, m_flat, np.empty(op.flat_src.size))
    # dense oracle: column max of x[:, None] + W, first maximum in source order
    cand = x[:, None] + dense
    np.testing.assert_array_equal(m_flat, cand.max(axis=0))
    np.testing.assert_array_equal(m_pad, m_flat)
    for d in range(n_dest):
        if np.isfinite(m_flat[d]):
            best = op.best_source(x, d)
            assert best == op.source(d, int(pos[d])) == int(np.argmax(cand[:, d]))


def test_operator_destination_without_in_edges_gets_minus_inf():
    op = MaxPlusOperator([0, 0], [1, 2], [0.5, -1.0], n_dest=3, n_src=3)
    out = np.empty(3)
    op.maxima(np.array([9.0, 1.0, 4.0]), out, np.empty(op.flat_src.size))
    np.testing.assert_array_equal(out, [3.0, -np.inf, -np.inf])
    assert op.best_source(np.array([9.0, 1.0, 4.0]), 0) == 2


def test_operator_flat_table_follows_the_padded_one():
    rng = np.random.default_rng(3)
    op, _ = _random_operator(rng, 12, 20, 0.3)
    other = rng.normal(size=op.nnz)
    padded = op.pad(other[np.argsort(op._edge_order)])
    flat = op.flat(padded)
    assert flat.shape == op.flat_w.shape
    x = rng.normal(size=20)
    a, b = np.empty(12), np.empty(12)
    op.maxima(x, a, np.empty(flat.size), w=flat)
    op.argmax(x, np.empty(12, dtype=np.intp), b, w=padded)
    np.testing.assert_array_equal(a, b)


# --------------------------------------------------------------------------- joint Viterbi


def _tie_model(seed, n_obs, n_regions, n_skills):
    """Few distinct values everywhere: exact ties between paths, predecessors and skills."""
    rng = np.random.default_rng(seed)
    trans = []
    for _ in range(n_skills):
        mask = rng.random((n_regions, n_regions)) < 0.5
        mask[np.arange(n_regions), rng.integers(n_regions, size=n_regions)] = True
        dense = mask / mask.sum(axis=1, keepdims=True)
        dense[rng.random(n_regions) < 0.2] = 0.0
        trans.append(sp.csr_array(dense))
    return RecognitionModel(
        log_emission=np.log(rng.choice([0.25, 0.5], size=(n_obs, n_regions))),
        step_votes=rng.choice([0.0, 0.5, 1.0], size=(n_obs - 1, n_skills)),
        applicability=rng.choice([0.0, 0.5, 1.0], size=(n_regions, n_skills)),
        transitions=trans,
        mean_duration=rng.choice([1.0, 2.0, 4.0], size=(n_regions, n_skills)),
        log_prior=np.full(n_regions, -np.log(n_regions)),
        skill_names=[f"skill{b}" for b in range(n_skills)],
        theta=0.0,
    )


def _reference_joint_viterbi(model, u, v, ties=None):
    """Dense, loop-per-step Viterbi over (skill, region) with the decoder's arithmetic order.

    Returns (score, regions, skills), or the index of the first step no transition can make
    when every path has probability 0 (the contract of ``_joint_viterbi``). ``ties`` (a
    list) receives the number of exact ties met: between predecessors and between keep
    running and leaving.
    """
    n_regions, n_skills = model.n_regions, model.n_skills
    lp = -float(np.log(n_skills))
    floor = float(np.log(VOTE_FLOOR))
    with np.errstate(divide="ignore"):
        log_votes = np.log(model.step_votes)
        log_app = np.log(model.applicability).T
    dur = model.mean_duration.T
    p = 1.0 - 1.0 / dur
    l1mp = -np.log(dur)
    diag = np.stack([t.diagonal() for t in model.transitions])
    with np.errstate(divide="ignore"):
        a_cont = np.log(p + (1.0 - p) * diag / n_skills)
        a_fin = np.log(p + (1.0 - p) * diag)
    # dense leave weights from source (b', s') (row b' * S + s') to destination s
    w_leave = np.full((n_skills * n_regions, n_regions), -np.inf)
    w_last = np.full((n_skills * n_regions, n_regions), -np.inf)
    for b, t in enumerate(model.transitions):
        coo = t.tocoo()
        keep = coo.data > 0
        rows, cols = coo.row[keep], coo.col[keep]
        base = np.log(coo.data[keep]) + l1mp[b, rows]
        w_leave[b * n_regions + rows, cols] = base + lp
        w_last[b * n_regions + rows, cols] = base

    def gain(k):
        g = np.maximum(log_votes[k][:, None] + log_app, floor)
        return g + model.log_emission[k][None, :]

    cols = np.arange(n_regions)
    delta = model.log_prior[None, :] + lp + gain(u)
    back = []
    dead = None
    for k in range(u + 1, v):
        cont = delta + a_cont
        cand = delta.reshape(-1)[:, None] + w_leave
        best = np.argmax(cand, axis=0)
        m = cand[best, cols]
        back.append((best, cont >= m[None, :]))
        if ties is not None:
            finite = np.isfinite(m)
            ties.append(int(((cand == m[None, :]).sum(axis=0) > 1)[finite].sum()))
            ties.append(int((cont == m[None, :])[:, finite].sum()))
        delta = np.maximum(cont, m[None, :]) + gain(k)
        if dead is None and delta.max() == -np.inf:
            dead = k - 1
    cand = delta.reshape(-1)[:, None] + w_last
    best = np.argmax(cand, axis=0)
    m = cand[best, cols]
    selfv = delta + a_fin
    sb = np.argmax(selfv, axis=0)
    sbest = selfv[sb, cols]
    final = np.maximum(m, sbest) + model.log_emission[v]
    s = int(np.argmax(final))
    score = float(final[s])
    if score == -np.inf:
        return v - 1 if dead is None else dead
    n = v - u
    regions, skills = [s], []
    if sbest[s] >= m[s]:
        b = int(sb[s])
    else:
        b, s = divmod(int(best[s]), n_regions)
    for i in range(n - 1, -1, -1):
        regions.append(s)
        skills.append(b)
        if i > 0:
            src, stay = back[i - 1]
            if not stay[b, s]:
                b, s = divmod(int(src[s]), n_regions)
    return score, np.array(regions[::-1]), np.array(skills[::-1])


def _all_kernels(monkeypatch, model, u, v):
    """Stored scores, back-pointers on one padded table, back-pointers on degree blocks, and
    the compiled loop."""
    out = [K._joint_viterbi(K._Prepared(model), u, v, check_dead=False)]
    out.append(K._joint_viterbi(K._Prepared(model, "numba"), u, v, check_dead=False))
    for call_cost in (DegreeBlocks.CALL_COST, 0.0):  # 0: as many blocks as the model allows
        with monkeypatch.context() as mp:
            mp.setattr(K, "_STORED_BYTES", 0)
            mp.setattr(DegreeBlocks, "CALL_COST", call_cost)
            out.append(K._joint_viterbi(K._Prepared(model), u, v, check_dead=False))
    return out


@pytest.fixture
def model_factory(helpers):
    def make(seed):
        rng = np.random.default_rng(seed)
        n_regions, n_skills = int(rng.integers(1, 9)), int(rng.integers(1, 4))
        n_obs = int(rng.integers(2, 40))
        return [
            helpers.random_model(seed, n_obs, n_regions, n_skills, theta=0.0, density=0.3),
            _tie_model(seed, n_obs, n_regions, n_skills),
            helpers.random_model(
                seed, n_obs, n_regions, n_skills, theta=0.0, zero_rows=0.7, unit_duration=0.9
            ),
        ]

    return make


@pytest.mark.parametrize("seed", range(40))
def test_every_joint_viterbi_kernel_equals_the_dense_reference_bit_for_bit(
    seed, model_factory, monkeypatch
):
    for model in model_factory(seed):
        u, v = 0, model.n_steps - 1
        ref = _reference_joint_viterbi(model, u, v)
        for got in _all_kernels(monkeypatch, model, u, v):
            if isinstance(ref, int):
                assert got == ref
                continue
            assert isinstance(got, K._SegmentPath)
            assert got.score == ref[0]  # exact, not approx
            np.testing.assert_array_equal(got.regions, ref[1])
            np.testing.assert_array_equal(got.skills, ref[2])


@pytest.mark.parametrize("seed", range(40))
def test_compiled_kernel_finds_the_first_dead_step_like_the_numpy_kernels(seed, model_factory):
    for model in model_factory(seed):
        u, v = 0, model.n_steps - 1
        numpy = K._joint_viterbi(K._Prepared(model), u, v, check_dead=True)
        fused = K._joint_viterbi(K._Prepared(model, "numba"), u, v, check_dead=True)
        if isinstance(numpy, int):
            assert fused == numpy
        else:
            assert fused.score == numpy.score
            np.testing.assert_array_equal(fused.regions, numpy.regions)
            np.testing.assert_array_equal(fused.skills, numpy.skills)


def test_the_models_do_contain_ties_and_dead_ends(model_factory):
    # otherwise the bit-for-bit test above would prove little about the tie-breaking rules
    dead, ties = 0, []
    for seed in range(40):
        _, tied, sparse = model_factory(seed)
        dead += isinstance(_reference_joint_viterbi(sparse, 0, sparse.n_steps - 1), int)
        _reference_joint_viterbi(tied, 0, tied.n_steps - 1, ties=ties)
    assert dead >= 5
    assert sum(ties) >= 100


@pytest.mark.parametrize("seed", range(6))
def test_stored_and_pointer_paths_give_identical_recognitions(seed, helpers, monkeypatch):
    rng = np.random.default_rng(100 + seed)
    n_regions, n_skills = int(rng.integers(5, 40)), int(rng.integers(1, 6))
    model = helpers.random_model(
        seed, 400, n_regions, n_skills, theta=0.3, density=0.15, zero_rows=0.1, unit_duration=0.1
    )
    stored = recognize(model, kernel="numpy")
    with monkeypatch.context() as mp:
        mp.setattr(K, "_STORED_BYTES", 0)
        pointers = recognize(model, kernel="numpy")
    fused = recognize(model, kernel="numba")
    for other in (pointers, fused):
        assert stored.transitions == other.transitions
        assert stored.missing_links == other.missing_links
        np.testing.assert_array_equal(stored.labels, other.labels)
        np.testing.assert_array_equal(stored.regions, other.regions)
        assert stored.log_likelihood == other.log_likelihood


def test_long_segment_uses_back_pointers_and_agrees(helpers, monkeypatch):
    # a segment over the memory budget takes the back-pointer path; the budget is only a
    # switch between two exact implementations
    model = helpers.random_model(7, 300, 6, 2, theta=0.0, zero_rows=0.0, unit_duration=0.0)
    prep = K._Prepared(model)
    calls = []
    real = K._joint_viterbi_pointers
    monkeypatch.setattr(K, "_STORED_BYTES", 1000)
    monkeypatch.setattr(K, "_joint_viterbi_pointers", lambda *a: calls.append(a[1:3]) or real(*a))
    got = K._joint_viterbi(prep, 0, 299, check_dead=False)
    assert calls == [(0, 299)]
    ref = _reference_joint_viterbi(model, 0, 299)
    assert got.score == ref[0]
    np.testing.assert_array_equal(got.regions, ref[1])


def test_degree_blocks_cover_every_destination_once_with_its_edges():
    rng = np.random.default_rng(5)
    op, _ = _random_operator(rng, 200, 300, 0.1)
    blocks = DegreeBlocks(op)
    assert blocks.n_blocks > 1  # in-degrees spread: worth cutting
    np.testing.assert_array_equal(np.sort(blocks.order), np.arange(200))
    np.testing.assert_array_equal(blocks.order[blocks.inverse], np.arange(200))
    x = rng.normal(size=300)
    m, pos = np.empty(200), np.empty(200, dtype=np.intp)
    op.argmax(x, pos, m)
    for lo, hi, src, w, _, _, _ in blocks.blocks:
        rows = blocks.order[lo:hi]
        g = x[src] + w
        np.testing.assert_array_equal(g.max(axis=1), m[rows])
        np.testing.assert_array_equal(g.argmax(axis=1), pos[rows])
    small, _ = _random_operator(rng, 5, 8, 0.5)
    assert DegreeBlocks(small).n_blocks == 1  # call overhead beats padding at small sizes


def test_gains_equal_the_formula():
    rng = np.random.default_rng(0)
    n_obs, n_regions, n_skills = 50, 7, 3
    votes = rng.random((n_obs - 1, n_skills))
    votes[rng.random(votes.shape) < 0.2] = 0.0
    app = rng.random((n_regions, n_skills))
    app[0] = 0.0
    prior = np.log(np.full(n_regions, 1.0 / n_regions))
    model = RecognitionModel(
        log_emission=rng.normal(size=(n_obs, n_regions)),
        step_votes=votes,
        applicability=app,
        transitions=[sp.csr_array(np.full((n_regions, n_regions), 1.0 / n_regions))] * n_skills,
        mean_duration=np.full((n_regions, n_skills), 3.0),
        log_prior=prior - logsumexp(prior),
        skill_names=["a", "b", "c"],
    )
    prep = K._Prepared(model)
    with np.errstate(divide="ignore"):
        expect = (
            np.log(np.maximum(votes[:, :, None] * app.T[None], VOTE_FLOOR))
            + model.log_emission[:-1, None, :]
        )
    out = np.empty((n_obs - 1, n_skills, n_regions))
    prep.gains(0, n_obs - 1, out=out)
    np.testing.assert_allclose(out, expect, rtol=1e-12, atol=1e-12)


# --------------------------------------------------------------------------- kernel choice


def test_kernel_choice_auto_env_and_clear_errors(helpers, monkeypatch):
    monkeypatch.delenv("SPORADIC_KERNEL", raising=False)
    assert R.resolve_kernel() == "numba"  # the test environment installs numba
    assert R.resolve_kernel("numpy") == "numpy"
    monkeypatch.setenv("SPORADIC_KERNEL", "numpy")
    assert R.resolve_kernel() == "numpy"
    assert R.resolve_kernel("numba") == "numba"  # an explicit choice wins over the variable
    monkeypatch.setenv("SPORADIC_KERNEL", "cuda")
    with pytest.raises(ValueError, match="SPORADIC_KERNEL must be one of"):
        R.resolve_kernel()
    monkeypatch.delenv("SPORADIC_KERNEL")
    model = helpers.random_model(0, 20, 4, 2, theta=0.0)
    with pytest.raises(ValueError, match="kernel must be one of"):
        recognize(model, kernel="fortran")
    monkeypatch.setattr(R._jit, "AVAILABLE", False)  # as without numba installed
    assert R.resolve_kernel() == "numpy"
    with pytest.raises(ValueError, match="needs numba, which is not installed"):
        recognize(model, kernel="numba")


def test_compiled_kernel_on_long_segments_and_many_regions(helpers):
    # beyond the bit-for-bit models above: segment lengths and sizes where the numpy path
    # switches to back-pointers on degree blocks
    for seed, (n_obs, n_regions, n_skills) in enumerate([(600, 60, 4), (300, 150, 2)]):
        model = helpers.random_model(
            seed, n_obs, n_regions, n_skills, theta=0.0, density=0.1, zero_rows=0.05
        )
        a = recognize(model, kernel="numpy")
        b = recognize(model, kernel="numba")
        assert a.transitions == b.transitions and a.log_likelihood == b.log_likelihood
