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
"""

from __future__ import annotations

import numpy as np

__all__ = ["DegreeBlocks", "MaxPlusOperator"]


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
