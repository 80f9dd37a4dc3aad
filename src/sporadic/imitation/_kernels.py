"""Private max-plus kernels behind the Viterbi-style decoders.

The functions here trust their inputs (shapes, dtypes, no NaN); the public functions in
:mod:`sporadic.imitation.viterbi` and :mod:`sporadic.imitation.recognize` validate first.

The one hot loop of every decoder is a sparse max-plus matrix-vector product

    m[d] = max_j ( x[src(d, j)] + w(d, j) ),    over the stored in-edges j of destination d,

with its arg-max (the back-pointer, Eq. 5). Stored as a *padded in-neighbour table*:
every destination row holds its in-edges sorted by source and padded to the largest
in-degree ``K`` with weight ``-inf``, so one step is a gather, an add and a row arg-max over
an ``(n_dest, K)`` array -- O(nnz) work, no dense ``S x S`` matrix, no Python loop over states.

The same edges are also kept *unpadded*, row after row (a CSR layout), for decoders that need
only the maxima in the hot loop and recover the arg-max of the few destinations on the decoded
path afterwards (:meth:`MaxPlusOperator.maxima`, :meth:`MaxPlusOperator.best_source`): a gather,
an add and one ``np.maximum.reduceat`` over the ``nnz`` edges instead of ``n_dest * K`` slots.
Both layouts hold the same values, so the maxima are identical bit for bit.

RECOGNIZE's exact decoder (:mod:`sporadic.imitation.recognize`) decodes each explained
segment by a joint (region, skill) Viterbi over the arrays of :class:`_Prepared`; its three
implementations of the same recursion -- stored scores, back-pointers and the compiled
loop of :mod:`._jit` -- are here (:func:`_joint_viterbi` chooses), so that the public module
reads as the algorithm.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from sporadic.imitation import _jit

if TYPE_CHECKING:
    from sporadic.imitation.model import RecognitionModel

__all__ = ["VOTE_FLOOR", "DegreeBlocks", "MaxPlusOperator"]

VOTE_FLOOR: float = 1e-12
"""Smallest full vote the decoders use: ``log(max(vote, VOTE_FLOOR))``.

