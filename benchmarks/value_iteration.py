"""Benchmark: sparse SMDP value iteration against pymdptoolbox's ValueIteration.

Random sparse MDPs with S states, A actions and about K successors per (state, action);
both solvers get the same per-action ``scipy.sparse.csr_matrix`` list and the same
(S, A) reward array. The pymdptoolbox time includes constructing ``ValueIteration``
(its input check and iteration bound), because a user pays it on every solve; ours
includes validation and stacking. Run with ``OPENBLAS_NUM_THREADS=1``::

    OPENBLAS_NUM_THREADS=1 python benchmarks/value_iteration.py

The last line is ``speedup_100=… speedup_1000=… speedup_5000=… same_policy=…``.
"""

from __future__ import annotations

import argparse
import time
import warnings
from functools import partial

import numpy as np
import scipy.sparse as sp

from sporadic.strategy import value_iteration


def random_sparse_mdp(
    rng: np.random.Generator, S: int, A: int, k: int
) -> tuple[list[sp.csr_matrix], np.ndarray]:
    Ps = []
    for _ in range(A):
        rows = np.repeat(np.arange(S), k)
        # k distinct successors per row: increasing offsets whose sum stays below S
        steps = rng.integers(1, max(2, S // k), size=(S, k))
        cols = ((np.arange(S)[:, None] + np.cumsum(steps, axis=1)) % S).ravel()
        vals = rng.random(S * k) + 1e-3
        M = sp.csr_matrix((vals, (rows, cols)), shape=(S, S))
        M = sp.csr_matrix(sp.diags(1.0 / np.asarray(M.sum(axis=1)).ravel()) @ M)
        Ps.append(M)
    return Ps, rng.normal(size=(S, A))


def ref_solve(mdp, Ps, R, gamma, epsilon):
    """pymdptoolbox solve; returns (result, seconds constructing, seconds running)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # pymdptoolbox's sparse-comparison warnings
        t0 = time.perf_counter()
        vi = mdp.ValueIteration(Ps, R, gamma, epsilon=epsilon)
        t1 = time.perf_counter()
        vi.run()
        t2 = time.perf_counter()
    return vi, t1 - t0, t2 - t1


def best_of(fn, repeats: int):
    """Run fn() repeats times; return (best seconds, its output)."""
    best, out = np.inf, None
    for _ in range(repeats):
        t0 = time.perf_counter()
        o = fn()
        dt = time.perf_counter() - t0
        if dt < best:
            best, out = dt, o
    return best, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[100, 1000, 5000])
    ap.add_argument("--actions", type=int, default=5)
    ap.add_argument("--successors", type=int, default=10)
    ap.add_argument("--gamma", type=float, default=0.95)
    ap.add_argument("--epsilon", type=float, default=0.01)
    ap.add_argument(
        "--repeats", type=int, default=3, help="best of N (pymdptoolbox: 1 if S > 1000)"
    )
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    import mdptoolbox.mdp as mdp

    rng = np.random.default_rng(args.seed)
    print(
        f"{'S':>6} {'A':>3} {'nnz':>8} {'iters':>6} {'pymdptoolbox s':>15} {'(build':>8} "
        f"{'run)':>8} {'ours s':>9} {'speedup':>9} {'run only':>9} {'max|dV|':>8} "
        f"{'same policy':>12}"
    )
    speedups, all_same = {}, True
    for S in args.sizes:
        Ps, R = random_sparse_mdp(rng, S, args.actions, args.successors)
        reps_ref = args.repeats if S <= 1000 else 1
        t_ref, (ref, t_build, t_run) = best_of(
            partial(ref_solve, mdp, Ps, R, args.gamma, args.epsilon), reps_ref
        )
        t_ours, ours = best_of(
            partial(value_iteration, Ps, R, gamma=args.gamma, tol=args.epsilon), args.repeats
        )
        same = tuple(ours.policy.tolist()) == ref.policy and ours.n_iter == ref.iter
        dv = float(np.abs(np.asarray(ref.V) - ours.values).max())
        all_same &= same
        speedups[S] = t_ref / t_ours
        nnz = sum(P.nnz for P in Ps)
        print(
            f"{S:>6} {args.actions:>3} {nnz:>8} {ours.n_iter:>6} {t_ref:>15.4f} "
            f"{t_build:>8.4f} {t_run:>8.4f} {t_ours:>9.5f} {speedups[S]:>8.1f}x "
            f"{t_run / t_ours:>8.2f}x {dv:>8.1e} {str(same):>12}"
        )
    print(
        " ".join(f"speedup_{S}={v:.1f}" for S, v in speedups.items()) + f" same_policy={all_same}"
    )


if __name__ == "__main__":
    main()
