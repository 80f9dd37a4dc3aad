"""Log-space Viterbi decoding for plain hidden Markov models (Sec. 4.1, Eq. 2-5)."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from sporadic.imitation._kernels import MaxPlusOperator

__all__ = ["viterbi"]


def _as_log_vector(name: str, value: object) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"{name} must be a non-empty 1-D array; got shape {arr.shape}")
    if np.isnan(arr).any() or np.isposinf(arr).any():
        raise ValueError(f"{name} must hold log-probabilities (no NaN, no +inf)")
    _check_not_positive(name, arr)
    return arr


_LOG_ONE_TOL = 1e-9
"""Rounding allowed above log(1) = 0 (a log of a probability computed as 1 + eps)."""


def _check_not_positive(name: str, values: np.ndarray) -> None:
    if values.size and float(values.max()) > _LOG_ONE_TOL:
        raise ValueError(
            f"{name} must hold log-probabilities (<= 0), got a largest value of "
            f"{float(values.max()):.6g}; were probabilities passed? take np.log of them"
        )


def _transition_operator(log_transmat: object, n_states: int) -> MaxPlusOperator:
    """Max-plus operator over the transitions, destination-major (dest = s, src = s')."""
    if sp.issparse(log_transmat):
        if log_transmat.shape != (n_states, n_states):
            raise ValueError(
                f"log_transmat has shape {log_transmat.shape}; expected ({n_states}, {n_states}) "
                "to match log_startprob"
            )
        coo = sp.coo_array(log_transmat)
        data = np.asarray(coo.data, dtype=np.float64)
        if np.isnan(data).any() or np.isposinf(data).any():
            raise ValueError("log_transmat must hold log-probabilities (no NaN, no +inf)")
        _check_not_positive("log_transmat", data)
        return MaxPlusOperator(coo.col, coo.row, data, n_states, n_states)
    dense = np.asarray(log_transmat, dtype=np.float64)
    if dense.shape != (n_states, n_states):
        raise ValueError(
            f"log_transmat has shape {dense.shape}; expected ({n_states}, {n_states}) "
            "to match log_startprob"
        )
    if np.isnan(dense).any() or np.isposinf(dense).any():
        raise ValueError("log_transmat must hold log-probabilities (no NaN, no +inf)")
    _check_not_positive("log_transmat", dense)
    src, dest = np.nonzero(dense > -np.inf)
    return MaxPlusOperator(dest, src, dense[src, dest], n_states, n_states)


def viterbi(
    log_startprob: np.ndarray,
    log_transmat: np.ndarray | sp.sparray | sp.spmatrix,
    log_emission: np.ndarray,
) -> tuple[np.ndarray, float]:
    r"""Most likely hidden state sequence of a plain HMM (Viterbi, Eq. 2-5), in log space.

    Finds :math:`s_1^{T*} = \arg\max_{s_1^T} P(s_1^T, o_1^T)` (Eq. 2) by the recursion

    .. math::

        V(s, 1) &= P(o_1 | s) P(s_1 = s) \\
        V(s, t) &= P(o_t | s_t = s) \max_{s'} P(s_t = s | s_{t-1} = s') V(s', t-1)
        \qquad \text{(Eq. 4)} \\
        \phi(s, t) &= \arg\max_{s'} P(s_t = s | s_{t-1} = s') V(s', t-1)
        \qquad \text{(Eq. 5)}

    computed with logarithms, then back-tracks :math:`\phi` from the best final state.
    Time O(T * nnz) for nnz finite transition entries (O(T S^2) for a dense matrix),
    memory O(T S): the scores :math:`V(\cdot, t)` are kept (8 bytes per step and state) and
    :math:`\phi` is recomputed along the path only; an episode over 64 MiB of scores keeps
    back-pointers instead (same bytes, one arg-max per step), with the same result.

    Parameters
    ----------
    log_startprob : ndarray of shape (S,)
        :math:`\log P(s_1 = s)`.
    log_transmat : ndarray of shape (S, S) or scipy.sparse matrix/array of shape (S, S)
        ``log_transmat[s', s]`` is :math:`\log P(s_t = s | s_{t-1} = s')`. Dense: ``-inf`` marks
        an impossible transition. Sparse: the stored entries are log-probabilities (a stored
        ``0.0`` is probability one) and entries that are *not stored* are impossible.
    log_emission : ndarray of shape (T, S)
        ``log_emission[t, s]`` is :math:`\log P(o_t | s_t = s)`: a log-likelihood, which may
        exceed 0 for a density. ``log_startprob`` and ``log_transmat`` are logs of
        probabilities: a value above 0 (probabilities passed without ``np.log``) is refused.

    Returns
    -------
    path : ndarray of int64, shape (T,)
        The Viterbi path. Ties go to the smallest state index (as in ``np.argmax`` and
        hmmlearn).
    logprob : float
        :math:`\log \max_{s_1^T} P(s_1^T, o_1^T)`; ``-inf`` when no path is possible (the
        path is then arbitrary).

    Examples
    --------
    The textbook healthy/fever HMM (observations normal, cold, dizzy):

    >>> import numpy as np
    >>> start = np.log([0.6, 0.4])
    >>> trans = np.log([[0.7, 0.3], [0.4, 0.6]])
    >>> emit = np.log([[0.5, 0.4, 0.1], [0.1, 0.3, 0.6]])
    >>> path, logprob = viterbi(start, trans, emit[:, [0, 1, 2]].T)
    >>> path.tolist(), round(float(np.exp(logprob)), 5)
    ([0, 0, 1], 0.01512)
    """
    log_start = _as_log_vector("log_startprob", log_startprob)
    n_states = log_start.size
    log_e = np.asarray(log_emission, dtype=np.float64)
    if log_e.ndim != 2 or log_e.shape[1] != n_states or log_e.shape[0] < 1:
        raise ValueError(
            f"log_emission has shape {log_e.shape}; expected (T, {n_states}) with T >= 1 "
            "(one row per observation, one column per state of log_startprob)"
        )
    if np.isnan(log_e).any() or np.isposinf(log_e).any():
        raise ValueError("log_emission must hold log-likelihoods (no NaN, no +inf)")
    op = _transition_operator(log_transmat, n_states)
    return _viterbi_kernel(log_start, op, log_e)


_STORED_BYTES = 1 << 26
"""Largest episode, in bytes of per-step scores (T * S * 8), that :func:`viterbi` decodes with
stored scores (64 MiB: S = 100 up to T ~ 84,000, S = 1000 up to T ~ 8,400); longer ones keep
back-pointers instead. Both give the same path and the same log-probability, bit for bit."""


def _viterbi_kernel(
    log_start: np.ndarray, op: MaxPlusOperator, log_e: np.ndarray
) -> tuple[np.ndarray, float]:
    """Eq. 4-5 on ``op``; stored scores when they fit :data:`_STORED_BYTES`, else back-pointers."""
    n_obs, n_states = log_e.shape
    if n_obs * n_states * 8 <= _STORED_BYTES:
        return _viterbi_stored(log_start, op, log_e)
    return _viterbi_pointers(log_start, op, log_e)


def _viterbi_stored(
    log_start: np.ndarray, op: MaxPlusOperator, log_e: np.ndarray
) -> tuple[np.ndarray, float]:
    """Forward pass without arg-max: V(., t) is stored, phi is recomputed along the path only.

    One step is four numpy calls (:meth:`MaxPlusOperator.maxima` inlined -- gather, add,
    ``reduceat`` over the nnz unpadded edges -- and the emission add), instead of the
    back-pointer kernel's gather, add, row arg-max over padded slots, index add and take.
    The back-track asks :meth:`MaxPlusOperator.best_source` for the one state on the path at
    each step: the same edge (first maximum in source order), so the same path.
    """
    n_obs, n_states = log_e.shape
    scores = np.empty((n_obs, n_states))
    np.add(log_start, log_e[0], out=scores[0])
    buf = np.empty(op.flat_src.size)
    add, reduceat = np.add, np.maximum.reduceat
    src, w, starts = op.flat_src, op.flat_w, op.row_starts
    for prev, v, e in zip(scores[:-1], scores[1:], log_e[1:], strict=True):
        prev.take(src, out=buf, mode="wrap")
        add(buf, w, out=buf)
        reduceat(buf, starts, out=v)
        add(v, e, out=v)
    path = np.empty(n_obs, dtype=np.int64)
    state = int(np.argmax(scores[-1]))
    logprob = float(scores[-1, state])
    path[-1] = state
    # back-track: phi(state, t) = first arg-max over the in-edges of state (Eq. 5)
    src_pad, w_pad = op.src, op.w
    row = np.empty(op.width)
    for t in range(n_obs - 1, 0, -1):
        cols = src_pad[state]
        scores[t - 1].take(cols, out=row, mode="wrap")
        add(row, w_pad[state], out=row)
        state = int(cols[row.argmax()])
        path[t - 1] = state
    return path, logprob


def _viterbi_pointers(
    log_start: np.ndarray, op: MaxPlusOperator, log_e: np.ndarray
) -> tuple[np.ndarray, float]:
    """Forward pass storing the arg-max column per step and state (8 bytes, Eq. 5)."""
    n_obs, n_states = log_e.shape
    back = np.empty((max(n_obs - 1, 0), n_states), dtype=np.intp)
    v = log_start + log_e[0]
    m = np.empty(n_states)
    for t in range(1, n_obs):
        op.argmax(v, back[t - 1], m)
        np.add(m, log_e[t], out=v)
    path = np.empty(n_obs, dtype=np.int64)
    state = int(np.argmax(v))
    logprob = float(v[state])
    path[-1] = state
    for t in range(n_obs - 1, 0, -1):
        state = op.source(state, back[t - 1, state])
        path[t - 1] = state
    return path, logprob
