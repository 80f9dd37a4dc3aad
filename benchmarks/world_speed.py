"""World speed: World.step + perceive against raw mujoco.mj_step on the same model.

Both loops run the same number of control steps with the same 50 physics sub-steps per
control step, in the same process. The World loop draws random commands, steps, and
perceives for every robot; the raw loop replays the actuator controls the World loop
ended its steps with, calling ``mujoco.mj_step(model, data, nstep=50)`` only.

    OPENBLAS_NUM_THREADS=1 python benchmarks/world_speed.py [--steps 600]

Ends with ``overhead_ratio=… rtf_1=… rtf_10=…`` (overhead ratio of the 1-robot world,
the worst case: the least physics per Python call).
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from sporadic.world import ACTUATOR_HIGH, ACTUATOR_LOW, World, WorldConfig


def measure(n_robots: int, n_balls: int, steps: int, repeats: int = 5) -> dict:
    world = World(WorldConfig(n_robots=n_robots, n_balls=n_balls))
    rng = np.random.default_rng(0)
    low = ACTUATOR_LOW * 0.5
    high = ACTUATOR_HIGH * 0.5
    best_world, best_raw = np.inf, np.inf
    for _ in range(repeats):
        world.reset(seed=1)
        commands = rng.uniform(low, high, size=(steps, n_robots, 4))
        ctrls = np.empty((steps, world.model.nu))
        state0 = np.empty(mujoco.mj_stateSize(world.model, mujoco.mjtState.mjSTATE_INTEGRATION))
        mujoco.mj_getState(world.model, world.data, state0, mujoco.mjtState.mjSTATE_INTEGRATION)
        t = time.perf_counter()
        for k in range(steps):
            world.step(commands[k])
            for i in range(n_robots):
                world.perceive(i)
            ctrls[k] = world.data.ctrl
        best_world = min(best_world, time.perf_counter() - t)
        m = world.model
        d = mujoco.MjData(m)
        mujoco.mj_setState(m, d, state0, mujoco.mjtState.mjSTATE_INTEGRATION)
        mujoco.mj_forward(m, d)
        n_sub = world.n_substeps
        t = time.perf_counter()
        for k in range(steps):
            d.ctrl[:] = ctrls[k]
            mujoco.mj_step(m, d, nstep=n_sub)
        best_raw = min(best_raw, time.perf_counter() - t)
    sim = steps * world.config.control_dt
    return {
        "world_steps_per_s": steps / best_world,
        "raw_steps_per_s": steps / best_raw,
        "overhead_ratio": best_world / best_raw,
        "rtf": sim / best_world,
        "raw_rtf": sim / best_raw,
        "physics_steps_per_s": steps * world.n_substeps / best_world,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=600, help="control steps per run")
    args = parser.parse_args()
    rows = {
        1: measure(1, 1, args.steps),
        10: measure(10, 10, max(60, args.steps // 5)),
    }
    print(f"{'world':>16} {'ctrl steps/s':>13} {'raw steps/s':>12} {'overhead':>9} "
          f"{'RTF':>7} {'raw RTF':>8} {'phys steps/s':>13}")
    for n, r in rows.items():
        print(f"{f'{n} robots+{n} balls':>16} {r['world_steps_per_s']:13.1f} "
              f"{r['raw_steps_per_s']:12.1f} {r['overhead_ratio']:9.3f} {r['rtf']:7.1f} "
              f"{r['raw_rtf']:8.1f} {r['physics_steps_per_s']:13.0f}")
    print(f"overhead_ratio={rows[1]['overhead_ratio']:.3f} rtf_1={rows[1]['rtf']:.1f} "
          f"rtf_10={rows[10]['rtf']:.1f}")


if __name__ == "__main__":
    main()
