"""Society benchmark: diffusion over seeds and arms, and the society's speed (issue 14).

Diffusion: one society per (arm, seed), run as the sweep ``sporadic sweep society`` into
``OUT`` (``--workers`` at once; finished trials are kept and an unfinished society resumes
from its last checkpoint: run the same command again after a kill and it goes on); f(t)
with 95 % bands per arm in ``--figure``; ``f_end``, attribution and the depth ratio are
means over seeds; ``t50`` and ``t8of9`` are Kaplan-Meier medians over seeds (a seed that
never got there is censored at the horizon; ``inf`` when fewer than half got there).

Speed, in one process: a society of N robots (default 10 and 20, arm ``society``) lives
``--warmup`` simulated s, then ``--speed-seconds`` more are timed, recording the actuator
controls of every control step; raw ``mujoco.mj_step(model, data, nstep=50)`` then replays
those controls from the same state on the same model. Times are CPU seconds of this process
(``time.process_time``: on a shared machine the wall clock measures the other jobs), the two
loops alternating in ``--chunks`` chunks so that both see the same machine. ``overhead_ratio``
= society / raw at N = 10; ``rtf_N`` = simulated s per CPU s of the whole society; where the
time goes per part (:attr:`sporadic.society.Society.wall`).

    OPENBLAS_NUM_THREADS=1 python benchmarks/society.py --seeds 101 102 103 104 105 --workers 2 \\
        --n 10 --horizon 14400 --out runs/bench-society

Seeds: 0-100 are development seeds (the society's options were chosen watching 0 and 100);
report on 101 onwards (docs/results.md, "A society").

Ends with ``t50=... t8of9=... f_end=... f_end_alone=... f_end_teacher_leaves=...
attribution=... depth2_success_ratio=... overhead_ratio=... rtf_10=... rtf_20=...``
(``nan`` for what was not run or not reached).
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import mujoco
import numpy as np

from sporadic.experiments.censored import time_to_goal
from sporadic.experiments.registry import sweep_experiment
from sporadic.experiments.society import ARMS, SocietyConfig, _kind, build_society
from sporadic.report.fig_diffusion import plot_diffusion


def _fmt(v) -> str:
    return "nan" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.3g}"


def diffusion(args) -> dict[str, list[dict]]:
    """One society per (arm, seed) through the resumable sweep; the metrics per arm."""
    base = SocietyConfig(n_robots=args.n, horizon=args.horizon, cache_dir=str(args.cache_dir),
                         approach_ball_traces=args.traces, life_seconds=args.life)
    # the learners' kind is trained once, before the workers start (they read the cache)
    _kind(base, Path(args.cache_dir))
    t = time.perf_counter()
    res = sweep_experiment("society", base, args.seeds, Path(args.out), conditions=args.arms,
                           n_workers=args.workers, progress=False, console=False)
    out: dict[str, list[dict]] = {a: [] for a in args.arms}
    for r in res.records:
        m = r["metrics"]
        out[r["trial"]["condition"]].append(m)
        print(f"{r['trial']['condition']} seed {r['trial']['seed']}: f_end={m['f_end']:.2f} "
              f"acquisitions={m['acquisitions']} windows={m['recognized_windows']} "
              f"with links={m['windows_with_links']} t8of9={m['t8of9']}", flush=True)
    print(f"diffusion: {len(res.records)} societies ({res.n_run} run now) in "
          f"{time.perf_counter() - t:.0f} s wall", flush=True)
    curves = {arm: [[{"time": t_, "f": f} for t_, f in m["f_t"]] for m in ms]
              for arm, ms in out.items()}
    fig = Path(args.figure)
    fig.parent.mkdir(parents=True, exist_ok=True)
    plot_diffusion(curves, fig, n_robots=args.n, test_pass=base.test_pass,
                   test_starts=base.test_starts)
    print(f"figure: {fig}")
    return out


def _time_to(ms: list[dict], key: str, horizon: float) -> float | None:
    """Kaplan-Meier median of a time that a seed may never reach (censored at the horizon)."""
    if not ms:
        return None
    times = [m[key] if m.get(key) is not None else horizon for m in ms]
    reached = [m.get(key) is not None for m in ms]
    return time_to_goal(times, reached).median


def speed(n: int, args, kind) -> dict:
    cfg = SocietyConfig(seed=0, n_robots=n, cache_dir=str(args.cache_dir),
                        approach_ball_traces=args.traces, life_seconds=args.life)
    soc = build_society(cfg, kind)
    soc.run_until(args.warmup)
    m, w = soc.world.model, soc.world
    kind = mujoco.mjtState.mjSTATE_INTEGRATION
    steps = int(round(args.speed_seconds / w.config.control_dt))
    chunk = max(1, steps // args.chunks)
    d = mujoco.MjData(m)
    state = np.empty(mujoco.mj_stateSize(m, kind))
    wall0 = dict(soc.wall)
    t_soc = t_raw = 0.0
    done = 0
    while done < steps:
        n_k = min(chunk, steps - done)
        mujoco.mj_getState(m, w.data, state, kind)
        ctrls = np.empty((n_k, m.nu))
        t = time.process_time()
        for k in range(n_k):
            soc.step()
            ctrls[k] = w.data.ctrl
        t_soc += time.process_time() - t
        mujoco.mj_setState(m, d, state, kind)
        mujoco.mj_forward(m, d)
        t = time.process_time()
        for k in range(n_k):
            d.ctrl[:] = ctrls[k]
            mujoco.mj_step(m, d, nstep=w.n_substeps)
        t_raw += time.process_time() - t
        done += n_k
    parts = {k: soc.wall[k] - wall0[k] for k in soc.wall}
    return {"n": n, "steps": steps, "society_s": t_soc, "raw_s": t_raw,
            "overhead_ratio": t_soc / t_raw, "rtf": steps * w.config.control_dt / t_soc,
            "raw_rtf": steps * w.config.control_dt / t_raw,
            "parts_ms_per_step": {k: 1e3 * v / steps for k, v in parts.items()}}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, nargs="*", default=[0])
    p.add_argument("--arms", nargs="*", default=list(ARMS), choices=ARMS)
    p.add_argument("--n", type=int, default=10, help="robots of the diffusion runs")
    p.add_argument("--horizon", type=float, default=4 * 3600.0, help="simulated s")
    p.add_argument("--out", default="runs/bench-society")
    p.add_argument("--cache-dir", default="runs/cache", help="trained imitators")
    p.add_argument("--traces", type=int, default=1000, help="approach-ball traces (training)")
    p.add_argument("--life", type=float, default=1500.0, help="training life (simulated s)")
    p.add_argument("--speed-n", type=int, nargs="*", default=[10, 20])
    p.add_argument("--warmup", type=float, default=60.0)
    p.add_argument("--speed-seconds", type=float, default=60.0)
    p.add_argument("--chunks", type=int, default=6, help="alternations society / raw")
    p.add_argument("--no-diffusion", action="store_true", help="only the speed")
    p.add_argument("--workers", type=int, default=1, help="societies run at once")
    p.add_argument("--figure", default="docs/figures/diffusion.png", help="f(t) per arm")
    args = p.parse_args()

    res = {} if args.no_diffusion else diffusion(args)
    kcfg = SocietyConfig(cache_dir=str(args.cache_dir), approach_ball_traces=args.traces,
                         life_seconds=args.life)
    kind = _kind(kcfg, Path(args.cache_dir)) if args.speed_n else None
    sp = {n: speed(n, args, kind) for n in args.speed_n}
    for n, r in sp.items():
        parts = " ".join(f"{k}={v:.2f}" for k, v in r["parts_ms_per_step"].items())
        print(f"N={n}: society {r['society_s']:.1f} CPU s, raw mj_step {r['raw_s']:.1f} for "
              f"{r['steps']} control steps: overhead {r['overhead_ratio']:.2f}x, RTF "
              f"{r['rtf']:.2f} (raw {r['raw_rtf']:.2f}); ms per step: {parts}")

    def mean(arm, key):
        vals = [m.get(key) for m in res.get(arm, [])]
        vals = [v for v in vals if v is not None]
        return float(np.mean(vals)) if vals else None

    for arm, ms in res.items():
        print(f"{arm}: f_end per seed {[m['f_end'] for m in ms]}, t50 {[m['t50'] for m in ms]}, "
              f"t8of9 {[m['t8of9'] for m in ms]}, acquisitions {[m['acquisitions'] for m in ms]}"
              f", depth {[m['depth_histogram'] for m in ms]}")
    # t50 and t8of9: Kaplan-Meier medians over seeds (a seed that never got there is
    # censored at the horizon; inf when fewer than half of the seeds got there)
    t50 = _time_to(res.get("society", []), "t50", args.horizon)
    t8 = _time_to(res.get("society", []), "t8of9", args.horizon)
    print(f"t50={_fmt(t50)} t8of9={_fmt(t8)} "
          f"f_end={_fmt(mean('society', 'f_end'))} f_end_alone={_fmt(mean('alone', 'f_end'))} "
          f"f_end_teacher_leaves={_fmt(mean('teacher_leaves', 'f_end'))} "
          f"attribution={_fmt(mean('society', 'attribution'))} "
          f"depth2_success_ratio={_fmt(mean('society', 'depth2_success_ratio'))} "
          f"overhead_ratio={_fmt(sp[10]['overhead_ratio'] if 10 in sp else None)} "
          f"rtf_10={_fmt(sp[10]['rtf'] if 10 in sp else None)} "
          f"rtf_20={_fmt(sp[20]['rtf'] if 20 in sp else None)}")


if __name__ == "__main__":
    main()
