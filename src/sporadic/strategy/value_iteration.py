"""Value iteration for a semi-Markov decision process on a sparse model (Sec. 3.1).

The strategy layer plans over abstract regions with skills as actions. A skill ``a``
started in region ``s`` runs for a random time ``τ`` and ends in region ``s'``; the
model gives the expected reward ``R(s, a)``, the successor distribution ``P(s' | s, a)``
and the mean duration ``τ(s, a)``. Value iteration applies the SMDP Bellman operator

    Q(s, a) = R(s, a) + γ^τ(s, a) Σ_s' P(s' | s, a) V(s'),        V(s) = max_a Q(s, a)

from ``V_0 = 0`` until a stopping rule holds.

The discount of a skill uses its *mean* duration, ``γ^E[τ]``; the exact SMDP discount is
``E[γ^τ]``, which is larger by Jensen's inequality. Passing ``tau`` measured in the time
unit of ``γ`` (e.g. seconds, or control steps) is the caller's responsibility.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

__all__ = ["STOPPING_RULES", "VIResult", "value_iteration", "stack_transitions"]

#: Stopping rules accepted by :func:`value_iteration`.
STOPPING_RULES = ("span", "sup")

#: A row of P whose sum differs from 1 by more than this is rejected (unless it is all zero).
ROW_SUM_ATOL = 1e-8


@dataclass(frozen=True)
class VIResult:
    """Result of :func:`value_iteration`.

    Attributes
    ----------
    values : ndarray of shape (S,)
        ``V_n``, the last iterate (``max_a q``); 0 in dead-end states.
    q : ndarray of shape (S, A)
        ``Q(s, a)`` from the last sweep (computed from ``V_{n-1}``); ``-inf`` where the
        action is unavailable (its row of P is all zero).
    policy : ndarray of shape (S,), dtype int64
        Greedy action ``argmax_a q(s, a)`` (ties go to the lowest action id, as in
        ``numpy.argmax`` and pymdptoolbox); ``-1`` in dead-end states.
    n_iter : int
        Number of Bellman sweeps done.
    converged : bool
        True if the stopping rule held, False if the iteration bound stopped the run.
    dead_ends : ndarray of shape (S,), dtype bool
        States where no action is available.
    """

    values: np.ndarray
    q: np.ndarray
    policy: np.ndarray
    n_iter: int
    converged: bool
    dead_ends: np.ndarray


def stack_transitions(P: object, n_states: int, n_actions: int) -> sp.csr_array:
    """Stack per-action transition matrices into one CSR array of shape (A*S, S).

    Row ``a * S + s`` of the result is ``P(· | s, a)``.

    Parameters
    ----------
    P : sparse matrix of shape (A*S, S), sequence of A sparse or dense (S, S) matrices,
        or ndarray of shape (A, S, S)
        Transition probabilities.
    n_states, n_actions : int
        Expected ``S`` and ``A``.

    Returns
    -------
    csr_array of shape (A*S, S), dtype float64

    Examples
    --------
    >>> import numpy as np, scipy.sparse as sp
    >>> P = stack_transitions([sp.eye(2), np.array([[0, 1], [1, 0]])], 2, 2)
    >>> P.toarray()
    array([[1., 0.],
           [0., 1.],
           [0., 1.],
           [1., 0.]])
    """
    S, A = n_states, n_actions
    if sp.issparse(P):
        if P.shape != (A * S, S):
            raise ValueError(
                f"P: a single sparse matrix must be the stacked form of shape (A*S, S) = "
                f"({A * S}, {S}) for R of shape (S, A) = ({S}, {A}); got {P.shape}. "
                f"Stack per-action matrices with scipy.sparse.vstack or pass a list."
            )
        out = sp.csr_array(P, dtype=np.float64)
    elif isinstance(P, np.ndarray) and P.ndim == 3:
        if P.shape != (A, S, S):
            raise ValueError(
                f"P: a dense array must have shape (A, S, S) = ({A}, {S}, {S}) to match R "
                f"of shape (S, A); got {P.shape}"
            )
        out = sp.csr_array(P.reshape(A * S, S).astype(np.float64))
    elif isinstance(P, Sequence) and not isinstance(P, str | bytes):
        if len(P) != A:
            raise ValueError(
                f"P: expected one (S, S) matrix per action, i.e. {A} (R has {A} columns); "
                f"got {len(P)}"
            )
        blocks = []
        for a, Pa in enumerate(P):
            if not sp.issparse(Pa):
                Pa = np.asarray(Pa, dtype=np.float64)
            if Pa.shape != (S, S):
                raise ValueError(
                    f"P[{a}]: expected shape (S, S) = ({S}, {S}) to match R of shape "
                    f"({S}, {A}); got {Pa.shape}"
                )
            blocks.append(sp.csr_array(Pa, dtype=np.float64))
        out = sp.csr_array(sp.vstack(blocks, format="csr"), dtype=np.float64)
    else:
        raise TypeError(
            "P: expected a scipy.sparse matrix of shape (A*S, S), a list of A (S, S) "
            f"matrices, or an ndarray of shape (A, S, S); got {type(P).__name__}"
        )
    return out


def _validate_probabilities(P: sp.csr_array, S: int) -> np.ndarray:
    """Check entries and row sums; return the boolean mask of available rows (A*S,)."""
    data = P.data
    if not np.all(np.isfinite(data)):
        raise ValueError("P: contains NaN or infinite entries; probabilities must be finite")
    if data.size and data.min() < 0:
        k = int(np.flatnonzero(P.data < 0)[0])
        row = int(np.searchsorted(P.indptr, k, side="right") - 1)
        raise ValueError(
            f"P: negative probability {data[k]:.6g} at action {row // S}, state {row % S}, "
            f"successor {int(P.indices[k])}; probabilities must be >= 0"
        )
    sums = P @ np.ones(S)
    available = sums > 0.0
    bad = available & (np.abs(sums - 1.0) > ROW_SUM_ATOL)
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        raise ValueError(
            f"P: row of action {row // S}, state {row % S} sums to {sums[row]:.12g}; each "
            f"row must sum to 1 (a tried action) or be all zero (an untried, unavailable "
            f"action). Normalise counts with P / P.sum(axis=1). {int(bad.sum())} bad rows."
        )
    return available


def _column_min_mass(P: sp.csr_array, rows: np.ndarray) -> float:
    """Σ_j min over the given rows of P(j | row), Puterman's ``1 - k`` (Thm 6.6.6)."""
    sub = P[rows] if rows.size != P.shape[0] else P
    n = sub.shape[0]
    if n == 0:
        return 0.0
    # a column's minimum is non-zero only if every row has an entry in it
    full = np.bincount(sub.indices, minlength=sub.shape[1]) >= n
    if not full.any():
        return 0.0
    sub = sp.csr_array(sub[:, np.flatnonzero(full)])
    sub.sum_duplicates()
    return float(np.asarray(sub.min(axis=0).toarray()).sum())


