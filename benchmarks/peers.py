"""Against what a user would pick instead: PPO, SAC, BC and BCO on the same task (issue 15).

Run (many CPU-hours at the full budgets; resumable -- rerun the same command and every
trial goes on from its last checkpoint; ``--report`` only reads what is there):

    OPENBLAS_NUM_THREADS=1 MUJOCO_GL=egl nice -n 19 .venv/bin/python benchmarks/peers.py \\
        --first-seed 3000

Needs the ``peers`` extra (``pip install torch==2.13.0 -e '.[peers]'``) for the deep-RL arms.
One sweep of the registered experiment ``peers`` (:mod:`sporadic.experiments.peers`) over
``--seeds`` seeds and its arms, every trial at once on a local process pool (``--workers``;
at ``nice`` they share the idle CPU, and every arm's seeds advance together):

* ``ppo_sparse``, ``ppo_shaped`` -- SB3 PPO, default hyperparameters, ``--ppo-steps``
  control steps, sparse reward or the env's potential-based shaping;
* ``sac_shaped`` -- SB3 SAC with shaping, ``--sac-steps``;
* ``bc1``, ``bc10``, ``bc100`` -- behavioural cloning of 1 / 10 / 100 scripted
  demonstrations with the demonstrator's own perception and commands (exploration 0);
* ``bco1x``, ``bco10x`` -- BCO(0): inverse dynamics from 2,000 / 20,000 s of own random
  exploration, labels the one observed demonstration, cloned.

Each is tested with the guided experiment's test (20 fresh starts with a ball in view,
60 s, ball onto the platform); deep RL every ``--eval-every`` steps and at ``--eval-at``
(default 14,130 steps, the guided learner's 1,413 s). A smaller ``--ppo-steps`` /
``--sac-steps`` is a trial of its own; a later run with a larger budget goes on from its
checkpoint. Against the guided and unguided arms of ``benchmarks/guided.py`` (``--guided``:
its sweep directory, or ``benchmarks/data/guided-3000.json``, the per-seed times of the
guided arm on seeds 3000-3019 recorded from ``docs/results.md``: the default).
``--report --record FILE`` keeps the peers' curves in a JSON file, ``--curves FILE`` reports
from one (``benchmarks/data/peers-3000.json``) when the run directories are gone.

Time to 80 % success: Kaplan-Meier median over seeds (:mod:`sporadic.experiments.censored`),
a run that never reached 80 % censored at the experience it had (an unfinished run at what
it has done so far). Each ratio ``exploration_ratio_X`` is the lower end of the peer's median
over the upper end of the guided learner's -- a bound (``>=``) -- and is printed ``>=cap/...``
the same way when the peer never reached 80 %.

Throughput (``--throughput``): control steps per second of raw ``World.step``, of the
gymnasium env, and of SB3's PPO and SAC learning on 1 env and on 2 (``SubprocVecEnv``, 2
processes), measured in one run.

The last line is ``exploration_ratio_ppo=... exploration_ratio_sac=...
exploration_ratio_bco=... bc1_success=... bc10_success=...
best_peer_success_at_guided_budget=...``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from collections.abc import Sequence
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402

from sporadic.experiments import peers as P  # noqa: E402
from sporadic.experiments.censored import ratio_bound, time_to_goal  # noqa: E402
from sporadic.experiments.registry import sweep_experiment  # noqa: E402
from sporadic.report.fig_learning import curve_on_grid, mean_band  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
DEEP = ("ppo_sparse", "ppo_shaped", "sac_shaped")
AT_BUDGET_SLACK = 1.5
"""best_peer_success_at_guided_budget: a peer's test counts for the guided budget up to
1.5 times it (PPO's first test past 14,130 steps comes at 14,336, whole rollouts; BCO's
smaller budget is 2,000 s)."""
GUIDED_BUDGET_STEPS = 14_130
"""The guided learner's KM median time to 80 % on seeds 3000-3019 (1,413 s) in control
steps: deep RL is tested there too (``--eval-at``), which every 5x10^4 steps would miss."""
LABELS = {
    "guided": "guided (ours)", "unguided": "unguided (ours)",
    "ppo_sparse": "PPO, sparse", "ppo_shaped": "PPO, shaped", "sac_shaped": "SAC, shaped",
    "bc1": "BC, 1 demo", "bc10": "BC, 10 demos", "bc100": "BC, 100 demos",
    "bco1x": "BCO, 1x budget", "bco10x": "BCO, 10x budget",
}
COLOURS = {
    "guided": "#1b9e77", "unguided": "#d95f02", "ppo_sparse": "#7570b3",
    "ppo_shaped": "#e7298a", "sac_shaped": "#66a61e", "bc1": "#a6761d", "bc10": "#a6761d",
    "bc100": "#a6761d", "bco1x": "#666666", "bco10x": "#666666",
}


def run(args: argparse.Namespace) -> None:
    """Every trial in its own process, ``--workers`` at once (a trial resumes its checkpoint)."""
    import multiprocessing as mp

    out = Path(args.out)
    ctx = mp.get_context("spawn")
    procs = []
    for cond, seed in trial_order(args.conditions, args.first_seed, args.seeds, args.order):
        p = ctx.Process(target=_one, args=(cond, seed, args.ppo_steps, args.sac_steps,
                                              args.eval_every, parse_steps(args.eval_at),
                                              str(out / "sweep")))
        p.start()
        procs.append((cond, seed, p))
        while len([q for q in procs if q[2].is_alive()]) >= args.workers:
            time.sleep(5)
    for cond, seed, p in procs:
        p.join()
        if p.exitcode:
            print(f"{cond} seed {seed}: exit code {p.exitcode}")


def trial_order(conditions: str, first_seed: int, n_seeds: int,
                order: str = "arm") -> list[tuple[str, int]]:
    """The (condition, seed) trials in the order they are started.

    ``order="arm"``: every seed of the first arm, then of the next (``--conditions``'
    order); ``"seed"``: the first seed of every arm, then the second, ... -- so that a
    sweep stopped early has one seed of each arm rather than all seeds of a few.
    """
    conds = [c for c in conditions.split(",") if c]
    unknown = [c for c in conds if c not in P.CONDITIONS]
    if unknown or not conds:
        raise SystemExit(f"--conditions: unknown {unknown or conditions!r}; "
                         f"choose from {','.join(P.CONDITIONS)}")
    if n_seeds < 1 or first_seed < 0:
        raise SystemExit(f"--seeds must be >= 1 and --first-seed >= 0; got {n_seeds}, "
                         f"{first_seed}")
    seeds = range(first_seed, first_seed + n_seeds)
    if order == "seed":
        return [(c, s) for s in seeds for c in conds]
    if order == "arm":
        return [(c, s) for c in conds for s in seeds]
    raise SystemExit(f"--order must be 'arm' or 'seed'; got {order!r}")


def _config(cond: str, ppo_steps: int, sac_steps: int, eval_every: int,
            eval_at: tuple[int, ...] = ()) -> P.PeersConfig:
    """The base config of an arm (part of the trial's id and directory).

    Only the deep-RL arms get the budget and the test schedule: BC and BCO do not use
    them, so their trials are the same whatever ``--ppo-steps`` says.
    """
    if cond not in DEEP:
        return P.PeersConfig()
    steps = sac_steps if cond.startswith("sac") else ppo_steps
    return P.PeersConfig(steps=steps, eval_every=eval_every, eval_at=tuple(eval_at))


def parse_steps(text: str) -> tuple[int, ...]:
    """``"14130,19560"`` -> ``(14130, 19560)`` (``""``: none)."""
    try:
        return tuple(int(float(k)) for k in text.split(",") if k.strip())
    except ValueError as err:
        raise SystemExit(f"--eval-at takes step counts separated by commas; got {text!r}"
                         ) from err


def _one(cond: str, seed: int, ppo_steps: int, sac_steps: int, eval_every: int,
         eval_at: tuple[int, ...], sweep_dir: str) -> None:
    # a sweep directory per trial: a sweep holds its directory's lock while it runs, so
    # trials running at once (--workers > 1) cannot share one
    cfg = _config(cond, ppo_steps, sac_steps, eval_every, eval_at)
    sweep_experiment("peers", cfg, [seed], Path(sweep_dir) / f"{cond}-s{seed}",
                     conditions=[cond], backend="serial", progress=False, console=False)


def _guided_rows(sources: Sequence[str | Path]) -> dict[str, list[dict]]:
    """The guided / unguided trials, by condition: from sweep directories of
    ``benchmarks/guided.py`` (metrics with curves) or recorded JSON files
    (``benchmarks/data/guided-3000.json``: per seed the time to 80 % or the censoring time
    and the final success, no curve). A (condition, seed) given twice is taken once (the
    first source that has it)."""
    from sporadic.experiments.sweep import load_records

    rows: dict[str, list[dict]] = {}
    seen: set[tuple[str, int]] = set()
    for src in sources:
        src = Path(src)
        if src.is_file():
            recs = [({k: v for k, v in t.items() if k not in ("condition", "seed")},
                     t["condition"], int(t["seed"]))
                    for t in json.loads(src.read_text())["trials"]]
        elif src.is_dir():
            recs = [(r["metrics"], r["trial"]["condition"], int(r["trial"]["seed"]))
                    for r in load_records(src).records]
        else:
            print(f"--guided {src}: not there (skipped)")
            continue
        for metrics, cond, seed in recs:
            if (cond, seed) not in seen:
                seen.add((cond, seed))
                rows.setdefault(cond, []).append({**metrics, "seed": seed})
    return rows


def first_test_at(curve: Sequence[dict], budget: float, slack: float = AT_BUDGET_SLACK
                  ) -> tuple[float, float]:
    """(seconds, success) of the test that stands for ``budget`` s of experience.

    The first test at or past ``budget`` up to ``slack`` times it (the peer gets that much
    more experience than the guided learner's budget, never less); without one, the last
    test before ``budget``.
    """
    after = [p for p in curve if budget - 1e-9 <= p["seconds"] <= slack * budget]
    if after:
        return after[0]["seconds"], after[0]["success"]
    before = [p for p in curve if p["seconds"] <= budget]
    p = before[-1] if before else curve[0]
    return p["seconds"], p["success"]


def bco_curves(runs_1x: Sequence[dict], runs_10x: Sequence[dict]) -> list[dict]:
    """BCO as one learner per seed: its tests at both exploration budgets as one curve."""
    by_seed: dict[int, list[dict]] = {}
    for r in (*runs_1x, *runs_10x):
        by_seed.setdefault(r["config"]["seed"], []).extend(r["curve"])
    return [{"config": {"seed": s}, "partial": False,
             "curve": sorted(c, key=lambda p: p["seconds"])} for s, c in sorted(by_seed.items())]


def seed_ranges(seeds: list[int]) -> str:
    """``[0, 1, 2, 5]`` -> ``"0-2,5"``."""
    out: list[str] = []
    for s in sorted(set(seeds)):
        if out and out[-1].split("-")[-1] == str(s - 1):
            out[-1] = f"{out[-1].split('-')[0]}-{s}"
        else:
            out.append(str(s))
    return ",".join(out)


def _times(curves: list[dict], cap: float | None = None) -> tuple[list[float], list[bool]]:
    """Per run: seconds to 80 % (reached) or the experience it had (censored)."""
    t, r = [], []
    for c in curves:
        s = P.seconds_to_goal(c["curve"])
        t.append(s if math.isfinite(s) else c["curve"][-1]["seconds"])
        r.append(math.isfinite(s))
    return t, r


def _band(curves: list[list[dict]], grid: np.ndarray,
          hold_to: float | None = None) -> tuple[np.ndarray, ...]:
    """Mean and 95 % band over runs, on the grid up to the shortest run's last point.

    ``hold_to``: finished runs (ours, stopped at 80 % or at the cap) hold their last value
    to there, as in the guided learning-curve figure.
    """
    last = hold_to if hold_to is not None else min(c[-1]["seconds"] for c in curves)
    g = np.union1d(grid[grid <= last + 1e-9], [last])
    vals = np.array([curve_on_grid(c, g) for c in curves])
    return (g, *mean_band(vals))


def report(args: argparse.Namespace) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    peers = P.load_curves(args.curves or Path(args.out) / "sweep")
    if args.record:
        Path(args.record).parent.mkdir(parents=True, exist_ok=True)
        Path(args.record).write_text(json.dumps(peers, indent=None, separators=(",", ":"))
                                     + "\n")
        print(f"record: {args.record} (the curves of every peer trial read)")
    by_cond: dict[str, list[dict]] = {}
    for runs in peers.values():
        for r in runs:
            cfg = r["config"]
            cond = {"bc": f"bc{cfg['n_demos']}",
                    "bco": "bco1x" if cfg["bco_seconds"] <= P.GUIDED_SECONDS else "bco10x"
                    }.get(cfg["peer"], cfg["peer"])
            by_cond.setdefault(cond, []).append(r)
    g = _guided_rows(args.guided)
    km: dict = {}
    print(f"{'arm':<14} {'runs':>5} {'experience s (min-max)':>24} {'final success':>22} "
          f"{'KM median s to 80 % [95 % CI]':>44}")
    for cond in ("guided", "unguided"):
        rs = g.get(cond, [])
        if not rs:
            continue
        t = [float(r["seconds_to_goal"] if r["reached"] else r["seconds_censored"]) for r in rs]
        km[cond] = time_to_goal(t, [bool(r["reached"]) for r in rs])
        fs = [float(r["final_success"] if "final_success" in r else r["success"]) for r in rs]
        print(f"{cond:<14} {len(rs):>5} {min(t):>11,.0f}-{max(t):<11,.0f} "
              f"{np.mean(fs):>10.2f} ({min(fs):.2f}-{max(fs):.2f}) {str(km[cond]):>44}"
              f"  seeds {seed_ranges([r['seed'] for r in rs])}")
    if by_cond.get("bco1x") or by_cond.get("bco10x"):
        # BCO as one learner: a seed that failed at both budgets is censored at the larger
        km["bco"] = time_to_goal(*_times(bco_curves(by_cond.get("bco1x", []),
                                                    by_cond.get("bco10x", []))))
    for cond in P.CONDITIONS:
        rs = by_cond.get(cond, [])
        if not rs:
            continue
        t, r = _times(rs)
        if not cond.startswith("bc") or cond.startswith("bco"):
            km[cond] = time_to_goal(t, r)  # BC has no experience axis: its success only
        fs = [c["curve"][-1]["success"] for c in rs]
        exp = [c["curve"][-1]["seconds"] for c in rs]
        part = sum(c["partial"] for c in rs)
        print(f"{cond:<14} {len(rs):>5} {min(exp):>11,.0f}-{max(exp):<11,.0f} "
              f"{np.mean(fs):>10.2f} ({min(fs):.2f}-{max(fs):.2f}) "
              f"{str(km.get(cond, 'n/a')):>44}  seeds "
              f"{seed_ranges([c['config']['seed'] for c in rs])}"
              + (f"  ({part} unfinished)" if part else ""))

    if "bco" in km:
        print(f"{'bco (pooled)':<14} {km['bco'].n:>5} {'':>24} {'':>22} {str(km['bco']):>44}"
              "  (per seed both budgets: censored at the larger one if neither reached 80 %)")

    # the figure: success against own experience, log axis, 95 % bands over seeds
    fig, ax = plt.subplots(figsize=(8, 5))
    grid = np.logspace(1, 6, 400)
    curves = {c: [r["curve"] for r in rs] for c, rs in by_cond.items()}
    for cond in ("guided", "unguided"):
        if g.get(cond) and all("curve" in r for r in g[cond]):
            curves[cond] = [[{"seconds": p["seconds"], "success": p["success"]}
                             for p in r["curve"]] for r in g[cond]]
        elif g.get(cond) and km[cond].reached_median:
            # recorded times only: the KM median to 80 % with its 95 % interval
            k = km[cond]
            ax.errorbar([k.median], [0.8], xerr=[[k.median - k.low],
                                                 [(k.high if math.isfinite(k.high)
                                                   else 2 * k.median) - k.median]],
                        fmt="*", ms=12, color=COLOURS[cond], capsize=4,
                        label=f"{LABELS[cond]}: KM median s to 80 % [95 % CI] (n={k.n})")
    for cond, cs in curves.items():
        if cond.startswith("bc") and not cond.startswith("bco"):
            continue
        if cond.startswith("bco"):
            x = cs[0][-1]["seconds"]
            m, lo, hi = mean_band(np.array([[c[-1]["success"]] for c in cs]))
            ax.errorbar([x], m, yerr=[m - lo, hi - m], fmt="s", color=COLOURS[cond],
                        capsize=3, label=f"{LABELS[cond]} (n={len(cs)})",
                        mfc="none" if cond == "bco1x" else COLOURS[cond])
            continue
        gx, m, lo, hi = _band(cs, grid, hold_to=args.guided_cap if cond in ("guided", "unguided")
                              else None)
        ax.plot(gx, m, color=COLOURS[cond], label=f"{LABELS[cond]} (n={len(cs)})")
        ax.fill_between(gx, lo, hi, color=COLOURS[cond], alpha=0.15)
    for k, cond in enumerate(("bc1", "bc10", "bc100")):
        if cond in by_cond:
            vals = np.array([[c["curve"][-1]["success"]] for c in by_cond[cond]])
            m, lo, hi = mean_band(vals)
            x = 12.0 * (1.6 ** k)
            ax.errorbar([x], m, yerr=[m - lo, hi - m], fmt=["o", "^", "D"][k],
                        color=COLOURS[cond], capsize=3, label=f"{LABELS[cond]} (at 0 s)")
    ax.set_xscale("log")
    most = max([p["seconds"] for cs in curves.values() for c in cs for p in c]
               + [args.guided_cap])
    ax.set_xlim(10, 1.5 * most)
    ax.set_ylim(-0.02, 1.02)
    ax.axhline(0.8, color="k", lw=0.6, ls=":")
    ax.set_xlabel("simulated seconds of own experience (BC: none, drawn at the left edge)")
    ax.set_ylabel("task success (20 test episodes)")
    ax.set_title("Ball onto the platform: ours against PPO, SAC, BC, BCO")
    ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    Path(args.figure).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.figure, dpi=120)
    print(f"figure: {args.figure}")

    def ratio(conds: tuple[str, ...]) -> str:
        have = [c for c in conds if c in km]
        if "guided" not in km or not have:
            return "nan"
        best = min((ratio_bound(km[c], km["guided"]), c) for c in have)
        return f">={best[0]:.1f}"

    budget = km["guided"].median if "guided" in km else P.GUIDED_SECONDS
    at_budget = {}
    for cond, cs in curves.items():
        if cond in ("guided", "unguided"):
            continue
        pts = [first_test_at(c, budget) for c in cs]
        if cond.startswith("bco") and min(x for x, _ in pts) > AT_BUDGET_SLACK * budget:
            continue  # BCO's larger budget: not a test at the guided budget
        at_budget[cond] = (float(np.mean([y for _, y in pts])), min(x for x, _ in pts),
                           max(x for x, _ in pts))
    print(f"at the guided learner's budget ({budget:,.0f} s; a peer's first test at or past "
          f"it, up to {AT_BUDGET_SLACK:g}x; BC at 0 s):")
    for cond, (m, lo, hi) in at_budget.items():
        print(f"  {cond:<12} mean success {m:.2f} (tests at {lo:,.0f}-{hi:,.0f} s)")
    best = max(((c, v[0]) for c, v in at_budget.items()), key=lambda kv: kv[1],
               default=("none", float("nan")))
    print(f"best peer at the guided learner's budget: {best[0]} {best[1]:.2f}")

    def bc(n: int) -> str:
        c = by_cond.get(f"bc{n}")
        return "nan" if not c else f"{np.mean([r['curve'][-1]['success'] for r in c]):.2f}"

    print(f"exploration_ratio_ppo={ratio(('ppo_sparse', 'ppo_shaped'))} "
          f"exploration_ratio_sac={ratio(('sac_shaped',))} "
          f"exploration_ratio_bco={ratio(('bco',))} bc1_success={bc(1)} "
          f"bc10_success={bc(10)} best_peer_success_at_guided_budget={best[1]:.2f}")


def _cpu_seconds(pids: Sequence[int] = ()) -> float:
    """CPU seconds of this process and of the live processes ``pids`` (Linux ``/proc``)."""
    total = time.process_time()
    tick = os.sysconf("SC_CLK_TCK")
    for pid in pids:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        total += (int(fields[11]) + int(fields[12])) / tick  # utime, stime
    return total


def throughput(seconds: float = 10.0) -> None:
    """Control steps per second: World.step, the env, SB3 PPO / SAC on 1 and 2 envs.

    Each rate both per wall-clock second and per CPU second (this process and, for the
    ``SubprocVecEnv`` rows, its env processes): on a shared machine the wall clock also
    measures the other jobs, the CPU time does not.
    """
    import stable_baselines3 as sb3
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    from sporadic.world import World

    def rate(fn, unit_steps: int, pids: Sequence[int] = ()) -> tuple[float, float]:
        n, t0, c0 = 0, time.perf_counter(), _cpu_seconds(pids)
        while time.perf_counter() - t0 < seconds:
            fn()
            n += unit_steps
        return n / (time.perf_counter() - t0), n / (_cpu_seconds(pids) - c0)

    w = World()
    w.reset(seed=0)
    cmd = np.array([[0.3, 0.5, 1.0, 0.0]])
    out = {"world_step": rate(lambda: w.step(cmd), 1)}
    env = P.make_env(1.0)
    env.reset(seed=0)
    a = env.action_space.sample()

    def env_step() -> None:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()

    out["env_step"] = rate(env_step, 1)
    for name, algo, n_env, chunk in (("ppo_1env", sb3.PPO, 1, 2048), ("ppo_2env", sb3.PPO, 2, 2048),
                                     ("sac_1env", sb3.SAC, 1, 200), ("sac_2env", sb3.SAC, 2, 200)):
        venv = make_vec_env(lambda: P.make_env(1.0), n_envs=n_env, seed=0,
                            vec_env_cls=SubprocVecEnv if n_env > 1 else None)
        pids = [q.pid for q in getattr(venv, "processes", [])]
        kw = {"n_steps": 2048 // n_env} if algo is sb3.PPO else {"learning_starts": 100}
        model = algo("MlpPolicy", venv, seed=0, device="cpu", **kw)
        model.learn(chunk)  # warm up (SAC: past learning_starts)
        out[name] = rate(lambda m=model, c=chunk: m.learn(c, reset_num_timesteps=False), chunk,
                         pids)
        venv.close()
    raw = out["world_step"]
    print(f"throughput (control steps per wall s and per CPU s, {seconds:.0f} s each; "
          f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())} at the end):")
    print(f"  {'':<10} {'/wall s':>8} {'x World':>8} {'/CPU s':>8} {'x World':>8}")
    for k, (v, c) in out.items():
        print(f"  {k:<10} {v:8.0f} {v / raw[0]:8.2f} {c:8.0f} {c / raw[1]:8.2f}")
    print("throughput_" + " throughput_".join(f"{k}={v:.0f}" for k, (v, _) in out.items()))
    print("throughput_cpu_" + " throughput_cpu_".join(f"{k}={c:.0f}" for k, (_, c) in
                                                      out.items()))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=3, help="seeds per arm")
    ap.add_argument("--first-seed", type=int, default=0, help="first seed of every arm")
    ap.add_argument("--order", choices=("arm", "seed"), default="arm",
                    help="start all seeds of an arm before the next arm (arm), or one seed "
                         "of every arm before the next seed (seed)")
    ap.add_argument("--ppo-steps", type=int, default=1_000_000)
    ap.add_argument("--sac-steps", type=int, default=200_000)
    ap.add_argument("--eval-every", type=int, default=50_000)
    ap.add_argument("--eval-at", default=str(GUIDED_BUDGET_STEPS),
                    help="deep RL: further tests at these step counts (comma-separated; "
                         "default: the guided learner's KM median on fresh seeds, 1,413 s)")
    ap.add_argument("--workers", type=int, default=9, help="trials at once")
    ap.add_argument("--conditions", default=",".join(P.CONDITIONS))
    ap.add_argument("--out", default=str(REPO / "runs" / "bench-peers"))
    ap.add_argument("--guided", action="append",
                    help="the guided / unguided arms: a sweep directory of benchmarks/guided.py "
                         "or a recorded JSON of its per-seed times; repeat to add (default: "
                         "benchmarks/data/guided-3000.json and runs/bench-guided-3000/sweep)")
    ap.add_argument("--curves", default=None,
                    help="--report: the peers' curves from this recorded JSON (--record) "
                         "instead of OUT/sweep")
    ap.add_argument("--record", default=None,
                    help="--report: also write the peers' curves it read to this JSON")
    ap.add_argument("--guided-cap", type=float, default=4000.0,
                    help="the guided sweep's budget (its curves hold to there)")
    ap.add_argument("--report", action="store_true", help="only report what is there")
    ap.add_argument("--throughput", action="store_true", help="measure steps per second")
    ap.add_argument("--figure", default=str(REPO / "docs" / "figures" / "peers.png"))
    args = ap.parse_args()
    if not args.guided:
        args.guided = [str(REPO / "benchmarks" / "data" / "guided-3000.json"),
                       str(REPO / "runs" / "bench-guided-3000" / "sweep")]
    if args.throughput:
        throughput()  # only the throughput: no sweep, no report
        return
    if not args.report:
        run(args)
    report(args)


if __name__ == "__main__":
    main()
