"""Recognition when seeing is worse: noisier eyes, sight lost in bursts, fresh seeds, a wanderer.

The paper's experiment (:mod:`sporadic.experiments.paper`, the imitator of
``benchmarks/recognition.py``) at points off the default observer:

* ``noise1`` .. ``noise4`` -- every noise of :class:`~sporadic.world.ObserverConfig` times 1
  to 4 (``PaperConfig.noise_scale``); the demonstration is simulated again at every level
  (the imitator turns to follow what it sees);
* ``gaps10`` .. ``gaps30`` -- 10 / 20 / 30 % of the observed frames lost in bursts of
  0.5-2 s (``PaperConfig.lost_fraction``, :func:`~sporadic.experiments.paper.lose_bursts`),
  applied to the ``noise1`` observation (the same draw ``--set lost_fraction=...`` gives);
* ``fresh`` -- default observer on the fresh seeds (the generalisation check).

Each point has ``--seeds`` lift demonstrations (agreement, link_found, link_iou) and as
many skillset controls (false links), recognised by both decoders. Then ``--wander``
wandering demonstrators (random drive commands, no delivery, 60 s) are observed and
RECOGNIZE's "worth imitating" rise test is read (it should refuse them), and the same test
on every lift episode (each a real delivery: it should accept them). Seeds: see
``seed_split.py`` (own: ``ROBUSTNESS``, fresh: ``FRESH``; ``--dev`` runs on
``DEVELOPMENT`` seeds instead, for choosing parameters).

Usage::

    python benchmarks/robustness.py [--seeds 20] [--wander 50] [--workers 1]
        [--out runs/robustness] [--set KEY=VALUE ...] [--dev] [--points noise1,noise3]

The figures in docs/results.md were measured with ``PaperConfig``'s defaults (the moving
average smoother: on the development seeds it beat the RTS smoother at 1x noise, on fresh
development seeds and with lost bursts; ``--set smoother=rts`` for the RTS).

Per-episode results are appended to ``<out>/episodes.jsonl`` and reused when the command
is run again with the same configuration and the same library code (a stopped run
resumes; a changed ``src/sporadic`` runs everything again). Writes
``docs/figures/robustness.png`` (``--figure``) and ends with one line:
``agreement_fresh=... noise3_agreement=... noise3_link_found=... gaps20_link_found=...
wander_refused=...`` (viterbi decoder).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import dataclasses  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from seed_split import DEVELOPMENT, FRESH, RECOGNITION, ROBUSTNESS  # noqa: E402
from sporadic.experiments.paper import (  # noqa: E402
    DECODERS,
    VARIANTS,
    PaperConfig,
    _transform,  # noqa: E402
    lose_bursts,
    observe_demonstration,
    recognize_episode,
    summarize_metrics,
    train_imitator,
)
from sporadic.imitation.rise import rise_test  # noqa: E402

NOISE = (1, 2, 3, 4)
LOST = (0.1, 0.2, 0.3)
POINTS = ("fresh",) + tuple(f"noise{k}" for k in NOISE) + tuple(
    f"gaps{round(100 * f)}" for f in LOST)
KEYS = ("agreement", "link_found", "link_iou", "false_links")


def _episode_rows(im, demo, cfg, decoders=DECODERS) -> dict:
    res = recognize_episode(im, demo, decoders, cfg)
    rise = res["viterbi"].recognition.rise
    return {m: res[m].metrics for m in decoders} | {
        "worth": None if rise is None else bool(rise.accepted),
        "reason": None if rise is None else rise.reason,
        "delivered": bool(demo.delivered),
    }


def run_seed(args) -> list[dict]:
    """Every point of one seed: list of {point, seed, variant, viterbi, online, worth, ...}."""
    own, fresh, points, overrides, cache, wander = args
    seed = own
    from sporadic.experiments.config import resolve_config

    cfg = resolve_config(PaperConfig, overrides=overrides)
    im = train_imitator(cfg, cache_dir=cache)
    out = []
    if wander:
        # the rise test RECOGNIZE reports reads only the subjective well-being, its seen
        # mask and the observer's noise: the same call, without decoding the episode
        d = observe_demonstration(im, seed, "wander", cfg)
        sub = _transform(cfg)(d.observed)
        rise = rise_test(sub.wellbeing, sub.observed, sub.wellbeing_noise)
        out.append({"point": "wander", "seed": seed, "variant": "wander",
                    "worth": bool(rise.accepted), "reason": rise.reason,
                    "delivered": bool(d.delivered)})
        return out
    for v in ("lift", "skillset"):
        base = None
        for p in points:
            if p == "fresh":
                if fresh is None:
                    continue
                d = observe_demonstration(im, fresh, v, cfg)
                out.append({"point": p, "seed": fresh, "variant": v} | _episode_rows(im, d, cfg))
                continue
            if p.startswith("noise"):
                c = dataclasses.replace(cfg, noise_scale=float(p[5:]))
                d = observe_demonstration(im, own, v, c)
                if p == "noise1":
                    base = d
            else:
                c = dataclasses.replace(cfg, lost_fraction=int(p[4:]) / 100)
                if base is None:
                    base = observe_demonstration(im, own, v, cfg)
                seen = lose_bursts(base.observed, c.lost_fraction, c.burst_seconds,
                                   np.random.default_rng([own, VARIANTS.index(v), 11]))
                d = dataclasses.replace(base, observed=seen)
            out.append({"point": p, "seed": own, "variant": v} | _episode_rows(im, d, c))
    return out


def summarize(records: list[dict]) -> dict:
    """Per point and decoder: the four figures; wander refusal; deliveries accepted."""
    out: dict = {}
    for p in POINTS:
        rs = [r for r in records if r["point"] == p]
        if not rs:
            continue
        out[p] = {m: summarize_metrics([r[m] for r in rs]) for m in DECODERS}
        lift = [r for r in rs if r["variant"] == "lift" and r["delivered"]]
        out[p]["delivery_accepted"] = (float(np.mean([r["worth"] for r in lift]))
                                       if lift else float("nan"))
        out[p]["n_seeds"] = len({r["seed"] for r in rs})
    w = [r for r in records if r["point"] == "wander"]
    out["wander"] = {"refused": float(np.mean([not r["worth"] for r in w])) if w else float("nan"),
                     "n": len(w), "delivered": int(sum(r["delivered"] for r in w))}
    return out


def figure(summary: dict, path: Path) -> None:
    """Curves against noise and against the fraction of frames lost."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharey=True)
    styles = {"agreement": "o-", "link_found": "s-", "link_iou": "^-", "false_links": "x--"}
    axes_x = (
        ("observation noise (x default)", [(k, f"noise{k}") for k in NOISE]),
        ("frames lost in bursts of 0.5-2 s (%)",
         [(0, "noise1")] + [(round(100 * f), f"gaps{round(100 * f)}") for f in LOST]),
    )
    for ax, (label, xs) in zip(axes, axes_x, strict=True):
        xs = [(x, p) for x, p in xs if p in summary]
        for m, color in zip(DECODERS, ("C0", "C1"), strict=True):
            for key, style in styles.items():
                ys = [summary[p][m][key] for _, p in xs]
                ax.plot([x for x, _ in xs], ys, style, color=color, alpha=0.9 if m == "viterbi"
                        else 0.55, label=f"{m}: {key}")
        ax.axhline(0.95, color="grey", lw=0.6, ls=":")
        ax.axhline(0.05, color="grey", lw=0.6, ls=":")
        ax.set_xlabel(label)
        ax.set_ylim(-0.03, 1.03)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("fraction")
    axes[1].legend(fontsize=7, ncol=2, loc="center right")
    n = max(v["n_seeds"] for k, v in summary.items() if k in POINTS)
    fig.suptitle(f"RECOGNIZE when seeing is worse ({n} seeds per point; python "
                 "benchmarks/robustness.py)", fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def code_fingerprint() -> str:
    """A hash of the installed ``sporadic`` package's source files (what the episodes ran)."""
    import hashlib

    import sporadic

    root = Path(sporadic.__file__).resolve().parent
    h = hashlib.sha256()
    for f in sorted(root.rglob("*.py")):
        h.update(str(f.relative_to(root)).encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; see the module docstring."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", type=int, default=20, help="demonstration seeds per point")
    p.add_argument("--wander", type=int, default=50, help="wandering demonstrators")
    p.add_argument("--points", default=",".join(POINTS), help="comma-separated subset")
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--cache", default="runs/imitator-cache", help="trained-imitator cache")
    p.add_argument("--out", default=None, help="results directory (default runs/robustness, "
                   "runs/robustness-dev with --dev)")
    p.add_argument("--figure", default="docs/figures/robustness.png")
    p.add_argument("--dev", action="store_true", help="run on development seeds (tuning)")
    p.add_argument("--own", choices=("robustness", "recognition"), default="robustness",
                   help="own seed range: ROBUSTNESS, or RECOGNITION (recognition.py's seeds, "
                   "e.g. with --points noise1 to check them without the push control)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a PaperConfig field (repeatable)")
    a = p.parse_args(argv)
    points = tuple(x for x in a.points.split(",") if x)
    if bad := [x for x in points if x not in POINTS]:
        p.error(f"unknown points {bad}; choose from {POINTS}")
    own = DEVELOPMENT if a.dev else {"robustness": ROBUSTNESS, "recognition": RECOGNITION}[a.own]
    fresh = DEVELOPMENT[500:] if a.dev else FRESH
    if a.seeds > min(len(own), len(fresh)) or a.wander > len(own):
        p.error("not enough seeds in the split for --seeds / --wander")
    from sporadic.experiments.config import ConfigError, resolve_config

    try:
        cfg = resolve_config(PaperConfig, overrides=a.set)
    except ConfigError as err:
        p.error(str(err))
    out = Path(a.out or ("runs/robustness-dev" if a.dev else "runs/robustness"))
    out.mkdir(parents=True, exist_ok=True)
    log = out / "episodes.jsonl"
    # episodes are reused only if both the configuration and the library code are the same
    tag = json.dumps(dataclasses.asdict(cfg) | {"code": code_fingerprint()}, sort_keys=True,
                     default=str)
    done: list[dict] = []
    if log.exists():
        for line in log.read_text().splitlines():
            r = json.loads(line)
            if r.get("config") == tag:
                done.append(r)
    have = {(r["point"], r["seed"], r["variant"]) for r in done}
    t0 = time.perf_counter()
    train_imitator(cfg, cache_dir=a.cache)
    jobs = []
    for k in range(a.seeds):
        need = [q for q in points if (q, (fresh if q == "fresh" else own)[k], "skillset")
                not in have]
        if need:
            jobs.append((own[k], fresh[k], need, a.set, a.cache, False))
    for k in range(a.wander):
        if ("wander", own[k], "wander") not in have:
            jobs.append((own[k], None, (), a.set, a.cache, True))
    print(f"{len(done)} episodes reused, {len(jobs)} jobs to run", flush=True)

    def keep(rows: list[dict]) -> None:
        with log.open("a") as f:
            for r in rows:
                f.write(json.dumps(r | {"config": tag}, default=float) + "\n")
        done.extend(rows)

    if a.workers > 1:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(a.workers) as ex:
            for i, rows in enumerate(ex.map(run_seed, jobs)):
                keep(rows)
                print(f"  {i + 1}/{len(jobs)} ({time.perf_counter() - t0:.0f} s)", flush=True)
    else:
        for i, job in enumerate(jobs):
            keep(run_seed(job))
            print(f"  {i + 1}/{len(jobs)} ({time.perf_counter() - t0:.0f} s)", flush=True)
    s = summarize([r for r in done if r["point"] in points or r["point"] == "wander"])
    (out / "summary.json").write_text(json.dumps(s, indent=1, default=float))
    head = (f"{'point':<8} {'decoder':<8} {'agreement':>9} {'link_found':>10} {'link_iou':>8} "
            f"{'false_links':>11} {'extra_links':>11} {'deliveries_accepted':>19}")
    print(head)
    print("-" * len(head))
    for q in POINTS:
        if q not in s:
            continue
        for m in DECODERS:
            v = s[q][m]
            print(f"{q:<8} {m:<8} {v['agreement']:>9.3f} {v['link_found']:>10.3f} "
                  f"{v['link_iou']:>8.3f} {v['false_links']:>11.3f} {v['extra_links']:>11.2f} "
                  f"{s[q]['delivery_accepted']:>19.3f}")
    w = s["wander"]
    print(f"wander: {w['n']} episodes, refused {w['refused']:.3f}, deliveries {w['delivered']}")
    if a.figure and not a.dev and any(q in s for q in POINTS):
        figure(s, Path(a.figure))
    print(f"wall time: {time.perf_counter() - t0:.0f} s")

    def get(q, key):
        return s[q]["viterbi"][key] if q in s else float("nan")

    print(f"agreement_fresh={get('fresh', 'agreement'):.3f} "
          f"noise3_agreement={get('noise3', 'agreement'):.3f} "
          f"noise3_link_found={get('noise3', 'link_found'):.3f} "
          f"gaps20_link_found={get('gaps20', 'link_found'):.3f} "
          f"wander_refused={w['refused']:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