def value_iteration(
    P: object,
    R: np.ndarray,
    tau: np.ndarray | None = None,
    *,
    gamma: float,
    tol: float = 0.01,
    max_iter: int | None = None,
    stopping: str = "span",
) -> VIResult:
    r"""Solve an SMDP by value iteration on a sparse transition model.

    Bellman sweep (Sec. 3.1; the SMDP form of value iteration [15])::

        Q_n(s, a) = R(s, a) + γ^τ(s, a) Σ_s' P(s' | s, a) V_{n-1}(s')
        V_n(s)    = max_a Q_n(s, a),      V_0 = 0

    Each sweep is one sparse matrix-vector product for all actions at once.

    **Untried actions.** A row ``P(· | s, a)`` that is all zero means skill ``a`` has
    never been tried in ``s``: the action is unavailable there, ``Q(s, a) = -inf``, and
    ``R``/``tau`` at that entry are ignored. A state where every row is zero is a
    *dead end*: treated as absorbing with reward 0, so ``V(s) = 0`` (neutral: the
    model knows no continuation) and ``policy[s] = -1``.

    **Stopping** (``stopping``):

    ``"span"`` (default)
        pymdptoolbox's ``mdptoolbox.mdp.ValueIteration`` rule: stop after sweep ``n`` if
        ``sp(V_n - V_{n-1}) < tol (1 - β) / β`` (``sp(x) = max x - min x``), which makes
        the greedy policy ``tol``-optimal (Puterman 1994, Thm 6.6.6). The iteration
        bound is the same as pymdptoolbox's (Puterman Prop. 6.6.5): ``ceil(log(thresh /
        sp(V_1 - V_0)) / log(β k))`` with ``k = 1 - Σ_j min_{s,a} P(j | s, a)`` over
        the available rows (``k = 1`` if dead ends exist). With uniform durations
        ``β = γ^τ`` and values, policy and ``n_iter`` equal pymdptoolbox's.
        With durations that differ, ``β = max γ^τ`` and the SMDP is run as the
        equivalent MDP with discount β whose rows send the missing mass
        ``1 - γ^τ(s, a)/β`` to an extra zero-value absorbing state; the span then
        includes that state's change (0), and ``k = 1``.
        This rule certifies the *policy*; ``values`` may still be off by a nearly
        constant amount (up to ``β / (1 - β)`` times the last change). Use ``"sup"``
        when the level of the values matters.
    ``"sup"``
        Stop when ``max |V_n - V_{n-1}| < tol (1 - β) / (2 β)`` (Puterman Thm 6.3.1,
        ``tol``-optimal in sup norm), bound ``ceil(log(thresh / |V_1 - V_0|_∞) / log β)
        + 1``.

    ``max_iter`` caps the sweeps further (pymdptoolbox silently replaces its own
    ``max_iter`` by the bound when ``γ < 1``; we take the smaller of the two).

    Parameters
    ----------
    P : sparse matrix of shape (A*S, S), sequence of A (S, S) matrices, or ndarray (A, S, S)
        Transition probabilities; row ``a*S + s`` of the stacked form is ``P(· | s, a)``.
        Each row sums to 1 or is all zero.
    R : array_like of shape (S, A)
        Expected reward of running skill ``a`` from ``s`` (accumulated over its run).
    tau : array_like of shape (S, A), optional
        Mean duration of skill ``a`` from ``s`` in the time unit of ``gamma``; > 0 where
        the action is available. Default 1 (an ordinary MDP).
    gamma : float
        Discount per unit time, in (0, 1).
    tol : float, default 0.01
        ``epsilon`` of the stopping rule (pymdptoolbox's default).
    max_iter : int, optional
        Extra cap on the number of sweeps.
    stopping : {"span", "sup"}, default "span"
        Stopping rule, see above.

    Returns
    -------
    VIResult

    Examples
    --------
    Two states; in state 0 action 1 jumps to state 1, which pays 1 per step forever.

    >>> import numpy as np
    >>> P = np.array([[[1.0, 0.0], [0.0, 1.0]],    # action 0: stay
    ...               [[0.0, 1.0], [0.0, 1.0]]])   # action 1: go to state 1
    >>> R = np.array([[0.0, 0.0], [1.0, 0.0]])
    >>> res = value_iteration(P, R, gamma=0.5, tol=1e-9, stopping="sup")
    >>> res.policy.tolist(), np.round(res.values, 6).tolist()
    ([1, 0], [1.0, 2.0])

    The span rule certifies the policy, not the level of the values: here the value
    change is constant after two sweeps, so it stops with values off by a constant.

    >>> res = value_iteration(P, R, gamma=0.5)
    >>> res.policy.tolist(), res.values.tolist(), res.n_iter
    ([1, 0], [0.5, 1.5], 2)
    """
    gamma_f = _check_scalar("gamma", gamma)
    if not 0.0 < gamma_f < 1.0:
        raise ValueError(
            f"gamma: expected a discount in the open interval (0, 1); got {gamma!r}. "
            f"gamma = 1 needs an average-reward method, which this is not."
        )
    tol_f = _check_scalar("tol", tol)
    if not tol_f > 0.0:
        raise ValueError(f"tol: expected a positive float; got {tol!r}")
    if max_iter is not None:
        if isinstance(max_iter, bool) or not isinstance(max_iter, int | np.integer):
            raise TypeError(f"max_iter: expected an int or None; got {type(max_iter).__name__}")
        if max_iter < 1:
            raise ValueError(f"max_iter: expected >= 1; got {max_iter}")
    if stopping not in STOPPING_RULES:
        raise ValueError(f"stopping: expected one of {STOPPING_RULES}; got {stopping!r}")

    R_arr = np.asarray(R, dtype=np.float64)
    if R_arr.ndim != 2:
        raise ValueError(
            f"R: expected an array of shape (S, A) (states x actions); got shape {R_arr.shape}"
        )
    S, A = R_arr.shape
    if S == 0 or A == 0:
        raise ValueError(f"R: need at least one state and one action; got shape {R_arr.shape}")
    if np.isnan(R_arr).any():
        s, a = np.argwhere(np.isnan(R_arr))[0]
        raise ValueError(
            f"R: NaN reward at state {s}, action {a}; use 0 for untried actions (their "
            f"reward is ignored when the row of P is all zero)"
        )
    if not np.all(np.isfinite(R_arr)):
        raise ValueError(
            "R: infinite rewards are not allowed; mark an unavailable action "
            "with an all-zero row of P instead"
        )
    P_st = stack_transitions(P, S, A)
    available = _validate_probabilities(P_st, S)  # (A*S,)
    avail_sa = available.reshape(A, S).T  # (S, A)

    if tau is None:
        tau_arr = np.ones((S, A))
    else:
        tau_arr = np.asarray(tau, dtype=np.float64)
        if tau_arr.shape != (S, A):
            raise ValueError(f"tau: expected shape (S, A) = ({S}, {A}) like R; got {tau_arr.shape}")
        t_av = tau_arr[avail_sa]
        if not np.all(np.isfinite(t_av)) or (t_av.size and t_av.min() <= 0):
            bad = avail_sa & ~(np.isfinite(tau_arr) & (tau_arr > 0))
            s, a = np.argwhere(bad)[0]
            raise ValueError(
                f"tau: durations must be finite and > 0 where an action is available; got "
                f"{tau_arr[s, a]!r} at state {s}, action {a}"
            )
    return _value_iteration(P_st, R_arr, tau_arr, available, gamma_f, tol_f, max_iter, stopping)


