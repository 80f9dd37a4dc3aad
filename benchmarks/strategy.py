"""Strategy layer: the imitator learns where to use which skill, then is tested.

1. Skills: the imitator's learned approach ball (the skill pipeline on exploration
   traces; ``--handcrafted`` uses the handcrafted ApproachBall instead), the approach goal
   without a lift (the handcrafted PushBall), and approach charger: learned by the same
   pipeline (wrapped to wait on the spot until charged), or with ``--handcrafted-charger``
   the handcrafted stand-in. The charger in use is first measured: how often it reaches
   the spot from ``--reach`` random starts and from 20 starts beside the platform with the
   platform in the way.
2. Training: ``train_agent`` lives ``--budget`` simulated seconds in episodes of up to
   180 s with random starts (robot, ball, battery level), exploring and learning regions,
   SMDP and one strategy per drive. An episode ends when the ball reaches the edge
   (``--continuing``: the ball is replaced by a new one and the episode goes on).
3. Edge test: ``--episodes`` episodes from random starts with a full battery, no
   exploration, no learning: success = a ball within 0.3 m (surface to side) of the
   platform's side within ``--time-limit`` s. The same starts are run by a scripted rule
   over the same skills (approach ball while no ball is in view, else push), as the
   reference the learned strategy is compared with.
4. Living: ``--living`` simulated seconds with both drives from a battery at ``--battery``
   (0.3; a robot that never charges runs empty within about 20 minutes) (balls
   at the edge are replaced; an empty battery is counted and recharged), and the same
   by the scripted rule, which never charges, to show what the energy strategy prevents.

Skills have the reflexes of a robot living on its own by default (the learned approach ball
searches while no ball is in view; every skill backs off when it drives but does not move:
``sporadic.skills.wrappers``); ``--no-reflexes`` runs the bare skills.

Ends with ``edge_success=... battery_empty=... regions=... charger_reach=...
charger_reach_behind=... living_edges=...``.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/strategy.py --episodes 50
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from sporadic.skills.explore import reach_charger
from sporadic.strategy import Agent, edge_trials, imitator_skills, live, train_agent
from sporadic.world import World


class ScriptedAgent(Agent):
    """The reference rule over the same skills: push if a ball is in view, else approach ball.

    It never charges. Like the learned agent it does not repeat an unproductive run.
    """

    def choose(self, obs=None, *, explore=True):
        obs = self.observe() if obs is None else obs
        names = self.skill_names
        b = names.index("push_ball" if obs.ball_in_view else "approach_ball")
        if b == self._noop:
            b = names.index("approach_ball" if obs.ball_in_view else "push_ball")
        return b, "given"


def describe(skill) -> str:
    """Type of a skill with the wrappers it is in, e.g. ``Unstick(SearchFirst(LearnedSkill))``."""
    inner = getattr(skill, "skill", None)
    name = type(skill).__name__
    return f"{name}({describe(inner)})" if inner is not None else name


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--episodes", type=int, default=50)
    ap.add_argument("--budget", type=float, default=7200.0, help="simulated s of training")
    ap.add_argument("--time-limit", type=float, default=180.0, help="s per test episode")
    ap.add_argument("--living", type=float, default=1800.0, help="simulated s of living")
    ap.add_argument("--traces", type=int, default=2000, help="exploration traces per skill")
    ap.add_argument("--battery", type=float, default=0.3, help="battery level when living starts")
    ap.add_argument("--gamma", type=float, default=0.99, help="discount per simulated second")
    ap.add_argument("--continuing", action="store_true", help="training: a new ball after the edge")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--handcrafted", action="store_true", help="handcrafted approach ball")
    ap.add_argument("--handcrafted-charger", action="store_true",
                    help="the handcrafted stand-in instead of the learned approach charger")
    ap.add_argument("--learned-charger", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--reach", type=int, default=50, help="random starts of the charger test")
    ap.add_argument("--no-progress", action="store_true")
    ap.add_argument("--save", default=None, help="save the trained strategy to this directory")
    ap.add_argument("--no-reflexes", action="store_true",
                    help="bare skills: no search before the learned approach ball, no stall "
                         "reflex (imitator_skills(reflexes=False), the behaviour before session 4)")
    args = ap.parse_args()
    t_all = time.perf_counter()

    ball_skill = charger_skill = None
    from sporadic.skills import learn_approach_ball, learn_approach_charger

    for name, wanted, learn, rng in (
        ("approach ball", not args.handcrafted, learn_approach_ball, args.seed),
        ("approach charger", not args.handcrafted_charger, learn_approach_charger, args.seed + 1),
    ):
        if not wanted:
            continue
        t0 = time.perf_counter()
        res = learn(n_traces=args.traces, rng=rng)
        wall = time.perf_counter() - t0
        print(f"{name} learned from {args.traces} traces in {wall:.0f} s wall: {res.skill!r}")
        if name == "approach ball":
            ball_skill = res.skill
        else:
            charger_skill = res.skill
    skills = imitator_skills(
        ball_skill, charger_skill, handcrafted_charger=args.handcrafted_charger,
        reflexes=not args.no_reflexes,
    )
    print(
        "skill set:",
        [s.name for s in skills],
        "(",
        ", ".join(describe(s) for s in skills),
        ")",
    )

    world = World()
    t0 = time.perf_counter()
    reach = {
        st: reach_charger(world, skills[2], n, rng=args.seed + 3000, starts=st)
        for st, n in (("random", args.reach), ("behind_platform", 20))
    }
    print(f"\ncharger test ({describe(skills[2])}, {time.perf_counter() - t0:.0f} s wall)")
    print("| starts | reached the spot | median time |")
    print("|---|---:|---:|")
    for st, r in reach.items():
        med = float(np.median(r.time[r.success])) if r.success.any() else float("nan")
        print(f"| {st} ({r.success.size}) | {r.rate:.2f} | {med:.1f} s |")

    agent = Agent(world, skills, gamma=args.gamma, seed=args.seed)
    t0 = time.perf_counter()
    layer, log = train_agent(
        None,
        None,
        args.budget,
        seed=args.seed + 100,
        progress=not args.no_progress,
        continuing=args.continuing,
        agent=agent,
    )
    print(
        f"\ntraining: {args.budget:.0f} s simulated in {log.wall_seconds:.0f} s wall, "
        f"{log.t.size} runs, {len(log.episode_end)} episodes"
    )
    ts = np.linspace(0.0, args.budget, 9)
    regs = log.regions_at(ts)
    succ = log.episode_success
    starts = log.episode_start
    print("\n| simulated s | regions | episodes so far | episodes with an edge, last stretch |")
    print("|---:|---:|---:|---:|")
    for k, t in enumerate(ts):
        m = starts <= t
        last = (starts <= t) & (starts > (ts[k - 1] if k else -1.0))
        rate = f"{succ[last].mean():.2f}" if last.any() else "-"
        print(f"| {t:.0f} | {regs[k]} | {int(m.sum())} | {rate} |")
    counts = np.bincount(log.skill, minlength=len(skills))
    print("\nruns per skill:", dict(zip(agent.skill_names, counts.tolist(), strict=True)))
    ab = layer.abstraction
    st = layer.strategies
    print("\n| region | representative (in_view, w_b, d_z, d_c, battery) | task | energy |")
    print("|---:|---|---|---|")
    for r in range(ab.n_regions_):
        pol = [agent.skill_names[p] if p >= 0 else "-" for p in st.policies_[:, r]]
        rep = ", ".join(f"{x:.2f}" for x in ab.representative(r))
        print(f"| {r} | {rep} | {pol[0]} | {pol[1]} |")

    if args.save:
        from sporadic.strategy import save_strategy

        print("strategy saved to", save_strategy(layer, args.save))
    t0 = time.perf_counter()
    ev = edge_trials(agent, args.episodes, seed=args.seed + 1000, time_limit=args.time_limit)
    t_edge = time.perf_counter() - t0
    scripted = ScriptedAgent(world, skills, layer=layer, seed=args.seed)
    ref = edge_trials(scripted, args.episodes, seed=args.seed + 1000, time_limit=args.time_limit)
    ends = {e: ev.end.count(e) for e in sorted(set(ev.end))}
    ok_t = ev.time[ev.success]
    lim = args.time_limit
    print(f"\nedge test ({args.episodes} episodes, {lim:.0f} s limit, {t_edge:.0f} s wall)")
    print("| policy | edge success | median time to the edge |")
    print("|---|---:|---:|")
    med = float(np.median(ok_t)) if ok_t.size else float("nan")
    print(f"| learned strategy | {ev.rate:.2f} | {med:.1f} s |")
    ok_r = ref.time[ref.success]
    med_r = float(np.median(ok_r)) if ok_r.size else float("nan")
    print(f"| scripted rule (reference) | {ref.rate:.2f} | {med_r:.1f} s |")
    print(f"ratio learned/scripted: {ev.rate / max(ref.rate, 1e-9):.2f}; episode ends: {ends}")
    fails = [" > ".join(s[:6]) for s, ok in zip(ev.skills, ev.success, strict=True) if not ok]
    print("skills run in the failed episodes:", "; ".join(fails) or "-")

    def backoffs():
        return sum(getattr(s, "total_backoffs", 0) for s in skills)

    b0 = backoffs()
    lv = live(agent, args.living, seed=args.seed + 2000, battery=args.battery)
    b1 = backoffs()
    lv_off = live(scripted, args.living, seed=args.seed + 2000, battery=args.battery)
    b2 = backoffs()
    print(f"\nliving {args.living:.0f} s from a battery at {args.battery:.2f}")
    print("| policy | battery empty | lowest battery | edges | charging s | approach ball s "
          "| push s | stall back-offs |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for name, r, nb in (("learned, task + energy", lv, b1 - b0),
                        ("scripted rule, never charges", lv_off, b2 - b1)):
        sec = r.skill_seconds
        print(
            f"| {name} | {r.battery_empty} | {r.battery.min():.2f} | {r.edges} | "
            f"{sec.get('approach_charger', 0.0):.0f} | {sec.get('approach_ball', 0.0):.0f} | "
            f"{sec.get('push_ball', 0.0):.0f} | {nb} |"
        )
    print(f"\ntotal wall time {time.perf_counter() - t_all:.0f} s")
    print(
        f"edge_success={ev.rate:.2f} battery_empty={lv.battery_empty} regions={ab.n_regions_} "
        f"charger_reach={reach['random'].rate:.2f} "
        f"charger_reach_behind={reach['behind_platform'].rate:.2f} living_edges={lv.edges}"
    )


if __name__ == "__main__":
    main()
