"""Optional compiled kernel (numba) for the exact joint Viterbi of RECOGNIZE.

The numpy kernels in :mod:`sporadic.imitation.recognize` spend one numpy call per pass over
the leave edges -- a gather, an add and a reduction per step -- and at small S the calls'
overhead and the three passes over memory cost more than hmmlearn's whole compiled step
(docs/performance.md, "Recognition"). Here the same recursion is one loop per step: per
destination region the first maximum over its in-edges (the back-pointer), then the lattice
(keep running or leave, plus the step's gain). It is used when numba is installed (the
``fast`` extra; the test environment has it) and ``recognize(..., kernel="auto")``.

Bit for bit the same as the numpy kernels: every score is the same sums in the same order
(``prev + w`` per edge, ``(prev + a_cont)`` against the leave maximum, then ``+ gain`` with
``gain = max(log_vote + log_app, floor) + log_e``), a maximum is exact whatever the order it
is taken in, and ties go the same way (the first in-edge in source order; keep running when
keeping equals leaving). ``tests/imitation/test_kernels.py`` checks it against a dense
reference and the numpy kernels.

Compiled on first use and cached on disk (numba's ``cache=True``: ``__pycache__`` next to
this file, or ``NUMBA_CACHE_DIR``), so a new process loads it in a fraction of a second.
"""

from __future__ import annotations

import numpy as np

try:  # optional: the numpy kernels are the fallback
    import numba
except ImportError:  # pragma: no cover - the test environment installs numba
    numba = None

AVAILABLE = numba is not None
"""Whether numba imported, i.e. whether the fused kernel can be used."""

__all__ = ["AVAILABLE", "joint_backtrack", "joint_forward"]


def _joint_forward(delta, log_votes, log_app, log_e, floor, a_cont, src, w, starts, u, v,
                   check_dead, pos, keep):  # fmt: skip
    """Forward pass over observations u+1..v-1 from ``delta`` at u, in place.

    Joint states are flat, skill-major (index b * S + s): ``delta``, ``a_cont`` and
    ``log_app`` have shape (B * S,), ``keep`` (v - u - 1, B * S). ``pos[i, s]`` receives the
    flat edge index (into ``src``/``w``, rows from ``starts``) of the best leave edge into
    region s at observation u+1+i, ``keep[i, b * S + s]`` whether (b, s) kept running there.
    Returns the first observation index k-1 whose successor k has every score -inf (no
    transition can make step k-1 -> k), or -1; with ``check_dead`` it stops there.
    """
    n_regions = log_e.shape[1]
    n_skills = delta.size // n_regions
    prev = delta.copy()
    cur = np.empty_like(delta)
    gain = np.empty_like(delta)
    m = np.empty(n_regions)
    dead = -1
    for k in range(u + 1, v):
        i = k - u - 1
        for d in range(n_regions):
            lo = starts[d]
            best = -np.inf
            arg = lo
            for e in range(lo, starts[d + 1]):
                x = prev[src[e]] + w[e]
                gt = x > best
                arg = e if gt else arg
                best = x if gt else best
            m[d] = best
            pos[i, d] = arg
        for b in range(n_skills):  # the step's gains (a loop of its own: it vectorises)
            vote = log_votes[k, b]
            for s in range(n_regions):
                j = b * n_regions + s
                gain[j] = max(vote + log_app[j], floor) + log_e[k, s]
        for b in range(n_skills):
            for s in range(n_regions):
                j = b * n_regions + s
                c = prev[j] + a_cont[j]
                stays = c >= m[s]
                keep[i, j] = stays
                cur[j] = (c if stays else m[s]) + gain[j]
        alive = False
        for j in range(cur.size):  # stops at the first finite score, nearly always j = 0
            if cur[j] > -np.inf:
                alive = True
                break
        prev, cur = cur, prev
        if not alive and dead < 0:
            dead = k - 1
            if check_dead:
                break
    delta[:] = prev
    return dead


def _joint_backtrack(pos, keep, src, n_regions, b, s, s_last, regions, skills):
    """Follow the back-pointers from joint state (b, s) at the last step, in place."""
    n = skills.size
    regions[n] = s_last
    for i in range(n - 1, -1, -1):
        regions[i] = s
        skills[i] = b
        if i > 0 and not keep[i - 1, b * n_regions + s]:
            j = src[pos[i - 1, s]]
            b = j // n_regions
            s = j - b * n_regions


if AVAILABLE:
    joint_forward = numba.njit(cache=True, nogil=True)(_joint_forward)
    joint_backtrack = numba.njit(cache=True, nogil=True)(_joint_backtrack)
else:  # pragma: no cover
    joint_forward = joint_backtrack = None
