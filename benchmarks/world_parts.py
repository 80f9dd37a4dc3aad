"""Where a control step's time goes: World.step's Python side and perceive, against the physics.

On the random walk of ``world_speed.py`` (after 100 steps to reach a typical state), the
physics call inside ``World.step`` is replaced by a no-op, so that what is timed is
everything else ``step`` does (validation, clipping, wheel ramps, warning and tip checks,
``mj_kinematics`` and ``mj_camlight``, drives) and ``perceive`` per robot; then the raw
``mujoco.mj_step(model, data, nstep=50)`` of one control step on the same model. Best of 7
runs of 300 steps each.

    OPENBLAS_NUM_THREADS=1 python benchmarks/world_parts.py

Ends with ``step_python_us_1=… perceive_us_1=… physics_us_1=… step_python_us_10=…
perceive_us_10=… physics_us_10=…``.
"""

from __future__ import annotations

import time

import mujoco
import numpy as np

import sporadic.world.world as world_module
from sporadic.world import ACTUATOR_HIGH, ACTUATOR_LOW, World, WorldConfig


def parts(n_robots: int, steps: int = 300, repeats: int = 7) -> dict:
    w = World(WorldConfig(n_robots=n_robots, n_balls=n_robots))
    w.reset(seed=1)
    rng = np.random.default_rng(0)
    cmds = rng.uniform(ACTUATOR_LOW * 0.5, ACTUATOR_HIGH * 0.5, size=(steps, n_robots, 4))
    for k in range(100):
        w.step(cmds[k])
    real = world_module.mujoco.mj_step
    world_module.mujoco.mj_step = lambda *a, **k: None
    try:
        best_s = best_p = np.inf
        for _ in range(repeats):
            t = time.perf_counter()
            for k in range(steps):
                w.step(cmds[k])
            best_s = min(best_s, (time.perf_counter() - t) / steps)
            t = time.perf_counter()
            for _k in range(steps):
                for i in range(n_robots):
                    w.perceive(i)
            best_p = min(best_p, (time.perf_counter() - t) / (steps * n_robots))
    finally:
        world_module.mujoco.mj_step = real
    d = mujoco.MjData(w.model)
    mujoco.mj_copyData(d, w.model, w.data)
    best_raw = np.inf
    for _ in range(repeats):
        t = time.perf_counter()
        for _k in range(50):
            mujoco.mj_step(w.model, d, nstep=w.n_substeps)
        best_raw = min(best_raw, (time.perf_counter() - t) / 50)
    return {"step": 1e6 * best_s, "perceive": 1e6 * best_p, "physics": 1e6 * best_raw}


def main() -> None:
    rows = {n: parts(n) for n in (1, 10)}
    print(f"{'world':>8} {'step (no physics) us':>21} {'perceive us/robot':>18} "
          f"{'raw physics us':>15}")
    for n, r in rows.items():
        print(f"{n:>8} {r['step']:21.1f} {r['perceive']:18.1f} {r['physics']:15.0f}")
    print(" ".join(f"{k}_us_{n}={r[v]:.1f}" for n, r in rows.items()
                   for k, v in (("step_python", "step"), ("perceive", "perceive"),
                                ("physics", "physics"))))


if __name__ == "__main__":
    main()
