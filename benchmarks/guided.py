"""Guided against unguided exploration: how much exploration the hints of RECOGNIZE save.

Run (about 40 min on 2 idle cores; resumable -- rerun the same command to finish a stopped
sweep):

    OPENBLAS_NUM_THREADS=1 MUJOCO_GL=egl .venv/bin/python benchmarks/guided.py --seeds 20

One sweep of the registered experiment ``guided`` (:mod:`sporadic.experiments.guided`) over
``--seeds`` seeds and its four conditions, on a local process pool:

* ``guided`` -- the imitator observes one demonstration, RECOGNIZE's missing link gives the
  exploration goal (``h_b``) and the start condition; it explores there over all actuators,
  learns the lift with the skill pipeline, adds it to its SMDP with Gamma credited, practises
  and is tested (20 episodes) after every new fit, until its task success is >= 80 % or the
  budget of exploration is spent;
* ``guided_no_credit`` -- the same without crediting Gamma (the ablation);
* ``unguided`` -- no hints: tries start along its own strategy's trajectories, and only a
  delivery onto the platform tells a good trace from a bad one;
* ``two_gaps`` -- a demonstrator that lifts and then turns away with the ball held up: are
  both sub-gaps found (epsilon-homogeneous runs inside the missing link, each overlapping
  the true manoeuvre by half or more) and is each explored into a skill that reaches its
  own goal?

Exploration spent is simulated seconds (reaching start situations, resting, acting and
practising) and recorded traces. A trial that did not reach the goal within the budget is
censored at what it spent: the mean over all trials is then a lower bound (printed ">=").
The time to 80 % is estimated by Kaplan-Meier (:mod:`sporadic.experiments.censored`:
median with its 95 % interval); the ratio unguided / guided is stated as a bound only, the
lower end of the unguided median over the upper end of the guided one (a ratio of two
censored means bounds nothing). The learning-curve figure (mean task success against
exploration spent, 95 % bands over seeds) is written to ``--figure``.

The guided success is the task success after learning over 20 fresh test episodes (not
the test that stopped the loop). When no unguided trace ever delivered a ball, the rule of
three bounds the expected exploration the unguided learner needs before it can learn
anything (two delivering traces) at 95 % confidence: ``ratio_bound_rule_of_three``.

``--first-seed`` moves the seed range (seeds 0-19 were those the design was developed on;
3000-3019 were never used while developing it).

The last line is ``exploration_ratio=... guided_success=... two_gaps_found=...
ratio_bound_rule_of_three=... guided_km_median=...``; ``exploration_ratio`` is the
Kaplan-Meier bound above.
"""

from __future__ import annotations

import argparse
import math
import os
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
from scipy import stats  # noqa: E402

from sporadic.experiments.censored import ratio_bound, time_to_goal  # noqa: E402
from sporadic.experiments.guided import CONDITIONS, GuidedConfig  # noqa: E402
from sporadic.experiments.paper import train_imitator  # noqa: E402
from sporadic.experiments.registry import run_experiment, sweep_experiment  # noqa: E402
from sporadic.report.fig_learning import plot_learning_curves  # noqa: E402

REPO = Path(__file__).resolve().parents[1]


def mean_ci(values: list[float]) -> tuple[float, float, float]:
    """Mean and t-based 95 % confidence interval of the mean."""
    v = np.asarray(values, dtype=float)
    m = float(v.mean())
    if v.size < 2:
        return m, m, m
    half = float(stats.t.ppf(0.975, v.size - 1) * v.std(ddof=1) / math.sqrt(v.size))
    return m, m - half, m + half


def spent(rows: list[dict], key: str, cap_key: str) -> tuple[list[float], int]:
    """Exploration spent until the goal per trial, censored ones at what they spent."""
    out, censored = [], 0
    for r in rows:
        if r["reached"]:
            out.append(float(r[key]))
        else:
            out.append(float(r[cap_key]))
            censored += 1
    return out, censored


