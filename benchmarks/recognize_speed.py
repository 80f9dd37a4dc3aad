"""RECOGNIZE (viterbi decoder) against hmmlearn's compiled Viterbi, and linearity in T.

    OPENBLAS_NUM_THREADS=1 python benchmarks/recognize_speed.py [--joint] [--kernel K]

``--kernel`` (default ``auto``: the compiled numba loop when numba is installed, as in the
project's environment) chooses the kernel of the key=value line; the numpy kernels are timed
beside it in the same run whenever the chosen one is numba, so both ratios come from one
machine state. The compiled kernel's one-time cost is measured too: compiling it in a fresh
process with an empty cache, and loading it from numba's disk cache.

hmmlearn is timed through its compiled kernel ``hmmlearn._hmmc.viterbi(startprob, transmat,
log_frameprob)`` -- exactly what ``decode(algorithm="viterbi")`` runs after computing the frame
log-likelihoods (hmmlearn 0.3 takes the start and transition *probabilities* and logs them
itself) -- on a *dense* S x S transition matrix (the average of the skills' observation-scale
transitions) with the same S states, the same T steps and the same log-emissions. Ours
decodes the full RECOGNIZE model: S regions x B skills joint states, a sparse SMDP with ~10
successors per (state, skill), the votes and the stay/leave durations, with theta = 0 so the
whole episode is one explained segment (the most work).

The plain-HMM decoder :func:`sporadic.imitation.viterbi` is timed on exactly hmmlearn's
problem too (same start, transition matrix and emissions; the path and log-probability are
checked equal): the like-for-like comparison of the two Viterbi implementations.

``--joint`` also times hmmlearn on a dense joint model of S*B states at S = 100 (the size of
the model ours decodes).

At S = 100 the episode (one 10,000-step segment, 48 MB of stored scores) is decoded by the
stored-score kernel; the back-pointer kernel (what segments over the 64 MiB budget use, and
what every S = 1000 case here uses) is timed too on the same model.

Times are CPU seconds of this process (``time.process_time``; everything here runs on one
thread), the best of ``--repeat`` runs, ours and hmmlearn's interleaved: the machine is
shared, and wall-clock time would mostly measure the other jobs' load.

Ends with one line: ``vs_hmmlearn_100=... vs_hmmlearn_1000=... linear_T=...`` (ratios:
hmmlearn time / RECOGNIZE's time; linear_T = time(T=10000) / time(T=5000) / 2, ~1.0 when
linear).
"""

from __future__ import annotations

import argparse
import functools
import importlib
import os
import platform
import subprocess
import sys
import tempfile
import time

import numpy as np
import scipy.sparse as sp
from scipy.special import logsumexp

from sporadic.imitation import RecognitionModel, recognize, resolve_kernel, viterbi

# the module of the decoder's kernels (where the stored-score budget lives)
kernels_module = importlib.import_module("sporadic.imitation._kernels")
recognize_module = importlib.import_module("sporadic.imitation.recognize")

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def make_model(n_regions, n_skills, n_obs, successors, rng):
    trans = []
    for _ in range(n_skills):
        rows = np.repeat(np.arange(n_regions), successors)
        cols = np.concatenate(
            [rng.choice(n_regions, successors, replace=False) for _ in range(n_regions)]
        )
        data = rng.random(rows.size) + 0.05
        mat = sp.csr_array((data, (rows, cols)), shape=(n_regions, n_regions))
        mat = sp.csr_array(sp.diags_array(1.0 / mat.sum(axis=1)) @ mat)
        trans.append(mat)
    log_e = rng.normal(-2.0, 1.0, size=(n_obs, n_regions))
    prior = np.full(n_regions, -np.log(n_regions))
    return RecognitionModel(
        log_emission=log_e,
        step_votes=rng.random((n_obs - 1, n_skills)),
        applicability=rng.random((n_regions, n_skills)),
        transitions=trans,
        mean_duration=rng.uniform(2.0, 20.0, size=(n_regions, n_skills)),
        log_prior=prior - logsumexp(prior),
        skill_names=[f"skill{b}" for b in range(n_skills)],
        theta=0.0,
    )


