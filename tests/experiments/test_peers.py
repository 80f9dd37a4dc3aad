"""The peers' adapter: the env from the imitator's starts, the guided test protocol, BC, BCO, SB3.

The deep-RL tests need the ``peers`` extra (``make test-slow`` installs it) and are slow;
the others need no torch.
"""

import json
import math

import numpy as np
import pytest

from sporadic.experiments import peers as P
from sporadic.experiments.guided import GuidedConfig, task_test
from sporadic.experiments.registry import run_experiment
from sporadic.skills.demonstrators import ScriptedDemonstrator
from sporadic.skills.explore import place_ball_in_view
from sporadic.strategy.agent import Agent
from sporadic.world import World


def test_env_starts_with_the_ball_in_view_and_is_deterministic():
    env = P.make_env(shaping=1.0)
    firsts = []
    for seed in (0, 1, 0):
        obs, _ = env.reset(seed=seed)
        assert obs[6] == 1.0 and env.unwrapped.world.perceive(0).ball_in_view
        firsts.append(obs)
    np.testing.assert_array_equal(firsts[0], firsts[2])
    assert not np.array_equal(firsts[0], firsts[1])
    assert env.spec.max_episode_steps == 600  # 60 s, the imitator's episodes


def test_policy_observation_is_the_envs_own_vector():
    env = P.make_env()
    env.reset(seed=3)
    w = env.unwrapped.world
    for _ in range(40):
        obs, *_ = env.step(env.action_space.sample())
        own = P.env_observation(w.perceive(0), w.actuator_values(0), env.observation_space)
        np.testing.assert_array_equal(obs, own)


class Recording:
    """A policy that stands still and notes each episode's first observation."""

    def __init__(self):
        self.starts = []

    def reset(self, obs):
        self.starts.append(obs.vector())

    def __call__(self, obs, actuators):
        return np.array([0.0, 0.0, 1.0, 0.0])


def test_evaluation_uses_the_guided_final_tests_starts_and_limits():
    rec = Recording()
    res = P.evaluate(rec, seed=5, n_test=3, test_time=2.0)
    # the guided experiment's final test: starts with a ball in view from [seed, 98]
    world, rng = World(), np.random.default_rng([5, 98])
    expected = []
    for _ in range(3):
        place_ball_in_view(world, rng)
        expected.append(world.perceive(0).vector())
    np.testing.assert_allclose(np.array(rec.starts), np.array(expected))
    assert not res.success.any()
    np.testing.assert_allclose(res.time, 2.0)
    # and the same function the guided learner is tested with
    agent = Agent(World(), [P.PolicySkill(Recording())], skill_timeout=2.0)
    direct = task_test(agent, GuidedConfig(seed=5, n_final=3, test_time=2.0), final=True)
    np.testing.assert_array_equal(direct.time, res.time)


def test_scripted_demonstrator_as_a_policy_delivers_in_the_test():
    # the delivery rule of the test counts a policy that delivers
    world = World()
    demo = ScriptedDemonstrator.from_world(world)
    res = P.evaluate(demo, seed=0, n_test=3)
    assert res.rate >= 2 / 3
    assert np.all(res.time[res.success] < 60.0)


def test_bc_clone_recovers_the_demonstrators_commands():
    X, Y, tried = P.demonstrations(2, seed=0)
    assert tried >= 2 and X.shape[1] == 14 and Y.shape == (X.shape[0], 4)
    n = X.shape[0] // 2
    est = P.clone(X[:n], Y[:n],
                  bounds=P.state_bounds(P.make_env().observation_space), seed=0)
    const_in = np.abs(Y[:n].mean(axis=0) - Y[:n]).mean(axis=0)
    err_in = np.abs(est.predict(X[:n]) - Y[:n]).mean(axis=0)
    # v, paddle, lift (omega is 0 but for a few turns: a constant is already close)
    assert np.all(err_in[[0, 2, 3]] < 0.8 * const_in[[0, 2, 3]]), (err_in, const_in)
    # on the other half: the lift, which follows the perception (ball in the paddles), too
    err = np.abs(est.predict(X[n:]) - Y[n:]).mean(axis=0)
    const = np.abs(Y[:n].mean(axis=0) - Y[n:]).mean(axis=0)
    assert err[3] < 0.7 * const[3], (err, const)


