"""World speed: World.step + perceive against raw mujoco.mj_step on the same model.

Both loops run the same number of control steps with the same 50 physics sub-steps per
control step, in the same process. The World loop draws random commands, steps, and
perceives for every robot; the raw loop replays the actuator controls the World loop
ended its steps with, calling ``mujoco.mj_step(model, data, nstep=50)`` only.

Each loop runs ``--repeats`` times from the same state; the overhead ratio is the best
World run's time over the best raw run's (as when this benchmark landed). Every run is
also timed in blocks of ``--block`` control steps; a block does the same work in every
run (the loops are deterministic), and the sum of each block's fastest time, World over
raw, is printed beside it as ``block_ratio`` (another estimate of the same ratio, less
sensitive to one disturbed stretch of a run on a loaded machine).

Then, on the same random walk: the cost per call of ``World.perceive`` and the parts of a
control step, and the cost of ``World.sight_matrix`` (every ordered pair of robots: who
sees whom) at 10 and 20 robots.

    OPENBLAS_NUM_THREADS=1 python benchmarks/world_speed.py [--steps 600]

Ends with ``overhead_ratio=… block_ratio=… rtf_1=… rtf_10=… perceive_us=… perceive_rel=…
sight_10_us=… sight_10_rel=… sight_20_us=… sight_20_rel=…`` (overhead ratio of the
1-robot world, the worst case: the least physics per Python call; perceive per call in
that world; sight_matrix per call; ``*_rel``: the same as a fraction of one control
step's raw physics in that world, measured in the same run).
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from sporadic.world import ACTUATOR_HIGH, ACTUATOR_LOW, World, WorldConfig


def _walk(n_robots: int, steps: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(ACTUATOR_LOW * 0.5, ACTUATOR_HIGH * 0.5, size=(steps, n_robots, 4))


def measure(n_robots: int, n_balls: int, steps: int, repeats: int, block: int) -> dict:
    world = World(WorldConfig(n_robots=n_robots, n_balls=n_balls))
    commands = _walk(n_robots, steps)
    n_blocks = -(-steps // block)
    t_world = np.full((repeats, n_blocks), np.inf)
    t_raw = np.full((repeats, n_blocks), np.inf)
    ctrls = np.empty((steps, world.model.nu))
    m = world.model
    n_sub = world.n_substeps
    for r in range(repeats):
        world.reset(seed=1)
        state0 = np.empty(mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_INTEGRATION))
        mujoco.mj_getState(m, world.data, state0, mujoco.mjtState.mjSTATE_INTEGRATION)
        for b in range(n_blocks):
            t = time.perf_counter()
            for k in range(b * block, min(steps, (b + 1) * block)):
                world.step(commands[k])
                for i in range(n_robots):
                    world.perceive(i)
                ctrls[k] = world.data.ctrl
            t_world[r, b] = time.perf_counter() - t
        d = mujoco.MjData(m)
        mujoco.mj_setState(m, d, state0, mujoco.mjtState.mjSTATE_INTEGRATION)
        mujoco.mj_forward(m, d)
        for b in range(n_blocks):
            t = time.perf_counter()
            for k in range(b * block, min(steps, (b + 1) * block)):
                d.ctrl[:] = ctrls[k]
                mujoco.mj_step(m, d, nstep=n_sub)
            t_raw[r, b] = time.perf_counter() - t
    best_world = t_world.sum(axis=1).min()
    best_raw = t_raw.sum(axis=1).min()
    sim = steps * world.config.control_dt
    return {
        "world_steps_per_s": steps / best_world,
        "raw_steps_per_s": steps / best_raw,
        "overhead_ratio": best_world / best_raw,
        "block_ratio": t_world.min(axis=0).sum() / t_raw.min(axis=0).sum(),
        "rtf": sim / best_world,
        "raw_rtf": sim / best_raw,
        "physics_steps_per_s": steps * world.n_substeps / best_world,
    }


def per_call(n_robots: int, n_balls: int, steps: int, repeats: int) -> dict:
    """Per-call costs on the random walk (us): step, perceive, sight_matrix, raw physics.

    The raw physics replays the controls the World loop ended its steps with, from the
    same state (as in :func:`measure`).
    """
    world = World(WorldConfig(n_robots=n_robots, n_balls=n_balls))
    commands = _walk(n_robots, steps)
    t_step = t_perceive = t_sight = t_raw = np.inf
    seen = 0
    m = world.model
    ctrls = np.empty((steps, m.nu))
    for _ in range(repeats):
        world.reset(seed=1)
        d = mujoco.MjData(m)
        mujoco.mj_copyData(d, m, world.data)
        a = b = c = 0.0
        for k in range(steps):
            t = time.perf_counter()
            world.step(commands[k])
            a += time.perf_counter() - t
            t = time.perf_counter()
            for i in range(n_robots):
                world.perceive(i)
            b += time.perf_counter() - t
            t = time.perf_counter()
            s = world.sight_matrix()
            c += time.perf_counter() - t
            seen += int(s.sum())
            ctrls[k] = world.data.ctrl
        t = time.perf_counter()
        for k in range(steps):
            d.ctrl[:] = ctrls[k]
            mujoco.mj_step(m, d, nstep=world.n_substeps)
        t_raw = min(t_raw, time.perf_counter() - t)
        t_step, t_perceive, t_sight = min(t_step, a), min(t_perceive, b), min(t_sight, c)
    return {
        "step_us": 1e6 * t_step / steps,
        "perceive_us": 1e6 * t_perceive / (steps * n_robots),
        "sight_us": 1e6 * t_sight / steps,
        "pairs_seen": seen / (repeats * steps),
        "raw_us": 1e6 * t_raw / steps,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=600, help="control steps per run")
    parser.add_argument("--repeats", type=int, default=7, help="runs of each loop")
    parser.add_argument("--block", type=int, default=20, help="control steps per timed block")
    args = parser.parse_args()
    rows = {
        1: measure(1, 1, args.steps, args.repeats, args.block),
        10: measure(10, 10, max(60, args.steps // 5), args.repeats, args.block),
    }
    print(f"{'world':>16} {'ctrl steps/s':>13} {'raw steps/s':>12} {'overhead':>9} "
          f"{'block':>7} {'RTF':>7} {'raw RTF':>8} {'phys steps/s':>13}")
    for n, r in rows.items():
        print(f"{f'{n} robots+{n} balls':>16} {r['world_steps_per_s']:13.1f} "
              f"{r['raw_steps_per_s']:12.1f} {r['overhead_ratio']:9.3f} "
              f"{r['block_ratio']:7.3f} {r['rtf']:7.1f} "
              f"{r['raw_rtf']:8.1f} {r['physics_steps_per_s']:13.0f}")
    calls = {
        1: per_call(1, 1, args.steps // 2, 3),
        10: per_call(10, 10, max(60, args.steps // 10), 3),
        20: per_call(20, 20, max(30, args.steps // 20), 3),
    }
    print(f"\n{'world':>18} {'raw physics us':>15} {'step us':>9} {'perceive us/robot':>18} "
          f"{'sight_matrix us':>16} {'pairs seen':>11}")
    for n, c in calls.items():
        print(f"{f'{n} robots+{n} balls':>18} {c['raw_us']:15.0f} {c['step_us']:9.0f} "
              f"{c['perceive_us']:18.1f} {c['sight_us']:16.1f} {c['pairs_seen']:11.1f}")
    rel = {n: c["sight_us"] / c["raw_us"] for n, c in calls.items()}
    print(f"overhead_ratio={rows[1]['overhead_ratio']:.3f} "
          f"block_ratio={rows[1]['block_ratio']:.3f} rtf_1={rows[1]['rtf']:.1f} "
          f"rtf_10={rows[10]['rtf']:.1f} perceive_us={calls[1]['perceive_us']:.1f} "
          f"perceive_rel={calls[1]['perceive_us'] / calls[1]['raw_us']:.3f} "
          f"sight_10_us={calls[10]['sight_us']:.1f} sight_10_rel={rel[10]:.3f} "
          f"sight_20_us={calls[20]['sight_us']:.1f} sight_20_rel={rel[20]:.3f}")


if __name__ == "__main__":
    main()
