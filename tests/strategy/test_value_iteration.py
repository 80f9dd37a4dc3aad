"""Value iteration: closed form, pymdptoolbox oracle, SMDP optimality, errors, properties."""

from __future__ import annotations

import itertools
import warnings

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from sporadic.strategy import VIResult, value_iteration


def random_mdp(rng, S, A, k, p_zero_row=0.0):
    """Random sparse MDP: each (s, a) row has k successors, or is empty with p_zero_row."""
    Ps = []
    for _ in range(A):
        rows = np.repeat(np.arange(S), k)
        cols = np.concatenate([rng.choice(S, k, replace=False) for _ in range(S)])
        vals = rng.random(S * k) + 1e-3
        M = sp.csr_matrix((vals, (rows, cols)), shape=(S, S)).toarray()
        M[rng.random(S) < p_zero_row] = 0.0
        sums = M.sum(1, keepdims=True)
        M = np.divide(M, sums, out=np.zeros_like(M), where=sums > 0)
        Ps.append(sp.csr_matrix(M))
    return Ps


def exact_optimum(Ps, R, tau, gamma):
    """Policy iteration with exact linear solves: V* of the SMDP (an oracle)."""
    S, A = R.shape
    dense = np.stack([P.toarray() for P in Ps])  # (A, S, S)
    avail = dense.sum(2).T > 0  # (S, A)
    beta = gamma ** np.where(avail, tau, 1.0)
    dead = ~avail.any(1)
    pol = np.where(dead, -1, np.argmax(avail, axis=1))
    for _ in range(200):
        V = evaluate(dense, R, beta, pol)
        Q = R + beta * np.einsum("ast,t->sa", dense, V)
        Q[~avail] = -np.inf
        new = np.where(dead, -1, np.argmax(Q, 1))
        # keep the current action on ties so that policy iteration terminates
        keep = ~dead & np.isclose(Q[np.arange(S), np.maximum(pol, 0)], Q.max(1), atol=1e-13)
        new[keep] = pol[keep]
        if np.array_equal(new, pol):
            return V
        pol = new
    raise AssertionError("policy iteration did not converge")


def evaluate(dense, R, beta, pol):
    S = R.shape[0]
    M = np.eye(S)
    rhs = np.zeros(S)
    for s in range(S):
        if pol[s] >= 0:
            M[s] -= beta[s, pol[s]] * dense[pol[s], s]
            rhs[s] = R[s, pol[s]]
    return np.linalg.solve(M, rhs)


def test_two_state_smdp_equals_closed_form_of_best_policy():
    # state 0: a=0 stays (reward 1, tau 1), a=1 goes to 1 (reward 0, tau 3)
    # state 1: a=0 goes to 0 (reward 0, tau 1), a=1 stays (reward 2, tau 2)
    P = [sp.csr_matrix([[1.0, 0.0], [1.0, 0.0]]), sp.csr_matrix([[0.0, 1.0], [0.0, 1.0]])]
    R = np.array([[1.0, 0.0], [0.0, 2.0]])
    tau = np.array([[1.0, 3.0], [1.0, 2.0]])
    gamma = 0.9
    dense = np.stack([p.toarray() for p in P])
    beta = gamma**tau
    best = np.full(2, -np.inf)
    for pol in itertools.product(range(2), repeat=2):
        # V = R_pi + diag(beta_pi) P_pi V, solved exactly
        Ppi = np.array([dense[pol[s], s] for s in range(2)])
        Rpi = np.array([R[s, pol[s]] for s in range(2)])
        bpi = np.array([beta[s, pol[s]] for s in range(2)])
        V = np.linalg.solve(np.eye(2) - bpi[:, None] * Ppi, Rpi)
        if np.all(V >= best - 1e-12):
            best, best_pol = V, pol
    res = value_iteration(P, R, tau, gamma=gamma, tol=1e-12, stopping="sup")
    assert isinstance(res, VIResult) and res.converged
    np.testing.assert_allclose(res.values, best, rtol=0, atol=1e-9)
    assert tuple(res.policy) == best_pol
    # the closed form: V1 = 2 / (1 - 0.81), V0 = max(1/(1-0.9), 0.729 * V1)
    np.testing.assert_allclose(best, [max(10.0, 0.729 * 2 / 0.19), 2 / 0.19])
    np.testing.assert_allclose(res.q.max(1), res.values)


