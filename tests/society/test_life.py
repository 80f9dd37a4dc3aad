"""A society on a tiny budget: 3 robots (one teacher), a minute of simulated life.

Same seed, same society bit for bit; sightings happen and are partial; a society resumed
from a checkpoint ends exactly as the unbroken one; the run directory resumes.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from sporadic.experiments.registry import get, run_experiment
from sporadic.experiments.society import SocietyConfig, _kind, build_society
from sporadic.society import Learner, Teacher, dump_checkpoint, load_checkpoint

TINY = dict(n_robots=3, n_balls=2, approach_ball_traces=100, life_seconds=60.0, own_time=30.0,
            seed=3)
T = 60.0


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("imitators")


@pytest.fixture(scope="module")
def kind(cache):
    return _kind(SocietyConfig(**TINY), cache)


def _state(soc):
    w = soc.world
    return (w.data.qpos.copy(), w.data.qvel.copy(), soc.c.steps_seen.copy(),
            [r.label for r in soc.robots], json.dumps(soc.sighting_rows(), default=str),
            json.dumps(soc.provenance(), default=str),
            [e.battery for e in w.energy_drives])


def _equal(a, b):
    for x, y in zip(a, b, strict=True):
        if isinstance(x, np.ndarray):
            np.testing.assert_array_equal(x, y)
        else:
            assert x == y


def test_same_seed_same_society_and_a_resumed_society_ends_as_the_unbroken_one(kind):
    cfg = SocietyConfig(**TINY)
    a = build_society(cfg, kind)
    assert isinstance(a.robots[0], Teacher) and all(isinstance(r, Learner) for r in a.robots[1:])
    a.run_until(T / 2)
    blob = dump_checkpoint(a)
    half = _state(a)
    a.run_until(T)
    b = build_society(cfg, kind)  # same seed, built afresh
    b.run_until(T / 2)
    _equal(_state(b), half)
    c = load_checkpoint(blob)  # resumed from the checkpoint
    c.run_until(T)
    _equal(_state(c), _state(a))
    # a different seed is a different society
    d = build_society(SocietyConfig(**{**TINY, "seed": 4}), kind)
    assert not np.array_equal(d.world.robot_poses(), build_society(cfg, kind).world.robot_poses())
    # sightings happen, and they are partial
    seen = a.c.steps_seen
    steps = T / a.world.config.control_dt
    assert seen.sum() > 0
    assert (seen / steps).max() < 1.0
    assert a.time == pytest.approx(T)


def test_a_checkpoint_of_another_version_is_refused(kind):
    import pickle

    with pytest.raises(ValueError, match="version"):
        load_checkpoint(pickle.dumps({"version": -1, "payload": None}))


def test_the_run_directory_resumes_from_its_checkpoint_and_ends_the_same(tmp_path, cache):
    exp = get("society")
    assert set(exp.conditions) == {"society", "alone", "teacher_leaves"}
    base = dict(TINY, cache_dir=str(cache), checkpoint_every=10.0, test_every=10.0)
    full = run_experiment(exp, SocietyConfig(**base, horizon=20.0), tmp_path / "full",
                          console=False)
    # a run stopped at its checkpoint (10 s) and started again with the full horizon
    run_experiment(exp, SocietyConfig(**base, horizon=10.0), tmp_path / "cut", console=False)
    again = run_experiment(exp, SocietyConfig(**base, horizon=20.0), tmp_path / "cut",
                           console=False)
    assert again["resumed"] == 1 and full["resumed"] == 0
    for key in ("f_t", "deliveries", "per_learner_hour", "recognized_windows", "bouts"):
        assert again[key] == full[key]
    for name in ("provenance.json", "sightings.json"):
        assert (tmp_path / "cut" / name).read_text() == (tmp_path / "full" / name).read_text()
    assert [p[0] for p in full["f_t"]] == [10.0, 20.0]


def test_an_acquisition_is_one_deeper_than_the_shallowest_robot_it_learned_from(kind, make_hint):
    from sporadic.society import Sighting

    soc = build_society(SocietyConfig(**TINY), kind)
    learner = soc.robots[2]
    for k, (target, depth) in enumerate([(1, 2), (0, 0), (1, -1)]):
        soc.sightings.append(Sighting(observer=2, target=target, time=float(k),
                                      seen_fraction=0.5, n_steps=50, target_depth=depth,
                                      target_lifted=True, n_links=1))
    kind_ = (("h_b",), (1,))
    for k in range(3):
        learner.hints.add(make_hint(0.0, 0.3, 0.0), None, np.zeros(3), np.zeros((3, 6)), k)
    soc._acquired(learner, kind_)
    a = soc.acquisitions[-1]
    assert (a.learner, a.sightings, a.targets, a.target_depths) == (2, [0, 1, 2], [1, 0, 1],
                                                                    [2, 0, -1])
    assert a.depth == learner.depth == 1 and a.kind == "h_b"


@pytest.mark.parametrize("rest_first", [True, False])
def test_a_guided_bout_rests_before_its_first_try_only_when_asked(kind, make_hint, rest_first):
    """With ``rest_first`` a bout begins by resting: paddles closed on whatever the last
    skill left are opened and the lift lowered before the reach, so every trace starts from
    the open gripper its learned skill will start from; without it, it reaches at once."""
    import dataclasses

    from sporadic.skills.wrappers import gripper_at_rest
    from sporadic.society.robots import _Bout

    soc = build_society(SocietyConfig(**TINY), kind)
    learner = soc.robots[1]
    learner.settings = dataclasses.replace(learner.settings, rest_first=rest_first)
    w, i = soc.world, learner.robot
    closed = np.array([0.0, 0.0, 0.3, 0.1])  # paddles closed, lift up
    for _ in range(20):
        cmds = np.tile(np.array([0.0, 0.0, 1.0, 0.0]), (w.n_robots, 1))
        cmds[i] = closed
        w.step(cmds)
    assert not gripper_at_rest(w.actuator_values(i))
    bout = _Bout(learner, make_hint(0.0, 0.3, 0.0), w.perceive(i))
    assert bout.phase == ("rest" if rest_first else "reach")
    if rest_first:
        for _ in range(40):
            cmds = np.tile(np.array([0.0, 0.0, 1.0, 0.0]), (w.n_robots, 1))
            cmds[i] = bout.command(w.perceive(i), w.actuator_values(i))
            rep = w.step(cmds)
            bout.after_step(rep, w.perceive(i), w.actuator_values(i))
            if bout.phase != "rest":
                break
        assert bout.phase == "reach" and gripper_at_rest(w.actuator_values(i))


@pytest.mark.parametrize("h_b", [0.0, 0.3])
def test_a_learner_holding_a_ball_up_carries_it_before_its_next_bout(kind, make_hint, h_b):
    """A bout is due (a hint queued, its pause over): with the gripper empty it begins; with
    a ball held up (the lift just done) the strategy chooses the next skill instead, so that
    the raised ball is carried and not dropped by the bout's rest."""
    import dataclasses

    soc = build_society(SocietyConfig(**TINY), kind)
    learner = soc.robots[1]
    learner.hints.add(make_hint(0.0, 0.3, 0.0), None, np.zeros(3), np.zeros((3, 6)), 0)
    assert learner.wants_to_explore(soc.time + 1e3)
    learner.last_bout_end = soc.time - 1e3
    obs = dataclasses.replace(soc.world.perceive(1), h_b=h_b)
    learner._next(obs)
    if h_b > 0.0:
        assert learner.mode == "live" and learner.bout is None
        assert learner.agent.current is not None and learner.n_bouts == 0
    else:
        assert learner.mode == "bout" and learner.n_bouts == 1


