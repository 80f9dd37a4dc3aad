"""Scripted demonstrator over many seeds: does the ball get onto the platform?

Each seed resets a 1-robot, 1-ball world with random starts and runs the
ScriptedDemonstrator (approach ball -> lift ball -> approach goal, perception only) for at
most 90 simulated seconds; success = the ball rests on the platform for 2 s in a row.

    OPENBLAS_NUM_THREADS=1 python benchmarks/demonstrator.py --seeds 100

Ends with ``success=K/N warnings=W tipped=P``.
"""

from __future__ import annotations

import argparse
import itertools
import time

import numpy as np

from sporadic.skills.demonstrators import ScriptedDemonstrator, run_demonstration
from sporadic.world import CONTROL_DT, World


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=100, help="number of seeds (0..N-1)")
    parser.add_argument("--max-time", type=float, default=90.0, help="episode length (s)")
    args = parser.parse_args()
    world = World()
    demo = ScriptedDemonstrator()
    ok = warnings = tipped = 0
    times, failures = [], []
    per_skill = {name: [] for name in ScriptedDemonstrator.labels}
    t0 = time.perf_counter()
    for seed in range(args.seeds):
        world.reset(seed=seed)
        r = run_demonstration(world, demo, max_time=args.max_time)
        ok += r.success
        warnings += r.diverged
        tipped += r.tipped
        if r.success:
            times.append(r.time)
            for name, group in itertools.groupby(r.labels):
                per_skill[name].append(len(list(group)) * CONTROL_DT)
        else:
            failures.append(seed)
    wall = time.perf_counter() - t0
    print(f"seeds {args.seeds}, episode <= {args.max_time:g} s, wall {wall:.1f} s")
    if times:
        print(f"time to success: median {np.median(times):.1f} s, "
              f"p90 {np.percentile(times, 90):.1f} s, max {max(times):.1f} s")
    print(f"{'skill':>14} {'runs':>5} {'mean s':>7}")
    for name, d in per_skill.items():
        if d:
            print(f"{name:>14} {len(d):5d} {np.mean(d):7.1f}")
    print(f"failed seeds: {failures}")
    print(f"success={ok}/{args.seeds} warnings={warnings} tipped={tipped}")


if __name__ == "__main__":
    main()