def best_of(fn, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.process_time()
        fn()
        times.append(time.process_time() - t0)
    return min(times)


def back_pointer_kernel(model):
    """recognize() in numpy with the stored-score budget at 0: every segment on back-pointers."""
    saved = kernels_module._STORED_BYTES
    kernels_module._STORED_BYTES = 0
    try:
        return recognize(model, decoding="viterbi", kernel="numpy")
    finally:
        kernels_module._STORED_BYTES = saved


_FIRST_CALL = """
import time, numpy as np, scipy.sparse as sp
t0 = time.perf_counter()
from sporadic.imitation import RecognitionModel, recognize
t1 = time.perf_counter()
m = RecognitionModel(log_emission=np.zeros((3, 1)), step_votes=np.full((2, 1), 0.5),
    applicability=np.ones((1, 1)), transitions=[sp.csr_array(np.ones((1, 1)))],
    mean_duration=np.full((1, 1), 2.0), log_prior=np.zeros(1), skill_names=["a"], theta=0.0)
recognize(m, kernel="numba")
print(time.perf_counter() - t1)
"""


def first_call_seconds(cache_dir):
    """Wall seconds of the first recognize(kernel="numba") in a new process (import excluded)."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    out = subprocess.run(
        [sys.executable, "-c", _FIRST_CALL], env=env, capture_output=True, text=True, check=True
    )
    return float(out.stdout.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=10_000)
    ap.add_argument("--skills", type=int, default=5)
    ap.add_argument("--successors", type=int, default=10)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--joint", action="store_true", help="also hmmlearn on S*B states (S=100)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--kernel", default="auto", choices=recognize_module.KERNELS,
        help="RECOGNIZE's kernel for the key=value line (default: numba when installed)",
    )  # fmt: skip
    args = ap.parse_args()
    kernel = resolve_kernel(args.kernel)
    from hmmlearn import _hmmc

    rng = np.random.default_rng(args.seed)
    print(f"# {platform.processor() or platform.machine()}, numpy {np.__version__}")
    print(f"# T={args.steps}, B={args.skills}, ~{args.successors} successors per (state, skill)")
    print(f"# RECOGNIZE kernel: {kernel}")
    if kernel == "numba":
        with tempfile.TemporaryDirectory() as cache:
            cold = first_call_seconds(cache)  # compiles into the empty cache
            warm = first_call_seconds(cache)  # loads what the first process cached
        print(f"# numba kernel, first call in a new process: compile {cold:.2f} s, "
              f"from the cache {warm:.2f} s")
    print(f"{'case':<44} {'time [s]':>10} {'per step [us]':>14}")
    ratios, numpy_ratios = {}, {}
    model_1000 = None
    for n_regions in (100, 1000):
        model = make_model(n_regions, args.skills, args.steps, args.successors, rng)
        if n_regions == 1000:
            model_1000 = model
        dense = sum(model.observation_transition(b).toarray() for b in range(args.skills))
        dense /= dense.sum(axis=1, keepdims=True)
        with np.errstate(divide="ignore"):
            log_a = np.log(dense)
        start = np.ascontiguousarray(np.exp(model.log_prior))
        log_e = np.ascontiguousarray(model.log_emission)
        ours = functools.partial(recognize, model, decoding="viterbi", kernel=kernel)
        # the numpy kernels, timed beside the compiled one (same run, same load)
        numpy_k = functools.partial(recognize, model, decoding="viterbi", kernel="numpy")
        # hmmlearn 0.3's kernel takes probabilities for start and transitions, logs them itself
        ref = functools.partial(_hmmc.viterbi, start, dense, log_e)
        plain = functools.partial(viterbi, np.log(start), log_a, log_e)
        pointers = functools.partial(back_pointer_kernel, model)
        ours()  # compiled (or loaded from the cache) before any timing
        # interleaved, best of each: the machine is shared, this keeps all under the same load
        t_ours = t_ref = t_ptr = t_plain = t_np = np.inf
        if n_regions <= 100:
            for _ in range(args.repeat):
                t_ours = min(t_ours, best_of(ours, 1))
                t_ref = min(t_ref, best_of(ref, 1))
                t_ptr = min(t_ptr, best_of(pointers, 1))
                t_plain = min(t_plain, best_of(plain, 1))
                if kernel != "numpy":
                    t_np = min(t_np, best_of(numpy_k, 1))
        else:  # hmmlearn takes ~20 s here: once, between two halves of ours
            t_ours = best_of(ours, (args.repeat + 1) // 2)
            t_ref = best_of(ref, 1)
            t_plain = best_of(plain, 1)
            t_ours = min(t_ours, best_of(ours, args.repeat // 2))
            if kernel != "numpy":
                t_np = best_of(numpy_k, max(1, args.repeat // 2))
        ratios[n_regions] = t_ref / t_ours
        numpy_ratios[n_regions] = t_ref / t_np
        rows = [
            (f"hmmlearn _hmmc.viterbi, dense S={n_regions}", t_ref),
            (f"recognize(viterbi, {kernel}), S={n_regions} x B={args.skills}", t_ours),
        ]
        for name, t in rows:
            print(f"{name:<44} {t:>10.3f} {t / args.steps * 1e6:>14.1f}")
        print(f"{'  ratio hmmlearn / ours':<44} {ratios[n_regions]:>10.2f}")
        if kernel != "numpy":
            name = f"recognize(viterbi, numpy), S={n_regions}"
            print(f"{name:<44} {t_np:>10.3f} {t_np / args.steps * 1e6:>14.1f}")
            print(f"{'  ratio hmmlearn / numpy kernel':<44} {numpy_ratios[n_regions]:>10.2f}")
            a, b = ours(), numpy_k()
            same = a.transitions == b.transitions and a.log_likelihood == b.log_likelihood
            print(f"{'  numba and numpy kernels: same result':<44} {'yes' if same else 'NO':>10}")
        ref_logprob, ref_path = ref()
        path, logprob = plain()
        nnz = int(np.isfinite(log_a).sum())
        name = f"viterbi(), same HMM as hmmlearn ({nnz / n_regions:.0f}/row)"
        print(f"{name:<44} {t_plain:>10.3f} {t_plain / args.steps * 1e6:>14.1f}")
        print(f"{'  ratio hmmlearn / viterbi()':<44} {t_ref / t_plain:>10.2f}")
        same = np.array_equal(path, ref_path) and abs(logprob - ref_logprob) <= 1e-9 * abs(
            ref_logprob
        )
        print(f"{'  same path and log-probability':<44} {'yes' if same else 'NO':>10}")
        if n_regions <= 100:
            name = f"  same, back-pointer kernel (S={n_regions})"
            print(f"{name:<44} {t_ptr:>10.3f} {t_ptr / args.steps * 1e6:>14.1f}")
            print(f"{'  ratio hmmlearn / back-pointer kernel':<44} {t_ref / t_ptr:>10.2f}")
            a, b = ours(), pointers()
            same = (
                a.transitions == b.transitions
                and a.missing_links == b.missing_links
                and a.log_likelihood == b.log_likelihood
            )
            print(f"{'  same result as ours':<44} {'yes' if same else 'NO':>10}")
        if args.joint and n_regions == 100:
            n_joint = n_regions * args.skills
            joint = rng.random((n_joint, n_joint))
            joint /= joint.sum(axis=1, keepdims=True)
            start_j = np.full(n_joint, 1.0 / n_joint)
            log_ej = rng.normal(size=(args.steps, n_joint))
            t_joint = best_of(functools.partial(_hmmc.viterbi, start_j, joint, log_ej), 1)
            name = f"hmmlearn, dense joint S*B={n_joint}"
            print(f"{name:<44} {t_joint:>10.3f} {t_joint / args.steps * 1e6:>14.1f}")
            print(f"{'  ratio hmmlearn(joint) / ours':<44} {t_joint / t_ours:>10.2f}")
    lin = {}
    for n_obs in (2_500, 5_000, 10_000):
        sub = RecognitionModel(
            log_emission=model_1000.log_emission[:n_obs],
            step_votes=model_1000.step_votes[: n_obs - 1],
            applicability=model_1000.applicability,
            transitions=model_1000.transitions,
            mean_duration=model_1000.mean_duration,
            log_prior=model_1000.log_prior,
            skill_names=model_1000.skill_names,
            theta=0.0,
        )
        run = functools.partial(recognize, sub, decoding="viterbi", kernel=kernel)
        lin[n_obs] = best_of(run, args.repeat)
        name = f"recognize(viterbi, {kernel}), S=1000, T={n_obs}"
        print(f"{name:<44} {lin[n_obs]:>10.3f} {lin[n_obs] / n_obs * 1e6:>14.1f}")
    linear = lin[10_000] / lin[5_000] / 2.0
    print(f"{'  time(10000) / time(5000) / 2':<44} {linear:>10.3f}")
    print(f"{'  time(5000) / time(2500) / 2':<44} {lin[5_000] / lin[2_500] / 2.0:>10.3f}")
    extra = ""
    if kernel != "numpy":
        extra = (
            f" numpy_vs_hmmlearn_100={numpy_ratios[100]:.2f}"
            f" numpy_vs_hmmlearn_1000={numpy_ratios[1000]:.2f}"
        )
    print(
        f"vs_hmmlearn_100={ratios[100]:.2f} vs_hmmlearn_1000={ratios[1000]:.2f} "
        f"linear_T={linear:.3f} kernel={kernel}{extra}"
    )


if __name__ == "__main__":
    main()