@pytest.mark.slow
def test_a_learner_with_a_hint_explores_in_the_shared_world_while_the_others_live(kind):
    from sporadic.experiments.paper import observe_demonstration
    from sporadic.imitation import gap_hints
    from sporadic.society import RecognitionSettings, recognize_window
    from sporadic.world import WorldConfig

    cfg = SocietyConfig(**TINY, bout_every=1.0)
    soc = build_society(cfg, kind)
    learner = soc.robots[1]
    demo = observe_demonstration(kind.imitator, 0, "lift", cfg.paper())
    rec, sub = recognize_window(kind.imitator.knowledge, demo.observed, WorldConfig(),
                                RecognitionSettings(), np.random.default_rng(0))
    hints = [h for h in gap_hints(rec, sub, moved=kind.moved) if h.goal.novel]
    assert hints and hints[0].goal.dims == ("h_b",)  # the lift, as in the staged experiment
    vec = np.column_stack([np.ones(len(sub)) if f == "battery" else sub.field(f)
                           for f in learner.agent.fields])
    learner.hints.add(hints[0], rec, sub.wellbeing, vec, 0)
    modes = set()
    for _ in range(600):
        soc.step()
        modes.add(learner.mode)
    assert "bout" in modes and learner.n_bouts >= 1
    phases = {learner.bout.phase} if learner.bout else set()
    assert learner.explore_seconds > 0 or phases
    assert soc.robots[2].n_runs > 0 and soc.robots[2].n_bouts == 0  # the other one lives on
    assert soc.time == pytest.approx(60.0)