@pytest.mark.parametrize("seed", range(12))
def test_equals_pymdptoolbox_value_iteration_on_random_mdps(seed):
    mdp = pytest.importorskip("mdptoolbox.mdp")
    rng = np.random.default_rng(seed)
    S, A = int(rng.integers(2, 80)), int(rng.integers(1, 6))
    Ps = random_mdp(rng, S, A, k=int(rng.integers(1, min(S, 12) + 1)))
    R = rng.normal(size=(S, A)) * 10 ** rng.uniform(-2, 2)
    gamma = float(rng.uniform(0.05, 0.995))
    eps = float(10 ** rng.uniform(-6, -1))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # sparse comparisons and deprecations inside pymdptoolbox
        ref = mdp.ValueIteration(Ps, R, gamma, epsilon=eps)
        ref.run()
    for P in (Ps, sp.vstack(Ps, format="csr")):
        ours = value_iteration(P, R, gamma=gamma, tol=eps)
        np.testing.assert_allclose(ours.values, ref.V, rtol=0, atol=1e-9)
        assert tuple(ours.policy.tolist()) == ref.policy
        assert ours.n_iter == ref.iter


@pytest.mark.parametrize("seed", range(6))
def test_equals_pymdptoolbox_when_its_iteration_bound_stops_the_run(seed):
    # deterministic permutations: the span contracts only by gamma, so the bound can bind
    mdp = pytest.importorskip("mdptoolbox.mdp")
    rng = np.random.default_rng(100 + seed)
    S, A = 30, 3
    Ps = [
        sp.csr_matrix((np.ones(S), (np.arange(S), rng.permutation(S))), shape=(S, S))
        for _ in range(A)
    ]
    R = rng.normal(size=(S, A))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref = mdp.ValueIteration(Ps, R, 0.9, epsilon=1e-3)
        ref.run()
    ours = value_iteration(Ps, R, gamma=0.9, tol=1e-3)
    assert ours.n_iter == ref.iter
    np.testing.assert_allclose(ours.values, ref.V, rtol=0, atol=1e-9)
    assert tuple(ours.policy.tolist()) == ref.policy


def test_untried_actions_are_unavailable_and_dead_ends_have_value_zero():
    # state 0: only action 1 tried (to state 1); state 1: only action 0 (to 2); 2: nothing
    P0 = sp.csr_matrix(([1.0], ([1], [2])), shape=(3, 3))
    P1 = sp.csr_matrix(([1.0], ([0], [1])), shape=(3, 3))
    R = np.array([[5.0, -1.0], [-2.0, 100.0], [7.0, 7.0]])  # rewards of untried ignored
    res = value_iteration([P0, P1], R, gamma=0.5, tol=1e-12, stopping="sup")
    assert res.policy.tolist() == [1, 0, -1]
    assert res.dead_ends.tolist() == [False, False, True]
    np.testing.assert_allclose(res.values, [-1 + 0.5 * -2.0, -2.0, 0.0])
    assert np.isneginf(res.q[0, 0]) and np.isneginf(res.q[1, 1]) and np.isneginf(res.q[2]).all()


def test_max_iter_caps_the_sweeps():
    rng = np.random.default_rng(3)
    Ps = random_mdp(rng, 20, 2, 3)
    res = value_iteration(Ps, rng.normal(size=(20, 2)), gamma=0.99, tol=1e-9, max_iter=3)
    assert res.n_iter == 3 and not res.converged


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"gamma": 1.0}, r"gamma: expected a discount in the open interval \(0, 1\)"),
        ({"gamma": 0.0}, r"gamma: expected a discount"),
        ({"gamma": float("nan")}, r"gamma: got NaN"),
        ({"gamma": "0.9"}, r"gamma: expected a real number"),
        ({"gamma": 0.9, "tol": 0.0}, r"tol: expected a positive float"),
        ({"gamma": 0.9, "stopping": "l2"}, r"stopping: expected one of \('span', 'sup'\)"),
        ({"gamma": 0.9, "max_iter": 0}, r"max_iter: expected >= 1"),
    ],
)
def test_bad_parameters_raise_clear_errors(kwargs, match):
    P = [sp.eye(2, format="csr")]
    err = TypeError if "real number" in match else ValueError
    with pytest.raises(err, match=match):
        value_iteration(P, np.zeros((2, 1)), **kwargs)


