"""Skill pipeline at scale: SkillLearner end to end on 2,000 and 20,000 synthetic traces.

Run: OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/skill_pipeline.py [--sizes 2000 20000]

Traces have the realistic shape (4 actuators, 6 perception dims, lengths 5..40 steps,
about 60 % of them improving their error; ``sporadic.skills.make_traces``). Each
measurement runs in a fresh child process so that its peak memory is its own:
peak = ``resource.getrusage(RUSAGE_SELF).ru_maxrss`` of that process at the end (includes
the interpreter and imports, about 0.1-0.2 GB).

Reference, on the same data in the same run: scipy's plain
``scipy.cluster.hierarchy.linkage(X, method="average")`` on the same z-scored
``(A, I_0, O_0, O_end)`` features of the kept traces that our pipeline clusters, which is
one step of our pipeline. ``vs_scipy`` = scipy's linkage time / our end-to-end time.
Our pipeline does exact average linkage too (fastcluster's kernel, in place, when
installed): nothing is pre-reduced, and the partitions are compared.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time

import numpy as np

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

CLUSTER_THRESHOLD = 1.0


def law(S: np.ndarray) -> np.ndarray:
    return np.column_stack(
        [0.5 * S[:, 4] - 0.3 * S[:, 5], 0.2 * S[:, 6] ** 2 - 0.1, 0.1 * S[:, 7], 0 * S[:, 0]]
    )


GOOD_FRACTION = 0.6


def _data(n: int):
    from sporadic.skills import make_traces

    return make_traces(n, law=law, rng=n, good_fraction=GOOD_FRACTION, action_noise=0.05,
                       obs_noise=0.01, latent_dim=6)


def _peak_gb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 / 1e9  # Linux: KiB


def child_pipeline(n: int) -> dict:
    from sporadic.skills import SkillLearner
    from sporadic.skills.pipeline import (
        _standardize,
        cluster_traces,
        cut_traces,
        threshold_components,
        trace_features,
    )

    tr, e = _data(n)
    base = _peak_gb()
    t0 = time.perf_counter()
    sl = SkillLearner(cluster_threshold=CLUSTER_THRESHOLD, error_threshold=0.06,
                      random_state=0).fit(tr, e)
    t_fit = time.perf_counter() - t0
    peak = _peak_gb()
    kept, _ = cut_traces(tr, e)
    labels = cluster_traces(trace_features(kept), threshold=CLUSTER_THRESHOLD)
    np.save(os.environ["SKILL_BENCH_LABELS"], labels)
    comp = threshold_components(_standardize(trace_features(kept)), CLUSTER_THRESHOLD)
    return {
        "n": n, "steps": int(tr.lengths.sum()), "kept": sl.n_traces_kept_,
        "clusters": sl.n_clusters_, "pca_dims": sl.n_components_,
        "pca_var": sl.explained_variance_, "degrees": sl.degrees_.tolist(),
        "fit_s": t_fit, "peak_gb": peak, "base_gb": base,
        "largest_component": int(np.bincount(comp).max()),
    }


def child_scipy(n: int) -> dict:
    from scipy.cluster import hierarchy

    from sporadic.skills.pipeline import _standardize, cut_traces, trace_features

    tr, e = _data(n)
    kept, _ = cut_traces(tr, e)
    X = _standardize(trace_features(kept))
    base = _peak_gb()
    t0 = time.perf_counter()
    Z = hierarchy.linkage(X, method="average", metric="euclidean")
    t = time.perf_counter() - t0
    peak = _peak_gb()
    raw = hierarchy.fcluster(Z, t=CLUSTER_THRESHOLD, criterion="distance")
    np.save(os.environ["SKILL_BENCH_LABELS"], raw)
    return {"n": n, "linkage_s": t, "peak_gb": peak, "base_gb": base}


def run_child(kind: str, n: int, labels_path: str) -> dict:
    env = dict(os.environ, SKILL_BENCH_LABELS=labels_path, OPENBLAS_NUM_THREADS="1")
    out = subprocess.run(
        [sys.executable, __file__, "--child", kind, "--sizes", str(n),
         "--threshold", repr(CLUSTER_THRESHOLD), "--good-fraction", repr(GOOD_FRACTION)],
        check=True, capture_output=True, text=True, env=env,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def same_partition(a: np.ndarray, b: np.ndarray) -> bool:
    pairs = set(zip(a.tolist(), b.tolist(), strict=True))
    return len(pairs) == len(set(a.tolist())) == len(set(b.tolist()))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[2000, 20000])
    ap.add_argument("--good-fraction", type=float, default=0.6,
                    help="fraction of traces that improve their error (kept by the cut)")
    ap.add_argument("--threshold", type=float, default=1.0,
                    help="average-linkage cut distance in the z-scored feature space")
    ap.add_argument("--child", choices=["pipeline", "scipy"], default=None)
    args = ap.parse_args()
    global CLUSTER_THRESHOLD, GOOD_FRACTION
    CLUSTER_THRESHOLD, GOOD_FRACTION = args.threshold, args.good_fraction
    if args.child:
        fn = child_pipeline if args.child == "pipeline" else child_scipy
        print(json.dumps(fn(args.sizes[0])))
        return

    import tempfile

    try:
        import fastcluster  # noqa: F401

        backend = "fastcluster (in place)"
    except ImportError:
        backend = "scipy"
    print(f"skill pipeline benchmark; linkage backend: {backend}; cluster threshold "
          f"{CLUSTER_THRESHOLD} (z-scored); improving fraction {args.good_fraction}")
    hdr = (f"{'traces':>7} {'steps':>8} {'kept':>6} {'clusters':>8} {'pca':>4} "
           f"{'degrees':>12} {'big_comp':>8} {'ours_s':>7} {'ours_GB':>7} {'scipy_s':>7} "
           f"{'scipy_GB':>8} {'speedup':>7} {'same':>5}")
    print(hdr)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.sizes:
            la, lb = os.path.join(tmp, f"a{n}.npy"), os.path.join(tmp, f"b{n}.npy")
            ours = run_child("pipeline", n, la)
            ref = run_child("scipy", n, lb)
            same = same_partition(np.load(la), np.load(lb))
            ratio = ref["linkage_s"] / ours["fit_s"]
            rows.append((ours, ref, ratio, same))
            print(f"{n:>7} {ours['steps']:>8} {ours['kept']:>6} {ours['clusters']:>8} "
                  f"{ours['pca_dims']:>4} {str(ours['degrees']):>12} "
                  f"{ours['largest_component']:>8} {ours['fit_s']:>7.2f} "
                  f"{ours['peak_gb']:>7.2f} {ref['linkage_s']:>7.2f} {ref['peak_gb']:>8.2f} "
                  f"{ratio:>7.2f} {str(same):>5}")
    print("ours_s: SkillLearner.fit end to end (cut, cluster, PCA, polynomials); scipy_s: "
          "scipy average linkage alone on the same kept traces; GB: peak RSS of the process;\n"
          "big_comp: largest connected component of the 'distance <= threshold' graph, the "
          "only part that needs a full distance matrix; same: identical partitions")
    last_ours, _, last_ratio, _ = rows[-1]
    print(f"traces_{last_ours['n']}_s={last_ours['fit_s']:.2f} "
          f"peak_gb={last_ours['peak_gb']:.2f} vs_scipy={last_ratio:.2f}")


if __name__ == "__main__":
    main()