def test_alone_learners_explore_without_hints_and_learn_only_from_their_own_deliveries(kind):
    """The alone arm: no sight, bouts of random held actions from wherever the robot is."""
    soc = build_society(SocietyConfig(**TINY, arm="alone", bout_every=5.0), kind)
    assert not soc.config.observe
    soc.run_until(40.0)
    learners = soc.learners()
    assert all(r.settings.unguided for r in learners)
    assert sum(r.n_bouts for r in learners) >= len(learners)
    assert all(r.explore_seconds > 0 for r in learners)
    assert soc.sightings == [] and soc.c.recognize_calls.sum() == 0
    traces = [t for r in learners for t in r.parts]
    errors = [e for r in learners for e in r.part_errors]
    assert traces and sum(len(t) for t in traces) > 0
    for t, e in zip(traces, errors, strict=True):
        assert e.shape == (int(t.lengths.sum()),)
    # a learner that delivered nothing has nothing improving: no skill is acquired
    delivered = soc.c.deliveries[[r.robot for r in learners]].sum()
    if delivered == 0:
        assert all(np.all(e == 1.0) for e in errors)
        assert soc.acquisitions == [] and all(r.skill_id is None for r in learners)


def test_a_run_killed_with_sigkill_resumes_and_ends_as_the_unkilled_run(tmp_path, cache, kind):
    """A real ``sporadic society`` process killed (SIGKILL) after its first checkpoint, then
    started again in the same directory, ends with the unkilled run's f(t) and provenance."""
    import os
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    sets = {**TINY, "cache_dir": str(cache), "horizon": 60.0, "checkpoint_every": 10.0,
            "test_every": 20.0}
    exe = str(Path(sys.executable).with_name("sporadic"))

    def cmd(out):
        return [exe, "society", "--out", str(out), "--no-report",
                *[a for k, v in sets.items() for a in ("--set", f"{k}={v}")]]

    full, cut = tmp_path / "full", tmp_path / "cut"
    subprocess.run(cmd(full), check=True, capture_output=True, timeout=900)
    proc = subprocess.Popen(cmd(cut), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    ckpt = cut / "models" / "checkpoint.pkl"
    deadline = time.monotonic() + 600
    while not ckpt.is_file() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL and not (cut / "COMPLETE").exists()
    again = subprocess.run(cmd(cut), capture_output=True, text=True, timeout=900)
    assert again.returncode == 0, again.stderr[-2000:]
    a, b = (json.loads((d / "metrics.json").read_text()) for d in (full, cut))
    assert b["resumed"] == 1 and a["resumed"] == 0
    drop = ("wall_s", "resumed")
    assert {k: v for k, v in a.items() if k not in drop} == \
        {k: v for k, v in b.items() if k not in drop}
    for name in ("provenance.json", "diffusion.json", "sightings.json"):
        assert (cut / name).read_text() == (full / name).read_text()
    assert [p[0] for p in a["f_t"]] == [20.0, 40.0, 60.0]


@pytest.mark.parametrize("back_off", [0.0, 2.0])
def test_a_learner_backs_off_the_platform_edge_after_its_approach_goal(kind, back_off):
    """With ``back_off`` its approach goal ending at the edge is followed by a reversing
    reflex of that many seconds (label ``back_off``), then it lives on; without, it stays."""
    soc = build_society(SocietyConfig(**TINY, back_off=back_off), kind)
    w = soc.world
    (cx, cy), half = w.config.platform_center, 0.5 * w.config.platform_size
    w.reset(robot_poses=[[-4.0, -1.0, 0.0], [cx, cy - half - 1.5, 1.57], [-4.0, 1.0, 0.0]],
            ball_positions=[[-4.0, 4.0], [4.0, -4.0]])
    soc._obs = [w.perceive(i) for i in range(w.n_robots)]
    learner = soc.robots[1]
    goal = learner.agent.skill_names.index("approach_goal")
    learner.agent.start_skill(goal, obs=soc._obs[1])
    k = 0
    while learner.agent.current is not None and k < 900:
        soc.step()
        k += 1
    assert learner.agent.current is None and learner.agent.runs[-1].skill == goal
    gap = w.arena.platform_gap(w.robot_pose(1)[:2])
    assert gap < 0.6  # it ended at the edge
    if back_off == 0.0:
        assert learner.mode != "back" and learner.n_back_offs == 0
        return
    assert learner.mode == "back" and learner.label == "back_off"
    labels = []
    for _ in range(round(back_off / w.config.control_dt)):
        labels.append(learner.label)
        soc.step()
    assert set(labels) == {"back_off"} and learner.n_back_offs == 1
    assert w.arena.platform_gap(w.robot_pose(1)[:2]) > gap + 0.3  # it left the edge
    soc.step()
    assert learner.mode == "live"


@pytest.mark.parametrize("radius", [0.0, 1.0])
def test_a_charging_pad_serves_three_low_robots_at_once_and_each_charges_full(kind, radius):
    """``charger_radius``: every robot's charger stops inside the pad's rim, so three robots
    that need to charge at once all charge; on the world's 0.4 m spot one fits at a time,
    and in the same 120 s they do not all get charged."""
    cfg = SocietyConfig(**TINY, charger_radius=radius, charger_unstick=True, forget=30.0)
    soc = build_society(cfg, kind)
    w = soc.world
    assert w.config.charger_radius == (radius or 0.4) and soc.config.sight.forget == 30.0
    cx, cy = w.charger_center
    # the three start 2.5 m from the pad on three sides, facing away, nearly empty
    w.reset(robot_poses=[[cx + 2.5, cy, 3.14], [cx, cy + 2.5, -1.57], [cx + 1.8, cy + 1.8, 0.0]],
            ball_positions=[[3.0, 4.0], [4.0, -4.0]])
    for e in w.energy_drives:
        e.battery = 0.2
    soc._obs = [w.perceive(i) for i in range(w.n_robots)]
    for r in soc.robots:  # the stall reflex around a charger that docks 0.15 m inside the rim
        assert r.charger.skill.dock_radius == pytest.approx(radius - 0.15 if radius else 0.15)
    charging = np.zeros(3, dtype=int)
    for _ in range(round(120.0 / w.config.control_dt)):
        before = [e.battery for e in w.energy_drives]
        soc.step()
        charging += np.array([e.battery for e in w.energy_drives]) > np.array(before)
    assert not soc.c.battery_empty_steps.any()
    full = min(e.battery for e in w.energy_drives) > 0.9
    if radius == 0.0:
        assert not full  # one at a time: 0.2 -> full takes 48 s each
        return
    # every one charged on the pad (at 1/60 a second: 0.2 -> full in 48 s)
    assert np.all(charging * w.config.control_dt > 30.0), charging
    assert full


@pytest.mark.parametrize("give_up_after", [0, 2])
def test_a_learner_gives_up_a_hint_whose_start_it_never_reaches(kind, give_up_after):
    """Bouts that never reach the start (a window seen in part put it where the robot cannot
    be) count up; after ``give_up_after`` in a row the gap's hints are dropped, its traces
    kept, and it explores no more until another sighting; a bout that reaches resets."""
    from types import SimpleNamespace as NS

    soc = build_society(SocietyConfig(**TINY, give_up_after=give_up_after), kind)
    learner = soc.robots[1]
    goal = NS(novel=True)
    start = NS(obs=np.array([0.0, -0.4, 0.45, 0.0, 1.0, 0.2]))  # the ball in view
    entry = NS(sighting=7, hint=NS(goal=goal, link=NS(t_start=10, t_end=40), start=start))
    k = (("h_b",), (1,))
    learner.hints.entries[k] = [entry]
    learner.kind_explored = k

    def bout(reached):
        return NS(hint=entry.hint, seconds=30.0, n_reached=reached, take=lambda: None)

    for reached in (0, 1, 0):  # a reach in between starts the count again
        learner.bout = bout(reached)
        learner._end_bout()
    assert k in learner.hints.entries and learner.unreached_bouts == 1
    assert learner.wants_to_explore(soc.time + 100.0)
    learner.bout = bout(0)
    learner._end_bout()
    if give_up_after == 0:  # never gives up
        assert k in learner.hints.entries and learner.given_up == []
        return
    assert k not in learner.hints.entries and learner.unreached_bouts == 0
    assert learner.given_up == [{"time": soc.time, "kind": k, "sightings": [7]}]
    assert not learner.wants_to_explore(soc.time + 100.0)
    assert learner.explore_seconds == pytest.approx(4 * 30.0)



@pytest.mark.parametrize("delivery_task", [True, False])
def test_a_learner_that_acquires_a_skill_becomes_an_agent_of_the_delivery_task(kind,
                                                                               delivery_task):
    """As the guided experiment's imitator: no edge reward from then on, and the edge rewards
    of its life before (every task reward it had, since it could not lift) forgotten."""
    import dataclasses
    from types import SimpleNamespace

    soc = build_society(SocietyConfig(**TINY), kind)
    learner = soc.robots[1]
    learner.settings = dataclasses.replace(learner.settings, delivery_task=delivery_task)
    a = learner.agent
    v = a.vector(soc.world.perceive(1))
    for _ in range(3):  # pushes to the edge in its life so far (0.5 each)
        a.layer.record(v, 1, v, [0.5, -0.01], 3.0)
    log = a.layer.log
    before = log.rewards[:, 0].copy()
    adapt = a.adapt_every
    assert a.rewards.edge > 0 and (before == 0.5).sum() >= 3 and adapt > 0
    lift = SimpleNamespace(name="learned_h_b", error=lambda obs: 0.0, start=lambda obs: None,
                           act=lambda obs, actuators: np.zeros(4), done=lambda obs: True)
    fit = SimpleNamespace(n_improving=3, skill=lift)
    learner._take(fit, (("h_b",), (1,)), lambda: a.add_skill(fit.skill))
    assert learner.skill_id == 2 and learner.can_lift
    if delivery_task:
        assert a.rewards.edge == 0.0 and a.rewards.edge_reach == learner.settings.edge_reach
        assert a.adapt_every == 0  # its regions stay as they are
        assert np.all(a.layer.log.rewards[:, 0] == 0.0)
        assert np.isfinite(a.layer.strategies.q_).any()
    else:
        assert a.rewards.edge > 0 and a.adapt_every == adapt
        np.testing.assert_array_equal(a.layer.log.rewards[:, 0], before)