def test_bad_inputs_raise_clear_errors():
    eye = sp.eye(3, format="csr")
    R = np.zeros((3, 2))
    with pytest.raises(ValueError, match=r"R: NaN reward at state 1, action 0"):
        value_iteration([eye, eye], np.array([[0, 0], [np.nan, 0], [0, 0]]), gamma=0.9)
    with pytest.raises(ValueError, match=r"R: expected an array of shape \(S, A\)"):
        value_iteration([eye, eye], np.zeros(3), gamma=0.9)
    with pytest.raises(ValueError, match=r"P: expected one \(S, S\) matrix per action, i.e. 2"):
        value_iteration([eye], R, gamma=0.9)
    with pytest.raises(ValueError, match=r"P\[1\]: expected shape \(S, S\) = \(3, 3\)"):
        value_iteration([eye, sp.eye(4, format="csr")], R, gamma=0.9)
    with pytest.raises(ValueError, match=r"single sparse matrix must be the stacked form"):
        value_iteration(sp.eye(3, format="csr"), R, gamma=0.9)
    neg = sp.csr_matrix([[1.5, -0.5, 0], [0, 1, 0], [0, 0, 1]])
    with pytest.raises(ValueError, match=r"P: negative probability -0.5 at action 1, state 0"):
        value_iteration([eye, neg], R, gamma=0.9)
    half = sp.csr_matrix([[1, 0, 0], [0, 0.5, 0], [0, 0, 1]])
    with pytest.raises(ValueError, match=r"row of action 0, state 1 sums to 0.5"):
        value_iteration([half, eye], R, gamma=0.9)
    with pytest.raises(ValueError, match=r"tau: expected shape \(S, A\) = \(3, 2\)"):
        value_iteration([eye, eye], R, np.ones(3), gamma=0.9)
    with pytest.raises(ValueError, match=r"tau: durations must be finite and > 0"):
        value_iteration([eye, eye], R, np.array([[1, 1], [0, 1], [1, 1]]), gamma=0.9)
    with pytest.raises(TypeError, match=r"P: expected a scipy.sparse matrix"):
        value_iteration("P", R, gamma=0.9)


def test_duration_of_untried_action_is_ignored():
    P0 = sp.csr_matrix(([1.0], ([0], [0])), shape=(2, 2))  # state 1 never tried action 0
    tau = np.array([[1.0], [0.0]])
    res = value_iteration([P0], np.ones((2, 1)), tau, gamma=0.9)
    assert res.policy.tolist() == [0, -1]


@st.composite
def smdps(draw):
    S = draw(st.integers(1, 6))
    A = draw(st.integers(1, 3))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    Ps = random_mdp(rng, S, A, k=int(rng.integers(1, S + 1)), p_zero_row=0.3)
    R = rng.normal(size=(S, A)) * draw(st.sampled_from([1e-3, 1.0, 1e3]))
    tau = rng.uniform(0.2, 20.0, size=(S, A)) if draw(st.booleans()) else None
    gamma = draw(st.floats(0.05, 0.98))
    return Ps, R, tau, gamma


@settings(max_examples=60, deadline=None)
@given(smdps(), st.sampled_from(["span", "sup"]), st.sampled_from([1e-2, 1e-5]))
def test_property_values_finite_policy_valid_and_tol_optimal(mdp, stopping, tol):
    Ps, R, tau, gamma = mdp
    S, A = R.shape
    res = value_iteration(Ps, R, tau, gamma=gamma, tol=tol, stopping=stopping)
    avail = np.stack([P.toarray().sum(1) > 0 for P in Ps], axis=1)
    assert np.all(np.isfinite(res.values))
    assert res.values.shape == (S,) and res.q.shape == (S, A)
    dead = ~avail.any(1)
    assert np.array_equal(res.dead_ends, dead)
    assert np.all(res.policy[dead] == -1) and np.all(res.values[dead] == 0)
    live = ~dead
    assert np.all(avail[live, res.policy[live]])  # the greedy skill was tried there
    assert np.all(np.isneginf(res.q[~avail])) and np.all(np.isfinite(res.q[avail]))
    # the greedy policy is tol-optimal (Puterman 6.3.1 / 6.6.6), also for SMDPs
    tau_ = np.ones((S, A)) if tau is None else tau
    vstar = exact_optimum(Ps, R, tau_, gamma)
    dense = np.stack([P.toarray() for P in Ps])
    vpi = evaluate(dense, R, gamma ** np.where(avail, tau_, 1.0), res.policy)
    scale = 1e-9 * max(1.0, np.abs(vstar).max())
    assert np.all(vpi >= vstar - tol - scale)