def _check_scalar(name: str, x: object) -> float:
    if isinstance(x, bool) or not isinstance(x, int | float | np.integer | np.floating):
        raise TypeError(f"{name}: expected a real number; got {type(x).__name__}")
    x_f = float(x)
    if math.isnan(x_f):
        raise ValueError(f"{name}: got NaN")
    return x_f


def _value_iteration(
    P: sp.csr_array,
    R: np.ndarray,
    tau: np.ndarray,
    available: np.ndarray,
    gamma: float,
    tol: float,
    max_iter: int | None,
    stopping: str,
) -> VIResult:
    """Kernel of :func:`value_iteration`; trusts validated inputs (see there)."""
    S, A = R.shape
    avail_as = available.reshape(A, S)
    dead = ~avail_as.any(axis=0)
    # γ^τ per row of the stacked P, row order a*S + s; 0 on unavailable rows (PV is 0 there)
    beta_flat = np.where(available, gamma ** np.where(available, tau.T.ravel(), 1.0), 0.0)
    beta = float(beta_flat.max()) if available.any() else gamma
    uniform = bool(np.all(beta_flat[available] == beta))
    r_flat = np.where(available, R.T.ravel(), -np.inf)
    # with non-uniform discounts the span includes the virtual absorbing state (change 0)
    with_zero_state = not uniform

    V = np.zeros(S)
    Q = np.empty(A * S)
    Q2 = Q.reshape(A, S)

    def sweep(V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        np.multiply(beta_flat, P @ V, out=Q)
        np.add(Q, r_flat, out=Q)
        pol = Q2.argmax(axis=0)
        Vn = Q2.max(axis=0)
        Vn[dead] = 0.0
        return pol, Vn

    def variation(d: np.ndarray) -> float:
        if stopping == "sup":
            return float(np.abs(d).max())
        hi, lo = float(d.max()), float(d.min())
        if with_zero_state:
            hi, lo = max(hi, 0.0), min(lo, 0.0)
        return hi - lo

    if stopping == "span":
        thresh = tol * (1.0 - beta) / beta
    else:
        thresh = tol * (1.0 - beta) / (2.0 * beta)

    n = 0
    converged = False
    bound: int | None = None
    while True:
        n += 1
        pol, Vn = sweep(V)
        var = variation(Vn - V)
        V = Vn
        if n == 1:
            bound = _iteration_bound(P, available, dead, uniform, beta, thresh, var, stopping)
            if max_iter is not None:
                bound = min(bound, max_iter)
        if var < thresh:
            converged = True
            break
        if n >= bound:  # type: ignore[operator]
            break
    pol = pol.astype(np.int64)
    pol[dead] = -1
    return VIResult(
        values=V, q=Q2.T.copy(), policy=pol, n_iter=n, converged=converged, dead_ends=dead
    )


def _iteration_bound(
    P: sp.csr_array,
    available: np.ndarray,
    dead: np.ndarray,
    uniform: bool,
    beta: float,
    thresh: float,
    first_variation: float,
    stopping: str,
) -> int:
    """Number of sweeps after which the stopping rule must hold (pymdptoolbox's bound)."""
    if first_variation < thresh or first_variation == 0.0:
        return 1
    if stopping == "sup":
        return int(math.ceil(math.log(thresh / first_variation) / math.log(beta))) + 1
    if uniform and not dead.any():
        k = 1.0 - _column_min_mass(P, np.flatnonzero(available))
    else:
        k = 1.0
    if beta * k <= 0.0:
        # every row is the same distribution: the change is constant after sweep 2
        return 2
    return max(1, int(math.ceil(math.log(thresh / first_variation) / math.log(beta * k))))