def fmt(m: float, lo: float, hi: float, censored: int, unit: str = "") -> str:
    ge = ">= " if censored else ""
    return f"{ge}{m:8.0f}{unit}  [{lo:7.0f}, {hi:7.0f}]" + (f"  ({censored} censored)" if censored
                                                            else "")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=20, help="seeds per condition")
    ap.add_argument("--first-seed", type=int, default=0, help="first seed of the range")
    ap.add_argument("--budget", type=float, default=4000.0,
                    help="cap on the exploration spent per trial (simulated s)")
    ap.add_argument("--workers", type=int, default=2, help="worker processes")
    ap.add_argument("--out", default=str(REPO / "runs" / "bench-guided"), help="sweep directory")
    ap.add_argument("--figure", default=str(REPO / "docs" / "figures" / "learning_curve.png"))
    ap.add_argument("--conditions", default=",".join(CONDITIONS))
    ap.add_argument("--no-video", action="store_true", help="skip the video of one delivery")
    args = ap.parse_args()

    out = Path(args.out)
    cache = out / "cache"
    cache.mkdir(parents=True, exist_ok=True)
    config = GuidedConfig(budget=args.budget, cache_dir=str(cache))
    t0 = time.perf_counter()
    train_imitator(config.paper(), cache_dir=cache)  # once, before the workers need it
    conditions = [c for c in args.conditions.split(",") if c]
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    result = sweep_experiment("guided", config, seeds, out / "sweep",
                              conditions=conditions, n_workers=args.workers, progress=False,
                              console=False)
    wall = time.perf_counter() - t0
    rows: dict[str, list[dict]] = {c: [] for c in conditions}
    for rec in result.records:
        rows[rec["trial"]["condition"]].append(rec["metrics"])

    print(f"guided exploration: {args.seeds} seeds ({seeds.start}-{seeds.stop - 1}) x "
          f"{len(conditions)} conditions, budget "
          f"{args.budget:.0f} simulated s, {wall / 60:.1f} min wall "
          f"({result.n_run} trials run, {result.n_skipped} resumed)\n")
    print(f"{'condition':<18} {'reached':>8} {'exploration s to 80 % (mean, 95% CI)':>44} "
          f"{'traces to 80 %':>30} {'final success':>14}")
    means: dict[str, tuple[float, int]] = {}
    success: dict[str, float] = {}
    km: dict = {}
    for c in ("guided", "guided_no_credit", "unguided"):
        if c not in rows or not rows[c]:
            continue
        rs = rows[c]
        sec, cs = spent(rs, "seconds_to_goal", "seconds_censored")
        tr, ct = spent(rs, "traces_to_goal", "traces_spent")
        ms, mt = mean_ci(sec), mean_ci(tr)
        # the success after learning, on fresh starts (the loop stops on a lucky test)
        succ = float(np.mean([r.get("final_success", r["success"]) for r in rs]))
        reached = sum(bool(r["reached"]) for r in rs)
        means[c] = (ms[0], cs)
        success[c] = succ
        km[c] = time_to_goal(sec, [bool(r["reached"]) for r in rs])
        print(f"{c:<18} {reached:>4}/{len(rs):<3} {fmt(*ms, cs):>44} {fmt(*mt, ct):>30} "
              f"{succ:>14.2f}")
    print("\nKaplan-Meier median exploration s to 80 % [95 % CI]:")
    for c, est in km.items():
        print(f"  {c:<18} {est}")
    ratio = float("nan")
    if "guided" in km and "unguided" in km:
        ratio = ratio_bound(km["unguided"], km["guided"])
        print(f"exploration ratio unguided / guided (KM medians): >= {ratio:.1f} "
              f"(lower end of the unguided median {km['unguided'].low:.0f} s over the upper "
              f"end of the guided one {km['guided'].high:.0f} s; both intervals hold with "
              f">= 90 %)")
    bound = float("nan")
    if rows.get("unguided") and "guided" in means:
        # the unguided learner needs at least two traces with a delivery before it can
        # learn anything (learn_unguided_skill); with none in all its exploration, the rule
        # of three bounds the rate of such traces at 95 % confidence
        ru = rows["unguided"]
        events = sum(int(r.get("n_events", 0)) for r in ru)
        total = sum(float(r["seconds_censored"]) for r in ru)
        print(f"unguided: {events} traces with a delivery in {total:.0f} simulated s of "
              f"exploration over {len(ru)} seeds")
        if events == 0:
            bound = (2 * total / 3.0) / km["guided"].high
            print(f"  rule of three: expected time to its first two deliveries >= "
                  f"{2 * total / 3:.0f} s (95 %), i.e. >= {bound:.1f} x the upper end of the "
                  f"guided KM median")
    if "guided_no_credit" in means and "guided" in means:
        print(f"ablation: crediting Gamma -> {means['guided'][0]:.0f} s, without -> "
              f"{means['guided_no_credit'][0]:.0f} s; success {success['guided']:.2f} vs "
              f"{success['guided_no_credit']:.2f}")
    found = float("nan")
    if rows.get("two_gaps"):
        rs = rows["two_gaps"]
        found = float(np.mean([bool(r["two_gaps_found"]) for r in rs]))
        both = float(np.mean([bool(r["both_explored"]) for r in rs]))
        g1 = float(np.mean([bool(r["gap1_learned"]) for r in rs]))
        print(f"two gaps: both sub-gaps found in {found:.2f} of the seeds; lift learned "
              f"{g1:.2f}; both explored into skills that reach their goals {both:.2f}")

    curves = {c: [r["curve"] for r in rows[c]] for c in ("guided", "guided_no_credit", "unguided")
              if rows.get(c)}
    if curves:
        fig = plot_learning_curves(curves, args.figure, cap=args.budget)
        print(f"figure: {fig}")
    if not args.no_video and "guided" in conditions:
        vcfg = GuidedConfig(seed=0, budget=args.budget, cache_dir=str(cache), video=True)
        m = run_experiment("guided", vcfg, out / "video-run", console=False)
        print(f"video: {out / 'video-run' / 'video' / m.get('video', '(not reached)')}")
    gs = success.get("guided", float("nan"))
    gm = km["guided"].median if "guided" in km else float("nan")
    print(f"exploration_ratio=>={ratio:.1f} guided_success={gs:.2f} "
          f"two_gaps_found={found:.2f} ratio_bound_rule_of_three=>={bound:.1f} "
          f"guided_km_median={gm:.0f}")


if __name__ == "__main__":
    main()