@pytest.mark.slow
def test_bco_inverse_dynamics_explains_own_exploration():
    S, A, S1, I1 = P.explore_random(600.0, seed=0)
    assert S.shape == (6000, len(P.DEMO_STATE)) and A.shape == I1.shape == (6000, 4)
    n = 4800
    idm = P.fit_inverse_dynamics(S[:n], I1[:n], S1[:n], seed=0)
    pred = idm.predict(P.idm_features(S[n:], S1[n:]))
    err = np.abs(pred - I1[n:]).mean(axis=0)
    const = np.abs(I1[:n].mean(axis=0) - I1[n:]).mean(axis=0)
    # the wheels show in the next observation (the platform's distance and bearing)
    assert err[0] < 0.7 * const[0] and err[1] < 0.7 * const[1], (err, const)


def test_seconds_to_goal_reads_the_first_test_at_the_goal():
    c = [{"seconds": 0.0, "success": 0.0}, {"seconds": 5.0, "success": 0.8},
         {"seconds": 9.0, "success": 0.9}]
    assert P.seconds_to_goal(c) == 5.0
    assert math.isinf(P.seconds_to_goal(c[:1]))


def test_bc_trial_is_a_registered_sweep_arm(tmp_path):
    m = run_experiment("peers", P.PeersConfig(peer="bc", n_demos=1, n_test=2, test_time=20.0),
                       tmp_path / "bc", console=False)
    assert m["seconds"] == 0.0 and len(m["curve"]) == 1 and m["n_samples"] > 50
    assert P.CONDITIONS["bc10"] == {"peer": "bc", "n_demos": 10}


@pytest.mark.slow
@pytest.mark.parametrize("peer, steps", [("ppo_shaped", 2048), ("sac_shaped", 300)])
def test_sb3_learns_is_tested_and_resumes_from_its_checkpoint(tmp_path, peer, steps):
    pytest.importorskip("stable_baselines3", reason="the peers extra (make test-slow)")
    cfg = P.PeersConfig(peer=peer, steps=steps, eval_every=steps, n_test=2, test_time=10.0)
    out = tmp_path / "runs" / "short"
    m = run_experiment("peers", cfg, out, console=False)
    assert [p["seconds"] for p in m["curve"]] == [0.0, pytest.approx(steps * 0.1)]
    ckpt = out / "sb3" / P.CHECKPOINT["model"]
    assert ckpt.exists()
    # resume with a larger budget: from the checkpoint's steps, one more test
    longer = P.PeersConfig(peer=peer, steps=2 * steps, eval_every=steps, n_test=2,
                           test_time=10.0)
    m2 = run_experiment("peers", longer, out, console=False)
    assert [p["seconds"] for p in m2["curve"]] == [0.0, pytest.approx(steps * 0.1),
                                                   pytest.approx(2 * steps * 0.1)]
    assert m2["curve"][:2] == m["curve"]
    assert f"resumed at {steps} steps" in (out / "run.log").read_text()
    assert json.loads((out / "sb3" / P.CHECKPOINT["curve"]).read_text()) == m2["curve"]
    # a sweep names a larger budget's trial anew: it goes on from its sibling's checkpoint
    # (the furthest that fits), and a checkpoint of another config is not taken
    other = P.PeersConfig(peer=peer, steps=2 * steps, eval_every=steps, n_test=2,
                          test_time=10.0, shaping=0.5)
    assert P._find_checkpoint(other, type("R", (), {"path": tmp_path / "runs" / "x"})) is None
    ext = P.PeersConfig(peer=peer, steps=3 * steps, eval_every=steps, n_test=2,
                        test_time=10.0)
    m3 = run_experiment("peers", ext, tmp_path / "runs" / "extended", console=False)
    log = (tmp_path / "runs" / "extended" / "run.log").read_text()
    assert "continuing from the checkpoint of short" in log
    assert f"resumed at {2 * steps} steps" in log
    assert m3["curve"][:3] == m2["curve"] and len(m3["curve"]) == 4
    assert json.loads((out / "sb3" / P.CHECKPOINT["meta"]).read_text())["num_timesteps"] == \
        2 * steps  # the sibling is left as it was


@pytest.mark.slow
def test_ppo_on_the_shaped_reward_raises_its_return():
    pytest.importorskip("stable_baselines3", reason="the peers extra (make test-slow)")
    import stable_baselines3 as sb3
    from stable_baselines3.common.evaluation import evaluate_policy

    env = P.make_env(shaping=1.0, episode_time=20.0)
    env.reset(seed=0)
    model = sb3.PPO("MlpPolicy", env, seed=0, device="cpu", n_steps=1024)
    before, _ = evaluate_policy(model, env, n_eval_episodes=8, deterministic=True)
    model.learn(12_288)
    after, _ = evaluate_policy(model, env, n_eval_episodes=8, deterministic=True)
    assert after > before, (before, after)