A vote of exactly 0 inside an explained segment (a single noisy step that the smoothing of
:func:`explained_segments` kept) would otherwise make every path impossible.
"""
_LOG_FLOOR = float(np.log(VOTE_FLOOR))


class MaxPlusOperator:
    """Sparse max-plus operator ``m = max_j (x[src] + w)`` with back-pointers.

    Parameters
    ----------
    dest, src : ndarray of int, shape (nnz,)
        Destination and source index of every edge.
    logw : ndarray of float, shape (nnz,)
        Log weight of every edge; ``-inf`` edges are dropped.
    n_dest, n_src : int
        Number of destinations and sources.

    Notes
    -----
    Ties are broken towards the smallest source index (rows are sorted by source and
    ``np.argmax`` returns the first maximum), the same rule as ``np.argmax`` over a dense
    column, so paths agree with dense implementations such as hmmlearn's.
    """

    def __init__(
        self,
        dest: np.ndarray,
        src: np.ndarray,
        logw: np.ndarray,
        n_dest: int,
        n_src: int,
    ) -> None:
        dest = np.asarray(dest, dtype=np.intp).ravel()
        src = np.asarray(src, dtype=np.intp).ravel()
        logw = np.asarray(logw, dtype=np.float64).ravel()
        kept = np.flatnonzero(logw > -np.inf)
        # by destination, then source (stable: the same order as np.lexsort, faster)
        order = kept[np.argsort(dest[kept] * max(n_src, 1) + src[kept], kind="stable")]
        dest, src, logw = dest[order], src[order], logw[order]
        counts = np.bincount(dest, minlength=n_dest)
        width = max(1, int(counts.max()) if counts.size else 1)
        starts = np.concatenate(([0], np.cumsum(counts)[:-1]))
        pos = np.arange(dest.size) - np.repeat(starts, counts)
        self.n_dest = int(n_dest)
        self.n_src = int(n_src)
        self.width = width
        self.nnz = int(dest.size)
        self.src = np.zeros((n_dest, width), dtype=np.intp)
        self.w = np.full((n_dest, width), -np.inf)
        self.src[dest, pos] = src
        self.w[dest, pos] = logw
        self._edge_order = order
        self._edge_dest = dest
        self._edge_pos = pos
        self._g = np.empty((n_dest, width))
        self._gflat = self._g.reshape(-1)
        self._rowoff = np.arange(n_dest, dtype=np.intp) * width
        self._idx = np.empty(n_dest, dtype=np.intp)
        # unpadded rows; a destination without in-edges keeps one padding slot (-inf), so
        # that every reduceat segment is non-empty (an empty one would return a neighbour's
        # value instead of -inf)
        slots = np.maximum(counts, 1)
        keep = np.arange(width)[None, :] < slots[:, None]
        self.flat_src = np.ascontiguousarray(self.src[keep])
        self.flat_w = np.ascontiguousarray(self.w[keep])
        self.row_starts = np.concatenate(([0], np.cumsum(slots)[:-1])).astype(np.intp)
        self._keep = keep
        self.in_degree = counts

    def pad(self, values: np.ndarray) -> np.ndarray:
        """Padded ``(n_dest, width)`` table of other per-edge values, aligned with the edges.

        ``values`` has shape (nnz_in,) in the order of the constructor's edge arrays; edges
        the constructor dropped (``-inf`` weight) are dropped here too, padding is ``-inf``.
        """
        values = np.asarray(values, dtype=np.float64).ravel()[self._edge_order]
        out = np.full_like(self.w, -np.inf)
        out[self._edge_dest, self._edge_pos] = values
        return out

    def argmax(
        self,
        x: np.ndarray,
        out_pos: np.ndarray,
        out_max: np.ndarray,
        w: np.ndarray | None = None,
    ) -> None:
        """Compute ``out_max[d] = max_j x[src[d, j]] + w[d, j]`` and its position ``out_pos[d]``.

        Parameters
        ----------
        x : ndarray of shape (n_src,)
            Contiguous source scores (no NaN, no ``+inf``).
        out_pos : ndarray of intp, shape (n_dest,)
            Receives the column ``j`` of the maximum in each row (map with :meth:`source`).
        out_max : ndarray of float, shape (n_dest,)
            Receives the maxima (``-inf`` for a destination without finite in-edges).
        w : ndarray of shape (n_dest, width), optional
            Other weights with the same pattern (see :meth:`pad`); default ``self.w``.
        """
        # ndarray methods, not np.* wrappers: the per-call dispatch matters at small S
        g = self._g
        x.take(self.src, out=g, mode="wrap")
        np.add(g, self.w if w is None else w, out=g)
        g.argmax(axis=1, out=out_pos)
        np.add(out_pos, self._rowoff, out=self._idx)
        self._gflat.take(self._idx, out=out_max, mode="wrap")

    def flat(self, values: np.ndarray) -> np.ndarray:
        """Unpadded ``(len(flat_src),)`` copy of a padded table (see :meth:`pad`), row after row."""
        return np.ascontiguousarray(values[self._keep])

    def maxima(
        self,
        x: np.ndarray,
        out: np.ndarray,
        buf: np.ndarray,
        w: np.ndarray | None = None,
    ) -> None:
        """Compute ``out[d] = max_j x[src[d, j]] + w[d, j]`` without the arg-max.

        Parameters
        ----------
        x : ndarray of shape (n_src,) or any C-contiguous shape with n_src entries
            Source scores (no NaN, no ``+inf``).
        out : ndarray of float, shape (n_dest,)
            Receives the maxima; the same values :meth:`argmax` gives, bit for bit.
        buf : ndarray of float, shape (len(flat_src),)
            Work space.
        w : ndarray of shape (len(flat_src),), optional
            Other unpadded weights (see :meth:`flat`); default ``self.flat_w``.
        """
        x.take(self.flat_src, out=buf, mode="wrap")
        np.add(buf, self.flat_w if w is None else w, out=buf)
        np.maximum.reduceat(buf, self.row_starts, out=out)

    def best_source(self, x: np.ndarray, d: int, w: np.ndarray | None = None) -> int:
        """Source index of the best in-edge of destination ``d`` for scores ``x``.

        The same edge :meth:`argmax` picks (first maximum in source order), computed for one
        destination only; ``w`` is a padded table (default ``self.w``).
        """
        row = x.take(self.src[d])
        row += self.w[d] if w is None else w[d]
        return int(self.src[d, int(row.argmax())])

    def source(self, d: int, pos: int) -> int:
        """Source index of the edge stored at row ``d``, column ``pos``."""
        return int(self.src[d, pos])


class DegreeBlocks:
    """The padded table of a :class:`MaxPlusOperator` cut into blocks of similar in-degree.

    One padded ``(n_dest, K)`` table pads every row to the *largest* in-degree; with many
    destinations (in-degrees spread around their mean) that is half padding. Sorting the
    destinations by in-degree and padding each block to its own largest in-degree leaves
    little, at five more numpy calls per block and one to put the maxima back in
    destination order. ``n_blocks`` is chosen by a cost model (per padded slot and per
    numpy call); at small ``n_dest`` it is 1.

    Each row keeps its columns, so a block's arg-max column is the operator's column
    (:meth:`MaxPlusOperator.source` maps it), with the same tie-breaking.

    Attributes
    ----------
    order : ndarray of intp, shape (n_dest,)
        Destinations in block order; ``blocks[i]`` covers ``order[lo:hi]``.
    inverse : ndarray of intp, shape (n_dest,)
        Position of every destination in ``order``.
    blocks : list of tuple
        ``(lo, hi, src, w, g, rowoff, idx)``: row range in block order, the block's padded
        sources and weights, its work table, row offsets and index buffer.
    """

    SLOT_COST = 1.5e-9
    """Seconds per padded slot and step (gather, add and arg-max), measured on numpy 2."""
    CALL_COST = 2.0e-6
    """Seconds per block and step of numpy call overhead (five calls)."""

    def __init__(self, op: MaxPlusOperator, w: np.ndarray | None = None, max_blocks: int = 16):
        w = op.w if w is None else w
        order = np.argsort(op.in_degree, kind="stable").astype(np.intp)
        degree = np.maximum(op.in_degree[order], 1)
        n = op.n_dest
        best, best_cost = 1, np.inf
        for n_blocks in range(1, min(max_blocks, n) + 1):
            bounds = np.linspace(0, n, n_blocks + 1).astype(np.intp)
            slots = sum(
                int(degree[hi - 1]) * int(hi - lo)
                for lo, hi in zip(bounds[:-1], bounds[1:], strict=True)
            )
            cost = (
                slots * self.SLOT_COST
                + n_blocks * self.CALL_COST
                + (n_blocks > 1) * self.CALL_COST / 5
            )
            if cost < best_cost:
                best, best_cost = n_blocks, cost
        bounds = np.linspace(0, n, best + 1).astype(np.intp)
        if best == 1:
            order = np.arange(n, dtype=np.intp)
        self.order = order
        self.inverse = np.argsort(order).astype(np.intp)
        self.blocks = []
        for lo, hi in zip(bounds[:-1], bounds[1:], strict=True):
            rows = order[lo:hi]
            width = max(1, int(op.in_degree[rows].max()))
            src = np.ascontiguousarray(op.src[rows, :width])
            wb = np.ascontiguousarray(w[rows, :width])
            g = np.empty((hi - lo, width))
            rowoff = np.arange(hi - lo, dtype=np.intp) * width
            self.blocks.append(
                (int(lo), int(hi), src, wb, g, rowoff, np.empty(hi - lo, dtype=np.intp))
            )
        self.n_blocks = best


# ------------------------------------------------------------ the joint Viterbi of RECOGNIZE
class _Prepared:
    """Log-space arrays and the max-plus operator shared by the decoders.

    Joint states are stored skill-major, shape (B, S) (flat index b * S + s), so that every
    per-step operation broadcasts along contiguous rows of length S.
    """

    def __init__(self, model: RecognitionModel, kernel: str = "numpy") -> None:
        n_regions, n_skills = model.n_regions, model.n_skills
        self.S, self.B = n_regions, n_skills
        self.model = model
        self.kernel = kernel
        self.log_e = model.log_emission
        self.log_prior = model.log_prior
        with np.errstate(divide="ignore"):
            self.log_votes = np.log(model.step_votes)
            self.log_app = np.ascontiguousarray(np.log(model.applicability).T)
        dur = model.mean_duration.T
        p = 1.0 - 1.0 / dur
        l1mp = -np.log(dur)  # log(1 - p_stay)
        diag = np.stack([t.diagonal() for t in model.transitions])
        self.lp = -float(np.log(n_skills))
        with np.errstate(divide="ignore"):
            self.a_cont = np.log(p + (1.0 - p) * diag / n_skills)
            self.a_fin = np.log(p + (1.0 - p) * diag)
            # the run ends at the last step and its end lies in its own region
            self.a_end = l1mp + np.log(diag)
        dest, src, logw = [], [], []
        for b, t in enumerate(model.transitions):
            coo = t.tocoo()
            keep = coo.data > 0
            dest.append(coo.col[keep])
            src.append(b * n_regions + coo.row[keep])
            logw.append(np.log(coo.data[keep]) + l1mp[b, coo.row[keep]])
        dest_a = np.concatenate(dest)
        src_a = np.concatenate(src)
        logw_a = np.concatenate(logw)
        # an edge (s', b') -> s leaves s' under b' ((1 - p_stay) T) and, except on the last
        # step, chooses the next skill (pi = 1/B)
        self.op = MaxPlusOperator(dest_a, src_a, logw_a + self.lp, n_regions, n_regions * n_skills)
        self.w_final = self.op.pad(logw_a)
        self.chunk = max(1, 2**15 // (n_regions * n_skills))
        self._gain_buf = np.empty((self.chunk, n_skills, n_regions))
        self.map_regions = self._map_regions()
        self._blocks: DegreeBlocks | None = None
        self._fused: tuple[np.ndarray, ...] | None = None

    def fused_arrays(self) -> tuple[np.ndarray, ...]:
        """Contiguous flat arrays for the numba kernel (built once).

        Log votes, log applicability (B * S,), log emissions, a_cont (B * S,), edge sources,
        edge weights and row starts (S + 1,).
        """
        if self._fused is None:
            op = self.op
            self._fused = (
                np.ascontiguousarray(self.log_votes),
                np.ascontiguousarray(self.log_app).reshape(-1),
                np.ascontiguousarray(self.log_e),
                np.ascontiguousarray(self.a_cont).reshape(-1),
                np.ascontiguousarray(op.flat_src),
                np.ascontiguousarray(op.flat_w),
                np.append(op.row_starts, op.flat_src.size).astype(np.intp),
            )
        return self._fused

    def degree_blocks(self) -> DegreeBlocks:
        """The leave operator's padded table in blocks of similar in-degree (built once)."""
        if self._blocks is None:
            self._blocks = DegreeBlocks(self.op)
        return self._blocks

    def _map_regions(self) -> np.ndarray:
        """(T,) argmax of log_prior + log_emission, in cache-sized blocks (no (T, S) temporary)."""
        n_obs = self.log_e.shape[0]
        out = np.empty(n_obs, dtype=np.intp)
        rows = max(1, 2**15 // self.S)
        buf = np.empty((min(rows, n_obs), self.S))
        for a in range(0, n_obs, rows):
            b = min(n_obs, a + rows)
            np.add(self.log_prior, self.log_e[a:b], out=buf[: b - a])
            buf[: b - a].argmax(axis=1, out=out[a:b])
        return out

    def log_full_votes(self, k0: int, k1: int) -> np.ndarray:
        """(k1-k0, B, S) log max(step_vote * applicability, VOTE_FLOOR)."""
        lw = self.log_votes[k0:k1, :, None] + self.log_app[None]
        np.maximum(lw, _LOG_FLOOR, out=lw)
        return lw

    def gains(self, k0: int, k1: int, out: np.ndarray | None = None) -> np.ndarray:
        """(k1-k0, B, S) per-step gain G_k = log P(o_k | s) + log w_k(s, b).

        Written into ``out`` if given, else into a shared buffer.
        """
        g = self._gain_buf[: k1 - k0] if out is None else out
        np.add(self.log_votes[k0:k1, :, None], self.log_app[None], out=g)
        np.maximum(g, _LOG_FLOOR, out=g)
        np.add(g, self.log_e[k0:k1, None, :], out=g)
        return g

    def full_votes(self, k0: int, k1: int, region: int) -> np.ndarray:
        """(k1-k0, B) unfloored full votes of the steps k0..k1-1 from ``region``."""
        return self.model.step_votes[k0:k1] * self.model.applicability[region]


class _SegmentPath(NamedTuple):
    start: int
    score: float
    regions: np.ndarray  # (n+1,)
    skills: np.ndarray  # (n,)


_STORED_BYTES = 1 << 26
"""Largest segment, in bytes of per-step scores, that :func:`_joint_viterbi` decodes with stored
scores (64 MiB: S = 100, B = 5 up to T ~ 14,000); longer ones keep back-pointers instead."""


def _joint_viterbi(prep: _Prepared, u: int, v: int, check_dead: bool, ends: bool = False
                   ) -> _SegmentPath | int:
    """Exact joint (region, skill) Viterbi on observations u..v (v > u).

    Returns the path, or with ``check_dead`` the first step (index) no transition can make
    when the best score is -inf. With ``ends`` the skill of the last step ends there (see
    :func:`_last_step`).

    Two implementations of the same recursion, with the same floating-point operations in the
    same order, hence the same scores and the same path bit for bit (tests/imitation/
    test_kernels.py checks both against a dense reference):

    * *stored scores* (segments up to :data:`_STORED_BYTES`): the hot loop keeps only the
      per-step scores delta_k (B, S) and the best leave score m_k (S,); one step is six
      numpy calls (the max-plus product is a gather, an add and a ``reduceat`` over the nnz
      edges, no padding, no arg-max). The back-track recomputes the arg-max only where the
      path leaves a region, and tests "the skill kept running" from the stored scores.
    * *back-pointers* (longer segments): per step the arg-max of the leave term (S,) and a
      keep-running flag (B, S) are stored, 8 + B bytes per region instead of 8 (B + 1);
      nine numpy calls a step.
    """
    n = v - u
    if prep.kernel == "numba":
        return _joint_viterbi_fused(prep, u, v, check_dead, ends)
    if n * prep.S * (prep.B + 1) * 8 <= _STORED_BYTES:
        return _joint_viterbi_stored(prep, u, v, check_dead, ends)
    return _joint_viterbi_pointers(prep, u, v, check_dead, ends)


def _joint_viterbi_fused(prep: _Prepared, u: int, v: int, check_dead: bool, ends: bool = False
                         ) -> _SegmentPath | int:
    """The back-pointer recursion as one compiled loop per step (:mod:`._jit`).

    Stores per step the best leave edge into every region (int32) and the keep-running
    flags (B * S bytes), 4 S + B S bytes a step, for any segment length.
    """
    n_regions, n_skills = prep.S, prep.B
    n = v - u
    log_votes, log_app, log_e, a_cont, src, w, starts = prep.fused_arrays()
    delta = np.empty((n_skills, n_regions))
    _start_scores(prep, u, delta)
    pos = np.empty((max(n - 1, 0), n_regions), dtype=np.int32)
    keep = np.empty((max(n - 1, 0), n_skills * n_regions), dtype=np.bool_)
    dead = _jit.joint_forward(
        delta.reshape(-1), log_votes, log_app, log_e, _LOG_FLOOR, a_cont, src, w, starts,
        u, v, check_dead, pos, keep,
    )  # fmt: skip
    if check_dead and dead >= 0:
        return int(dead)
    score, s_last, (b, s) = _last_step(prep, delta, v, ends)
    if score == -np.inf:  # the numpy kernels' _dead_end: the first dead step, else v - 1
        return int(dead) if dead >= 0 else v - 1
    regions = np.empty(n + 1, dtype=np.int64)
    skills = np.empty(n, dtype=np.int64)
    _jit.joint_backtrack(pos, keep, src, n_regions, b, s, s_last, regions, skills)
    return _SegmentPath(u, score, regions, skills)


def _start_scores(prep: _Prepared, u: int, out: np.ndarray) -> None:
    """delta_u = log P(s) + log pi + G_u, into ``out`` (B, S)."""
    prep.gains(u, u + 1, out=out[None])
    np.add(prep.log_prior[None, :] + prep.lp, out, out=out)


def _last_step(prep: _Prepared, delta: np.ndarray, v: int, ends: bool = False
               ) -> tuple[float, int, tuple[int, int]]:
    r"""The final observation v: best score, its region, and the joint state at step v-1.

    The last step's skill goes on or ends, :math:`A_b(s', s)`; with ``ends`` it ends,
    :math:`(1 - p_\mathrm{stay}(s', b))\,T(s', b, s)` (a segment followed by a missing link:
    the behaviour the imitator cannot explain began, so its skill's run was over), unless
    no path can end there (then it goes on, as without ``ends``).
    """
    n_regions = prep.S
    op = prep.op
    m = np.empty(n_regions)
    fpos = np.empty(n_regions, dtype=np.intp)
    op.argmax(delta.reshape(-1), fpos, m, w=prep.w_final)
    selfv = delta + (prep.a_end if ends else prep.a_fin)
    sb = np.argmax(selfv, axis=0)
    sbest = selfv[sb, np.arange(n_regions)]
    final = np.maximum(m, sbest) + prep.log_e[v]
    if ends and final.max() == -np.inf:
        return _last_step(prep, delta, v)
    s_last = int(np.argmax(final))
    score = float(final[s_last])
    if sbest[s_last] >= m[s_last]:
        state = (int(sb[s_last]), s_last)
    else:
        state = divmod(op.source(s_last, int(fpos[s_last])), n_regions)
    return score, s_last, state


def _dead_end(prep: _Prepared, u: int, v: int, check_dead: bool) -> int:
    """First step no transition can make, for a segment whose best score is -inf."""
    if check_dead:
        return v - 1
    dead = _joint_viterbi(prep, u, v, check_dead=True)
    assert isinstance(dead, int)
    return dead


def _trace_back(
    u: int,
    score: float,
    n: int,
    s_last: int,
    last: tuple[int, int],
    kept: Callable[[int, int, int, int], list[bool]],
    source: Callable[[int, int, int], tuple[int, int]],
) -> _SegmentPath:
    """The decoded path of a segment of ``n`` steps, backwards from its last joint state.

    ``last`` = (b, s) holds at the last step. A run of (b, s) that holds at step i starts
    after the last step t <= i that did not keep it running: ``kept(lo, hi, b, s)[j]`` says
    whether step ``lo + j + 1`` did, scanned in windows that double going back;
    ``source(t, b, s)`` is the joint state of step t that (b, s) at step t + 1 came from.
    """
    regions = np.empty(n + 1, dtype=np.int64)
    skills = np.empty(n, dtype=np.int64)
    regions[n] = s_last
    b, s = last
    i = n - 1
    while True:
        start, hi, width = 0, i, 32
        while hi > 0:
            lo = max(0, hi - width)
            col = kept(lo, hi, b, s)
            j = hi - lo - 1
            while j >= 0 and col[j]:
                j -= 1
            if j >= 0:
                start = lo + j + 1
                break
            hi, width = lo, 2 * width
        regions[start : i + 1] = s
        skills[start : i + 1] = b
        if start == 0:
            break
        b, s = source(start - 1, b, s)
        i = start - 1
    return _SegmentPath(u, score, regions, skills)


def _joint_viterbi_stored(prep: _Prepared, u: int, v: int, check_dead: bool, ends: bool = False
                          ) -> _SegmentPath | int:
    n_regions, n_skills = prep.S, prep.B
    op = prep.op
    n = v - u
    # scores[i]: delta of observation u + i (B, S); leave[i - 1]: best leave score into each
    # region at step i (the maximum over (s', b') of delta_{i-1} + w, times 1/B)
    scores = np.empty((n, n_skills, n_regions))
    leave = np.empty((max(n - 1, 0), n_regions))
    _start_scores(prep, u, scores[0])
    cont = np.empty((n_skills, n_regions))
    buf = np.empty(op.flat_src.size)
    a_cont = prep.a_cont
    # the hot loop: MaxPlusOperator.maxima inlined, ufuncs and arrays bound to locals (the
    # per-call overhead is most of the cost at small S)
    add, maximum, reduceat = np.add, np.maximum, np.maximum.reduceat
    src, w_leave, starts = op.flat_src, op.flat_w, op.row_starts
    prev = scores[0]
    i = 1
    while i < n:
        i1 = min(n, i + prep.chunk)
        prep.gains(u + i, u + i1, out=scores[i:i1])  # scores[i] holds G until its step
        for d_i, m_i in zip(scores[i:i1], leave[i - 1 : i1 - 1], strict=True):
            add(prev, a_cont, out=cont)  # the skill keeps running in its region
            prev.take(src, out=buf, mode="wrap")  # it ended: best (s', b') -> s, times 1/B
            add(buf, w_leave, out=buf)
            reduceat(buf, starts, out=m_i)
            maximum(cont, m_i, out=cont)
            add(cont, d_i, out=d_i)
            if check_dead and d_i.max() == -np.inf:
                return u + i - 1
            prev = d_i
            i += 1
    score, s_last, last = _last_step(prep, prev, v, ends)
    if score == -np.inf:
        return _dead_end(prep, u, v, check_dead)

    def kept(lo: int, hi: int, b: int, s: int) -> list[bool]:
        # step t >= 1 kept running iff delta_{t-1}(b, s) + a_cont(b, s) >= m_t(s), the test
        # the forward pass decided by (the skill keeps running on a tie)
        a = float(a_cont[b, s])
        return [d + a >= m for d, m in zip(scores[lo:hi, b, s].tolist(),
                                           leave[lo:hi, s].tolist(), strict=True)]

    def source(t: int, b: int, s: int) -> tuple[int, int]:
        return divmod(op.best_source(scores[t], s), n_regions)

    return _trace_back(u, score, n, s_last, last, kept, source)


def _joint_viterbi_pointers(
    prep: _Prepared, u: int, v: int, check_dead: bool, ends: bool = False
) -> _SegmentPath | int:
    n_regions, n_skills = prep.S, prep.B
    op = prep.op
    n = v - u
    pos = np.empty((max(n - 1, 0), n_regions), dtype=np.intp)
    flags = np.empty((max(n - 1, 0), n_skills, n_regions), dtype=bool)
    # delta[b, s]: best log-score of a path whose step k is made by skill b from region s
    delta = np.empty((n_skills, n_regions))
    _start_scores(prep, u, delta)
    dflat = delta.reshape(-1)
    cont = np.empty((n_skills, n_regions))
    m = np.empty(n_regions)
    a_cont = prep.a_cont
    # the hot loop: op.argmax inlined, ufuncs and buffers bound to locals (per-call overhead
    # is most of the cost at small S)
    add, maximum, equal = np.add, np.maximum, np.equal
    take, src, w_leave = dflat.take, op.src, op.w
    g = op._g
    g_argmax, g_take, rowoff, idx = g.argmax, op._gflat.take, op._rowoff, op._idx
    blocks = prep.degree_blocks()
    blocked, inverse = blocks.n_blocks > 1, blocks.inverse
    m_blocks = np.empty(n_regions)
    k = u + 1
    while k < v:
        k1 = min(v, k + prep.chunk)
        gain = prep.gains(k, k1)
        i = k - u - 1
        rows = slice(i, i + k1 - k)
        for p_i, f_i, g_j in zip(pos[rows], flags[rows], gain, strict=True):
            add(delta, a_cont, out=cont)  # the skill keeps running in its region
            # it ended: best (s', b') -> s, times 1/B (MaxPlusOperator.argmax)
            if blocked:
                # one padded table per block of similar in-degree (DegreeBlocks); p_i and
                # m_blocks are in block order
                for lo, hi, b_src, b_w, b_g, b_off, b_idx in blocks.blocks:
                    take(b_src, out=b_g, mode="wrap")
                    add(b_g, b_w, out=b_g)
                    p_b = p_i[lo:hi]
                    b_g.argmax(axis=1, out=p_b)
                    add(p_b, b_off, out=b_idx)
                    b_g.reshape(-1).take(b_idx, out=m_blocks[lo:hi], mode="wrap")
                m_blocks.take(inverse, out=m)
            else:
                take(src, out=g, mode="wrap")
                add(g, w_leave, out=g)
                g_argmax(axis=1, out=p_i)
                add(p_i, rowoff, out=idx)
                g_take(idx, out=m, mode="wrap")
            maximum(cont, m, out=delta)
            equal(delta, cont, out=f_i)
            add(delta, g_j, out=delta)
            if check_dead and delta.max() == -np.inf:
                return k - 1
            k += 1
    score, s_last, last = _last_step(prep, delta, v, ends)
    if score == -np.inf:
        return _dead_end(prep, u, v, check_dead)

    def kept(lo: int, hi: int, b: int, s: int) -> list[bool]:
        return flags[lo:hi, b, s].tolist()  # the keep-running flags of steps lo+1 .. hi

    def source(t: int, b: int, s: int) -> tuple[int, int]:
        return divmod(op.source(s, int(pos[t, inverse[s]])), n_regions)

    return _trace_back(u, score, n, s_last, last, kept, source)


def _single(prep: _Prepared, u: int) -> _SegmentPath:
    scores = prep.log_prior + prep.log_e[u]
    s = int(np.argmax(scores))
    return _SegmentPath(u, float(scores[s]), np.array([s], dtype=np.int64), np.zeros(0, np.int64))
