"""Learned versus handcrafted approach ball, and the votes of the handcrafted skills.

Run: OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/skills.py --situations 100

1. Explore (random held actions from situations with the ball in view) and learn the
   imitator's approach-ball skill from Eq. 1 with the pipeline of Sec. 3.2.
2. Try it from ``--situations`` random situations with the ball in view: success = the
   ball centred and at gripping size (``w_b >= 0.47``, ``|x_b| <= 0.12``, the handcrafted
   skill's own test) within 30 simulated s. The handcrafted ApproachBall runs from the
   very same situations.
3. Votes: ScriptedDemonstrator episodes (approach ball -> lift ball -> approach goal)
   with their ground-truth labels. Each handcrafted skill's VoteModel is calibrated from
   its own executions in training episodes (seeds disjoint from the test episodes): the
   steps where it was active and lowered its error, with the state factor over the paper's
   o (``fit_skill_votes``). On the test episodes, vote_top1 = fraction of the steps where
   the world moves (the paper's o changes) at which the active skill's vote is the
   strictly highest of the three. Episodes start with the ball in view, as the skill
   trials do; the same on episodes from uniformly random starts (with ball search) is
   printed beside it.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from sporadic.skills.demonstrators import ScriptedDemonstrator
from sporadic.skills.errors import ERROR_FUNCTIONS  # noqa: E402
from sporadic.skills.explore import (  # noqa: E402
    ball_grippable,
    execute,
    learn_approach_ball,
    learn_approach_charger,
    place_anywhere,
    place_ball_in_view,
)
from sporadic.skills.handcrafted import IDLE, ApproachBall  # noqa: E402
from sporadic.skills.votes import fit_skill_votes  # noqa: E402
from sporadic.world import CONTROL_DT, World  # noqa: E402

SKILLS = ("approach_ball", "lift_ball", "approach_goal")


def record_demo(world: World, seed: int, *, ball_in_view: bool, max_time: float = 90.0):
    """One ScriptedDemonstrator episode: observations (T+1, 10) and labels (T,)."""
    rng = np.random.default_rng(seed)
    if ball_in_view:
        place_ball_in_view(world, rng)
    else:
        place_anywhere(world, rng)
    demo = ScriptedDemonstrator()
    obs = world.perceive(0)
    demo.reset(obs)
    Os, labels = [obs.full_vector()], []
    for _ in range(int(round(max_time / CONTROL_DT))):
        cmd = demo.act(obs, world.actuator_values(0))
        labels.append(demo.current_skill)
        rep = world.step(cmd[None])
        obs = world.perceive(0)
        Os.append(obs.full_vector())
        if demo.finished or rep.tipped[0]:
            break
    return np.array(Os), np.array(labels)


def vote_confusion(models, episodes):
    """Confusion (true active skill x highest vote) over steps where the world moves."""
    conf = np.zeros((len(SKILLS), len(SKILLS) + 1), dtype=int)  # last column: tie
    lift_only = []
    for obs, labels in episodes:
        V = np.column_stack(
            [models[b].vote_episode(ERROR_FUNCTIONS[b](obs), obs) for b in SKILLS]
        )
        dO = np.diff(obs[:, :6], axis=0)
        moves = np.linalg.norm(dO, axis=1) > 1e-6
        for t in np.flatnonzero(moves & (labels != IDLE)):
            i = SKILLS.index(labels[t])
            best = np.flatnonzero(V[t] == V[t].max())
            conf[i, best[0] if best.shape[0] == 1 else len(SKILLS)] += 1
        rest = np.abs(np.delete(dO, 3, axis=1)).max(axis=1)
        only_h = (np.abs(dO[:, 3]) > 1e-3) & (rest < 2e-3)
        lift_only.append(V[only_h & (labels == "lift_ball")])
    return conf, np.concatenate(lift_only)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--situations", type=int, default=100)
    ap.add_argument("--traces", type=int, default=2000, help="exploration traces per skill")
    ap.add_argument("--episodes", type=int, default=20,
                    help="demonstrator episodes for training the votes, and again for testing")
    ap.add_argument("--charger-situations", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--fig2", default=None, help="write Fig. 2 of the learned skill here (PNG)")
    args = ap.parse_args()
    world = World()

    # 1. learn approach ball
    res = learn_approach_ball(world, args.traces, rng=args.seed, progress=True)
    L = res.learner
    print(f"approach ball learned from {L.n_traces_in_} traces ({res.simulated_seconds:.0f} "
          f"simulated s, explored in {res.explore_seconds:.1f} s wall): kept "
          f"{L.n_traces_kept_}, clusters {L.n_clusters_}, learned in {res.learn_seconds:.2f} s")
    print(f"  situation {L.situation_columns_} -> PCA {L.n_components_} dims explaining "
          f"{L.explained_variance_:.3f} ({np.round(L.explained_variance_ratio_, 3).tolist()})")
    for i, name in enumerate(L.act_names_):
        print(f"  {name:>7}: degree {L.degrees_[i]} (held-out RMSE per degree "
              f"{np.round(L.heldout_errors_[i], 4).tolist()}, below threshold: "
              f"{bool(L.converged_[i])})")
    if args.fig2:
        from sporadic.report.fig2 import plot_fig2

        print("  Fig. 2:", plot_fig2(L, args.fig2, actuator="omega"))

    # 2. learned vs handcrafted from the same situations
    wins = {"learned": [], "handcrafted": []}
    times = {"learned": [], "handcrafted": []}
    reasons = {"learned": {}, "handcrafted": {}}
    for k in range(args.situations):
        place_ball_in_view(world, np.random.default_rng(10_000 + args.seed * 1000 + k))
        pose, ball = world.robot_pose(0), world.ball_position(0)[:2]
        for name, skill in (("learned", res.skill), ("handcrafted", ApproachBall())):
            world.reset(seed=0, robot_poses=[pose], ball_positions=[ball])
            ex = execute(world, skill, max_time=30.0, success=ball_grippable)
            wins[name].append(ex.success)
            if ex.success:
                times[name].append(ex.time)
            reasons[name][ex.reason] = reasons[name].get(ex.reason, 0) + 1
    rate = {k: float(np.mean(v)) for k, v in wins.items()}
    print(f"\n{'skill':>12} {'success':>8} {'median_s':>8}  outcomes")
    for name in ("learned", "handcrafted"):
        med = float(np.median(times[name])) if times[name] else float("nan")
        print(f"{name:>12} {rate[name]:>8.2f} {med:>8.1f}  {reasons[name]}")

    # approach charger, learned the same way (not in the final line)
    ch = learn_approach_charger(world, args.traces, rng=args.seed + 1, progress=True)
    ch_ok = []
    for k in range(args.charger_situations):
        place_anywhere(world, np.random.default_rng(20_000 + k))
        ex = execute(world, ch.skill, max_time=60.0,
                     success=lambda o: o.d_c < world.config.charger_radius)
        ch_ok.append(ex.success)
    CL = ch.learner
    print(f"\napproach charger: {CL.n_traces_in_} traces, kept {CL.n_traces_kept_}, PCA "
          f"{CL.n_components_} dims ({CL.explained_variance_:.3f}), degrees "
          f"{CL.degrees_.tolist()}; reaches the charging spot within 60 s from "
          f"{np.mean(ch_ok):.2f} of {args.charger_situations} random starts")

    # 3. votes
    t0 = time.perf_counter()
    train = [record_demo(world, 30_000 + s, ball_in_view=True) for s in range(args.episodes)]
    train += [record_demo(world, 31_000 + s, ball_in_view=False) for s in range(args.episodes)]
    test_view = [record_demo(world, 40_000 + s, ball_in_view=True) for s in range(args.episodes)]
    test_rand = [record_demo(world, 41_000 + s, ball_in_view=False)
                 for s in range(args.episodes)]
    scale = np.concatenate([o[:, :6] for o, _ in train]).std(axis=0)
    models = {
        b: fit_skill_votes(
            [o for o, _ in train], ERROR_FUNCTIONS[b], active=[lab == b for _, lab in train],
            context_scale=scale,
        )
        for b in SKILLS
    }
    print(f"\nvotes: {len(train)} training and {len(test_view) + len(test_rand)} test "
          f"demonstrator episodes recorded in {time.perf_counter() - t0:.0f} s; own progress "
          f"steps per skill: {[models[b].n_ for b in SKILLS]}")
    top1 = {}
    for label, eps in (("ball in view", test_view), ("random starts", test_rand)):
        conf, lift_votes = vote_confusion(models, eps)
        top1[label] = np.trace(conf[:, :3]) / conf.sum()
        print(f"\n  {label}: vote_top1 {top1[label]:.3f} over {conf.sum()} moving steps")
        head = "true / top vote"
        print(f"  {head:>16} " + " ".join(f"{b:>14}" for b in SKILLS) + "     tie")
        for i, b in enumerate(SKILLS):
            cells = " ".join(f"{c:>14d}" for c in conf[i, :3])
            print(f"  {b:>16} {cells} {conf[i, 3]:>7d}")
        if lift_votes.shape[0]:
            print(f"  lifting steps where only h_b changes ({lift_votes.shape[0]}): mean votes "
                  + ", ".join(f"{b} {lift_votes[:, j].mean():.3f}" for j, b in enumerate(SKILLS)))

    print(f"\nlearned_success={rate['learned']:.2f} handcrafted_success={rate['handcrafted']:.2f} "
          f"pca_dims={L.n_components_} pca_variance={L.explained_variance_:.3f} "
          f"vote_top1={top1['ball in view']:.3f}")


if __name__ == "__main__":
    main()