def _bench():
    """benchmarks/peers.py as a module (no SB3 needed to import it)."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "benchmarks" / "peers.py"
    spec = importlib.util.spec_from_file_location("peers_bench", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_benchmark_starts_trials_by_arm_or_by_seed():
    bench = _bench()
    assert bench.trial_order("bc1,ppo_shaped", 0, 2, "arm") == [
        ("bc1", 0), ("bc1", 1), ("ppo_shaped", 0), ("ppo_shaped", 1)]
    assert bench.trial_order("bc1,ppo_shaped", 5, 2, "seed") == [
        ("bc1", 5), ("ppo_shaped", 5), ("bc1", 6), ("ppo_shaped", 6)]
    with pytest.raises(SystemExit, match="unknown.*ppo"):
        bench.trial_order("bc1,ppo", 0, 1, "arm")
    with pytest.raises(SystemExit, match="--order"):
        bench.trial_order("bc1", 0, 1, "random")
    assert bench.seed_ranges([3002, 3000, 3001, 3005, 3007, 3008]) == "3000-3002,3005,3007-3008"


def test_curves_are_read_from_a_sweep_and_from_per_trial_sweeps(tmp_path, monkeypatch):
    from sporadic.experiments.registry import sweep_experiment

    # the layouts are the sweep's; the trial is a stand-in for BC (a real one is
    # test_bc_trial_is_a_registered_sweep_arm): a curve of its own per seed, at once
    def fake_bc(config, run):
        return {"curve": [{"seconds": 0.0, "success": config.seed / 10 + config.n_demos / 100}]}

    monkeypatch.setattr(P, "_bc", fake_bc)
    cfg = P.PeersConfig(n_test=2, test_time=20.0)
    # the benchmark's layout (a sweep per trial, in <condition>-s<seed>/) and a single sweep's
    for seed in (0, 1):
        sweep_experiment("peers", cfg, [seed], tmp_path / "per_trial" / f"bc1-s{seed}",
                         conditions=["bc1"], backend="serial", progress=False, console=False)
    sweep_experiment("peers", cfg, [0, 1], tmp_path / "single", conditions=["bc1"],
                     backend="serial", progress=False, console=False)
    per_trial, single = (P.load_curves(tmp_path / d) for d in ("per_trial", "single"))
    assert sorted(r["config"]["seed"] for r in per_trial["bc"]) == [0, 1]
    for r in per_trial["bc"]:
        assert not r["partial"] and r["config"]["n_demos"] == 1
        assert r["curve"] == [{"seconds": 0.0, "success": r["config"]["seed"] / 10 + 0.01}]
    # the same trials give the same curves in either layout
    assert [r["curve"] for r in per_trial["bc"]] == [r["curve"] for r in single["bc"]]
    assert P.load_curves(tmp_path / "absent") == {}
    # a deep-RL trial stopped before its end: the curve of its checkpoint, marked partial
    stopped = tmp_path / "per_trial" / "ppo_shaped-s0" / "runs" / "ppo_shaped-s0-x"
    (stopped / "sb3").mkdir(parents=True)
    (stopped / "config.json").write_text(json.dumps(
        {"config": {"peer": "ppo_shaped", "seed": 0}}))
    part = [{"seconds": 0.0, "success": 0.0}, {"seconds": 1433.6, "success": 0.05}]
    (stopped / "sb3" / P.CHECKPOINT["curve"]).write_text(json.dumps(part))
    got = P.load_curves(tmp_path / "per_trial")
    assert got["ppo_shaped"] == [{"config": {"peer": "ppo_shaped", "seed": 0}, "curve": part,
                                  "partial": True}]
    # the same learner given a larger budget went on beside it: the furthest run is read
    longer = stopped.parent / "ppo_shaped-s0-y"
    (longer / "sb3").mkdir(parents=True)
    (longer / "config.json").write_text(json.dumps(
        {"config": {"peer": "ppo_shaped", "seed": 0, "steps": 100_000}}))
    more = [*part, {"seconds": 5120.0, "success": 0.1}]
    (longer / "sb3" / P.CHECKPOINT["curve"]).write_text(json.dumps(more))
    assert [r["curve"] for r in P.load_curves(tmp_path / "per_trial")["ppo_shaped"]] == [more]
    (longer / "config.json").write_text(json.dumps(
        {"config": {"peer": "ppo_shaped", "seed": 1, "steps": 100_000}}))  # another seed
    assert len(P.load_curves(tmp_path / "per_trial")["ppo_shaped"]) == 2
    (longer / "config.json").unlink()
    # and a record of what was read reads back the same (benchmarks/peers.py --record)
    (tmp_path / "record.json").write_text(json.dumps(got))
    assert P.load_curves(tmp_path / "record.json") == got


def test_deep_rl_tests_on_its_schedule_and_at_the_given_steps():
    cfg = P.PeersConfig(steps=150_000, eval_every=50_000, eval_at=(14_130,))
    done, tests = 0, []
    while done < cfg.steps:
        done = cfg.next_test(done)
        tests.append(done)
    assert tests == [14_130, 50_000, 100_000, 150_000]
    # PPO learns whole rollouts: from 14,336 steps the next test is the schedule's
    assert cfg.next_test(14_336) == 50_000 and cfg.next_test(0) == 14_130
    assert P.PeersConfig(steps=30_000, eval_every=50_000).next_test(0) == 30_000
    with pytest.raises(ValueError, match="eval_at"):
        P.PeersConfig(eval_at=(0,))


def test_report_reads_the_guided_record_and_the_test_at_the_guided_budget():
    bench = _bench()
    rows = bench._guided_rows([bench.REPO / "benchmarks" / "data" / "guided-3000.json"])
    g = rows["guided"]
    assert sorted(r["seed"] for r in g) == list(range(3000, 3020))
    km = guided_km(g)
    # the figures of docs/results.md, "Re-measured on fresh seeds" (session 11's measurement)
    assert (km.median, km.low, km.high, km.n_reached) == (1413.5, 966.8, 2460.6, 18)
    assert np.mean([r["final_success"] for r in g]) == pytest.approx(0.8875)
    u = rows["unguided"]  # the same fresh seeds, session 10: none reached 80 % by 4,000 s
    assert sorted(r["seed"] for r in u) == list(range(3000, 3020))
    ku = guided_km(u)
    assert ku.n_reached == 0 and not ku.reached_median and ku.n == 20
    assert all(p["success"] == 0.0 for r in u for p in r["curve"])
    assert sum(r["n_events"] for r in u) == 0 and sum(r["traces_spent"] for r in u) == 4567
    curve = [{"seconds": 0.0, "success": 0.0}, {"seconds": 1433.6, "success": 0.1},
             {"seconds": 5120.0, "success": 0.9}]
    assert bench.first_test_at(curve, 1413.0) == (1433.6, 0.1)
    assert bench.first_test_at(curve[::2], 1413.0) == (0.0, 0.0)  # none near: the one before
    pooled = bench.bco_curves([{"config": {"seed": 1}, "curve": [{"seconds": 2e3, "success": 0}]}],
                              [{"config": {"seed": 1}, "curve": [{"seconds": 2e4, "success": 0}]}])
    assert [p["seconds"] for p in pooled[0]["curve"]] == [2e3, 2e4]


def guided_km(rows):
    from sporadic.experiments.censored import time_to_goal

    return time_to_goal([r["seconds_to_goal"] if r["reached"] else r["seconds_censored"]
                         for r in rows], [r["reached"] for r in rows])


def test_a_checkpoint_is_resumed_for_the_same_learner_whatever_its_budget_and_tests(tmp_path):
    done = P.PeersConfig(peer="ppo_shaped", steps=14_130, eval_every=50_000)
    folder = tmp_path / "sb3"
    folder.mkdir()
    for k in ("model", "curve"):
        (folder / P.CHECKPOINT[k]).write_text("{}")
    (folder / P.CHECKPOINT["meta"]).write_text(json.dumps(
        {"config": json.loads(json.dumps(P._resumable(done))), "num_timesteps": 14_336}))
    longer = P.PeersConfig(peer="ppo_shaped", steps=150_000, eval_every=25_000,
                           eval_at=(14_130,), n_test=5)
    assert P._checkpoint_steps(folder, longer) == 14_336
    # not another learner, nor a run that has gone past the budget asked for
    assert P._checkpoint_steps(folder, P.PeersConfig(peer="ppo_sparse", steps=150_000)) is None
    assert P._checkpoint_steps(folder, P.PeersConfig(peer="ppo_shaped", steps=150_000,
                                                     seed=1)) is None
    assert P._checkpoint_steps(folder, P.PeersConfig(peer="ppo_shaped", steps=10_000)) is None
    (folder / P.CHECKPOINT["model"]).unlink()  # incomplete: not resumed
    assert P._checkpoint_steps(folder, longer) is None
