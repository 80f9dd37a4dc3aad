"""The paper's experiment over many seeds: how well does the imitator understand the demonstrator?

One imitator is trained (or loaded from the cache) and observes, for every seed, one lift
demonstration (approach ball -> lift -> approach goal) and two control demonstrations
that never lift: ``skillset``, the issue's control (only the imitator's own skills: its
learned approach ball, then its approach goal to the platform's edge), and ``push``
(:class:`~sporadic.skills.PushDemonstrator`, which backs off and drives round behind the
ball, behaviour the imitator does not have; reported, not a goal). Every episode is
recognised by both RECOGNIZE decoders and the two baselines (per-step arg-max of the
votes; plain Viterbi on the greedy policy's transitions) and scored against the true
labels (see :mod:`sporadic.experiments.paper`).

Usage::

    python benchmarks/recognition.py --seeds 50 [--fresh 50] [--cache runs/imitator-cache]
        [--set min_gap=3 ...]

Seeds (``seed_split.py``, written down in docs/results.md): the benchmark's own
``RECOGNITION`` seeds (1000-1049, reported since session 1) and as many ``FRESH`` ones
(3000-...), no parameter ever chosen on either; both are in the table, one row per method
and range (the difference is the generalisation gap). ``--fresh 0`` skips the fresh range.

Prints the table and ends with one line for the ``viterbi`` decoder on its own seeds:
``agreement=... link_found=... link_iou=... false_links=... control=skillset
false_links_push=...`` (``false_links`` on the ``skillset`` control, the push control's
rate beside it), then the fresh range's ``agreement_fresh=... link_found_fresh=...
link_iou_fresh=... false_links_fresh=...``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from seed_split import FRESH, RECOGNITION  # noqa: E402
from sporadic.experiments.paper import (  # noqa: E402
    METHODS,
    PaperConfig,
    observe_demonstration,
    recognize_episode,
    summarize_metrics,
    train_imitator,
)


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; see the module docstring."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", type=int, default=50, help="number of demonstration seeds")
    p.add_argument("--first", type=int, default=RECOGNITION.start, help="first own seed")
    p.add_argument("--fresh", type=int, default=None,
                   help="fresh seeds from FRESH (default: as many as --seeds; 0: none)")
    p.add_argument("--cache", default="runs/imitator-cache", help="trained-imitator cache")
    p.add_argument("--imitator-seed", type=int, default=0)
    p.add_argument("--json", default=None, help="also write all per-episode metrics here")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a PaperConfig field, e.g. --set min_gap=3 (repeatable)")
    a = p.parse_args(argv)
    if a.seeds < 1:
        p.error("--seeds must be >= 1")
    from sporadic.experiments.config import ConfigError, resolve_config

    try:
        cfg = resolve_config(PaperConfig, overrides=[f"imitator_seed={a.imitator_seed}",
                                                     *a.set])
    except ConfigError as err:
        p.error(str(err))
    t0 = time.perf_counter()
    imitator = train_imitator(cfg, cache_dir=a.cache)
    t1 = time.perf_counter()
    print(f"imitator: {imitator.stats}  ({t1 - t0:.1f} s)", flush=True)
    n_fresh = a.seeds if a.fresh is None else a.fresh
    if n_fresh > len(FRESH):
        p.error(f"--fresh must be <= {len(FRESH)} (the FRESH range of seed_split.py)")
    ranges = {"own": range(a.first, a.first + a.seeds), "fresh": FRESH[:n_fresh]}
    variants = ("lift", "push", "skillset")
    summary: dict[str, dict] = {}
    episodes: dict[str, dict] = {}
    for name, seeds in ranges.items():
        if not len(seeds):
            continue
        rows: dict[str, dict[str, list]] = {m: {v: [] for v in variants} for m in METHODS}
        steps: dict[str, list] = {v: [] for v in variants}
        for k, seed in enumerate(seeds):
            for v in variants:
                demo = observe_demonstration(imitator, seed, v, cfg)
                steps[v].append(len(demo.episode))
                res = recognize_episode(imitator, demo, METHODS, cfg)
                for m in METHODS:
                    rows[m][v].append(res[m].metrics)
            if (k + 1) % 10 == 0 or k + 1 == len(seeds):
                print(f"  {name}: {k + 1}/{len(seeds)} seeds  ({time.perf_counter() - t1:.0f} s)",
                      flush=True)
        summary[name] = {}
        for m in METHODS:
            s = summarize_metrics(rows[m]["lift"] + rows[m]["skillset"])
            s["false_links_push"] = summarize_metrics(rows[m]["push"])["false_links"]
            s["agreement_push"] = summarize_metrics(rows[m]["push"])["push_agreement"]
            summary[name][m] = s
        episodes[name] = rows
        print(f"{name} seeds {seeds.start}-{seeds.stop - 1}: {len(seeds)} lift (mean "
              f"{np.mean(steps['lift']):.0f} steps), {len(seeds)} push, {len(seeds)} skillset; "
              f"imitator seed {a.imitator_seed}")
    print()
    head = (f"{'seeds':<11} {'method':<9} {'agreement':>9} {'link_found':>10} {'link_iou':>8} "
            f"{'extra_links':>11} {'false(skillset)':>15} {'false(push)':>11}")
    print(head)
    print("-" * len(head))
    for name, seeds in ranges.items():
        if name not in summary:
            continue
        for m in METHODS:
            s = summary[name][m]
            print(f"{f'{seeds.start}-{seeds.stop - 1}':<11} {m:<9} {s['agreement']:>9.3f} "
                  f"{s['link_found']:>10.3f} {s['link_iou']:>8.3f} {s['extra_links']:>11.2f} "
                  f"{s['false_links']:>15.3f} {s['false_links_push']:>11.3f}")
    print(f"wall time: {time.perf_counter() - t0:.0f} s")
    if a.json:
        Path(a.json).write_text(json.dumps({"summary": summary, "episodes": episodes},
                                           default=float))
    v = summary["own"]["viterbi"]
    line = (f"agreement={v['agreement']:.3f} link_found={v['link_found']:.3f} "
            f"link_iou={v['link_iou']:.3f} false_links={v['false_links']:.3f} control=skillset "
            f"false_links_push={v['false_links_push']:.3f}")
    if "fresh" in summary:
        f = summary["fresh"]["viterbi"]
        line += (f" agreement_fresh={f['agreement']:.3f} link_found_fresh={f['link_found']:.3f} "
                 f"link_iou_fresh={f['link_iou']:.3f} false_links_fresh={f['false_links']:.3f}")
    print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
