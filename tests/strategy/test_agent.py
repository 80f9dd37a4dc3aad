"""The agent living in the world: runs, experience log, determinism, growth, imitation credit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sporadic.skills import VoteModel
from sporadic.strategy import (
    END_REASONS,
    Agent,
    ExplorationRule,
    RewardRule,
    edge_trials,
    imitator_skills,
    live,
    region_vector,
    train_agent,
)
from sporadic.world import CONTROL_DT, World
from sporadic.world.perception import OBS_ALL_FIELDS


class Spin:
    """A tiny skill: turn on the spot for ``n`` steps (error: the platform's bearing)."""

    def __init__(self, name: str = "spin", n: int = 5, command=(0.0, 1.0, 1.0, 0.0)):
        self.name, self.n, self.command = name, n, np.asarray(command, dtype=float)

    def error(self, obs):
        return abs(obs.theta_z)

    def start(self, obs):
        self.k = 0

    def act(self, obs, actuators):
        self.k += 1
        return self.command.copy()

    def done(self, obs):
        return self.k >= self.n


def small_agent(seed=0, **kw):
    world = World()
    world.reset(seed=seed)
    kw.setdefault("skill_timeout", 8.0)
    return Agent(world, imitator_skills(handcrafted_charger=True), seed=seed, **kw)


@pytest.fixture(scope="module")
def trained():
    """A short life: 60 simulated seconds, runs cut at 8 s."""
    agent = small_agent(0)
    layer, log = train_agent(None, None, 60.0, seed=1, progress=False, agent=agent)
    return agent, layer, log


def test_experiences_are_consistent_with_the_runs(trained):
    agent, layer, log = trained
    runs = agent.runs
    assert len(runs) == len(layer.log) == log.t.size >= 3
    lg = layer.log
    dur = np.array([r.duration for r in runs])
    steps = np.array([r.n_steps for r in runs])
    assert np.all(dur > 0)
    np.testing.assert_allclose(dur, steps * CONTROL_DT)  # seconds of simulated time
    np.testing.assert_allclose(lg.duration, dur)
    assert lg.action.tolist() == [r.skill for r in runs]
    np.testing.assert_array_equal(lg.obs_from, np.stack([r.vec_from for r in runs]))
    np.testing.assert_array_equal(lg.obs_to, np.stack([r.vec_to for r in runs]))
    np.testing.assert_allclose(lg.rewards, np.stack([r.rewards for r in runs]))
    assert np.all(np.isfinite(lg.rewards))
    # age and the learning log's clock add up
    np.testing.assert_allclose(log.t, np.cumsum(dur))
    np.testing.assert_allclose(agent.age, dur.sum())
    # regions are valid SMDP states of the final model
    S = layer.abstraction.n_regions_
    assert layer.model.n_states_ == S
    assert np.all((layer.model.regions_from_ >= 0) & (layer.model.regions_from_ < S))
    assert np.all((layer.model.regions_to_ >= 0) & (layer.model.regions_to_ < S))
    assert np.all(log.n_regions >= 1)
    assert all(r.end in END_REASONS for r in runs)
    # a run's successor is the next run's start within an episode
    for a, b in zip(runs[:-1], runs[1:], strict=True):
        if not a.ends_episode and b.t_start == pytest.approx(a.t_start + a.duration):
            np.testing.assert_array_equal(a.vec_to, b.vec_from)


def test_step_records_chain_within_each_run(trained):
    agent, _, _ = trained
    a = agent.step_arrays()
    N = int(sum(r.n_steps for r in agent.runs))
    assert a["run"].shape == a["skill"].shape == (N,)
    assert a["error_before"].shape == a["error_after"].shape == (N, agent.n_skills)
    assert a["obs_before"].shape == a["obs_after"].shape == (N, len(OBS_ALL_FIELDS))
    same = a["run"][1:] == a["run"][:-1]
    np.testing.assert_array_equal(a["error_before"][1:][same], a["error_after"][:-1][same])
    np.testing.assert_array_equal(a["obs_before"][1:][same], a["obs_after"][:-1][same])
    # errors are the skills' own error functions of the recorded observations
    k = N // 2
    obs_idx = {f: i for i, f in enumerate(OBS_ALL_FIELDS)}
    for b, sk in enumerate(agent.skills):
        vec = a["obs_after"][k]
        from sporadic.world import Observation

        o = Observation(
            **{
                f: (bool(vec[i]) if f == "ball_in_view" else float(vec[i]))
                for f, i in obs_idx.items()
            }
        )
        assert a["error_after"][k, b] == pytest.approx(sk.error(o))
    for b in range(agent.n_skills):
        own, null = agent.delta_errors(b), agent.null_delta_errors(b)
        assert own.size == int((a["skill"] == b).sum())
        assert own.size + null.size == N


def test_error_traces_give_the_same_changes_as_delta_errors(trained):
    from sporadic.skills import delta_errors

    agent, _, _ = trained
    for b in range(agent.n_skills):
        errors, lengths = agent.error_traces(b)
        assert lengths.sum() == errors.size
        assert lengths.size == sum(r.skill == b for r in agent.runs)
        np.testing.assert_array_equal(delta_errors(errors, lengths), agent.delta_errors(b))


def test_vote_model_calibrates_on_the_agents_own_error_changes(trained):
    agent, _, _ = trained
    b = int(np.bincount(agent.step_arrays()["skill"]).argmax())
    d = agent.delta_errors(b)
    vm = VoteModel().fit(d)
    assert vm.n_ == d.size
    v = vm.vote_deltas(d)
    assert np.all((v > 0) & (v < 1))


def test_same_seed_same_life():
    logs = []
    for _ in range(2):
        agent = small_agent(3)
        layer, log = train_agent(None, None, 30.0, seed=4, progress=False, agent=agent)
        logs.append((layer.log.get_state(), log, agent.step_arrays()))
    (s1, l1, a1), (s2, l2, a2) = logs
    for k in s1:
        np.testing.assert_array_equal(s1[k], s2[k])
    np.testing.assert_array_equal(l1.n_regions, l2.n_regions)
    assert l1.episode_end == l2.episode_end
    for k in a1:
        np.testing.assert_array_equal(a1[k], a2[k])


def test_a_different_seed_lives_differently():
    a, b = small_agent(3), small_agent(3)
    la, _ = train_agent(None, None, 20.0, seed=4, progress=False, agent=a)
    lb, _ = train_agent(None, None, 20.0, seed=5, progress=False, agent=b)
    assert not np.array_equal(la.log.obs_from[:1], lb.log.obs_from[:1])


def test_add_skill_makes_a_new_action_that_is_tried_and_learned():
    agent = small_agent(0, exploration=ExplorationRule(optimism=1.0, optimism_time=1e9))
    for _ in range(3):
        agent.step()
    new = agent.add_skill(Spin())
    assert new == 3 and agent.n_skills == 4 and agent.skill_names[-1] == "spin"
    assert agent.layer.model.n_actions_ == 4
    # untried everywhere: optimism takes it in the current region
    run = agent.step()
    assert run.skill == new and run.chosen == "optimism"
    assert run.n_steps == 5 and run.duration == pytest.approx(0.5)
    assert agent.layer.log.action[-1] == new
    assert agent.layer.model.visits_[:, new].sum() == pytest.approx(1.0)
    # the new skill's errors are recorded from now on, NaN before
    a = agent.step_arrays()
    assert np.isnan(a["error_before"][a["run"] < len(agent.runs) - 1, new]).all()
    assert np.isfinite(a["error_before"][a["run"] == len(agent.runs) - 1, new]).all()


@pytest.mark.parametrize("clock", [False, True])
def test_a_skill_added_late_is_tried_with_its_own_clock(clock):
    # an agent hours old: with the agent's clock the optimism has decayed (exp(-10) ~ 5e-5),
    # with the skill's own clock a skill just added is tried where it is untried
    rule = ExplorationRule(epsilon=0.0, epsilon_min=0.0, optimism=1.0, optimism_time=3600.0,
                           new_skill_clock=clock)
    agent = small_agent(0, exploration=rule)
    agent.step()
    agent.age = 36000.0
    new = agent.add_skill(Spin())
    assert agent.skill_born == [0.0, 0.0, 0.0, 36000.0]
    picks = [agent.choose(agent.observe())[0] for _ in range(50)]
    if clock:
        assert picks.count(new) == 50
    else:
        assert picks.count(new) == 0
    # the skills it began with keep the agent's clock: nothing untried of theirs is taken
    agent.age = 36000.0 + 1e6
    assert agent.exploration.optimism_at(agent.age - agent.skill_born[new]) < 1e-100


def test_a_skill_added_late_reopens_the_untried_pairs_of_the_old_skills():
    # with new_skill_reopens the skills it began with run on the newest skill's clock: an
    # old skill untried in this region is tried again after the addition (never before)
    rule = ExplorationRule(epsilon=0.0, epsilon_min=0.0, optimism=1.0, optimism_time=3600.0,
                           new_skill_clock=True, new_skill_reopens=True)
    agent = small_agent(0, exploration=rule)
    first = agent.step().skill
    agent.age = 36000.0
    obs = agent.observe()
    region = agent.region(obs)
    old_untried = [b for b in range(3) if agent.layer.model.visits_[region, b] < 1.0]
    assert first not in old_untried and len(old_untried) == 2
    before = [agent.choose(obs)[1] for _ in range(50)]
    assert "optimism" not in before  # exp(-10): an old agent does not explore
    new = agent.add_skill(Spin())
    picks = [agent.choose(obs) for _ in range(200)]
    assert all(how == "optimism" for _, how in picks)
    assert {b for b, _ in picks} == {*old_untried, new}
    # the clock runs on: an hour later the probability is exp(-1) for all of them
    p = rule.optimism_of(36000.0 + 3600.0, agent.skill_born)
    np.testing.assert_allclose(p, np.exp(-1.0))
    off = ExplorationRule(new_skill_clock=True).optimism_of(39600.0, agent.skill_born)
    np.testing.assert_allclose(off, [np.exp(-11.0)] * 3 + [np.exp(-1.0)])


def test_greedy_choice_follows_the_weighted_values():
    agent = small_agent(0)
    obs = agent.observe()
    v = agent.vector(obs)
    # skill 1 from here gets a task reward, the others nothing; energy indifferent
    for b, r in ((0, 0.0), (1, 1.0), (2, 0.0)):
        for _ in range(3):
            agent.layer.record(v, b, v + 0.0, [r, 0.0], 2.0)
    b, how = agent.choose(obs, explore=False)
    assert (b, how) == (1, "greedy")


def test_a_noop_skill_is_not_chosen_again_right_away():
    agent = small_agent(0, exploration=ExplorationRule(epsilon=0.0, epsilon_min=0.0, optimism=0.0))
    agent.add_skill(Spin("blink", n=1, command=(0.0, 0.0, 1.0, 0.0)))
    run = agent.run_skill(3)
    assert run.end == "done" and run.duration == pytest.approx(0.1)
    for _ in range(5):
        b, _ = agent.choose()
        assert b != 3


def test_credit_logs_imitation_transitions_between_observations():
    agent = small_agent(0)
    for _ in range(2):
        agent.step()
    O = np.stack([r.vec_from for r in agent.runs] + [agent.runs[-1].vec_to])  # noqa: E741
    s = agent.layer.region_of(O)
    Gamma = [(int(s[0]), 1, int(s[1]), 0, 1), (int(s[1]), 0, int(s[2]), 1, 2)]
    before = agent.layer.model.visits_.copy()
    n = agent.credit(Gamma, observations=O, weight=0.5)
    assert n == 2
    src = agent.layer.log.source_mask("imitation")
    assert src.sum() == 2
    np.testing.assert_allclose(agent.layer.log.duration[src], [CONTROL_DT, CONTROL_DT])
    gain = agent.layer.model.visits_ - before
    assert gain.sum() == pytest.approx(1.0)
    assert gain[s[0], 1] >= 0.5


def test_credit_without_observations_uses_region_representatives():
    agent = small_agent(0)
    agent.step()
    r = agent.runs[0]
    n = agent.credit([(r.region_from, 2, r.region_to, 10, 40)], rewards=[[0.5, 0.0]], weight=1.0)
    assert n == 1
    log = agent.layer.log
    assert log.source[-1] == 1 and log.action[-1] == 2
    assert log.duration[-1] == pytest.approx(3.0)
    np.testing.assert_allclose(log.rewards[-1], [0.5, 0.0])


@pytest.mark.parametrize(
    "call, err",
    [
        (lambda a: a.run_skill(7), ValueError),
        (lambda a: a.run_skill(True), TypeError),
        (lambda a: a.run_skill(1.0), TypeError),
        (lambda a: a.credit([(0, 9, 0, 0, 1)]), ValueError),
        (lambda a: a.credit([(0, 0, 99, 0, 1)]), ValueError),
        (lambda a: a.credit([(0, 0, 0, 3, 3)]), ValueError),
        (lambda a: a.credit([(0, 0, 0, 0, 1)], rewards=[[np.nan, 0.0]]), ValueError),
        (lambda a: a.credit([(0, 0, 0, 0, 1)], observations=np.full((2, 5), np.nan)), ValueError),
        (lambda a: a.credit([(0, 0, 0, 0, 5)], observations=np.zeros((2, 5))), ValueError),
        (lambda a: a.add_skill(Spin("push_ball")), ValueError),
        (lambda a: a.add_skill(object()), TypeError),
    ],
)
def test_bad_input_is_rejected_with_a_clear_error(call, err):
    agent = small_agent(0)
    agent.step()
    with pytest.raises(err):
        call(agent)


def test_unknown_skill_id_message_names_the_skills():
    agent = small_agent(0)
    with pytest.raises(ValueError, match="approach_ball"):
        agent.run_skill(3)


def test_nan_commands_from_a_skill_raise():
    agent = small_agent(0)
    agent.run_skill(0)
    n_steps, n_runs, age = agent.step_arrays()["run"].size, len(agent.runs), agent.age
    agent.add_skill(Spin("broken", command=(np.nan, 0.0, 1.0, 0.0)))
    with pytest.raises(ValueError, match="finite"):
        agent.run_skill(3)
    # nothing half-recorded
    assert agent.step_arrays()["run"].size == n_steps
    assert len(agent.runs) == n_runs and agent.age == age


def test_constructor_checks_its_arguments():
    w = World()
    with pytest.raises(ValueError, match="fields"):
        Agent(w, imitator_skills(handcrafted_charger=True), fields=("w_b", "nope"))
    with pytest.raises(ValueError, match="skills"):
        Agent(w, [])
    with pytest.raises(TypeError, match="world"):
        Agent(None, imitator_skills(handcrafted_charger=True))
    with pytest.raises(ValueError, match="unique"):
        Agent(w, [Spin(), Spin()])
    with pytest.raises(ValueError, match="drives"):
        Agent(w, imitator_skills(handcrafted_charger=True), drives=("hunger",))
    with pytest.raises(ValueError, match="probability"):
        ExplorationRule(epsilon=1.5)
    with pytest.raises(ValueError, match="low_battery"):
        RewardRule(low_battery=0.0)
    with pytest.raises(ValueError, match="budget_s"):
        train_agent(None, imitator_skills(handcrafted_charger=True), -1.0, progress=False)


def test_a_trained_layer_can_be_reused_and_must_match_the_skills(trained):
    _, layer, _ = trained
    w = World()
    Agent(w, imitator_skills(handcrafted_charger=True), layer=layer)
    with pytest.raises(ValueError, match="skills"):
        Agent(w, imitator_skills(handcrafted_charger=True)[:2], layer=layer)
    with pytest.raises(ValueError, match="dimensions"):
        Agent(w, imitator_skills(handcrafted_charger=True), layer=layer, fields=("w_b",))


def test_region_vector_and_edge_reward_geometry():
    w = World()
    c = w.platform_center
    w.reset(
        seed=0, robot_poses=[[-3.0, -3.0, 0.0]], ball_positions=[[c[0] - 0.5 - 0.11 - 0.2, c[1]]]
    )
    agent = Agent(w, imitator_skills(handcrafted_charger=True))
    obs = agent.observe()
    assert region_vector(obs).tolist() == [
        float(obs.ball_in_view),
        obs.w_b,
        obs.d_z,
        obs.d_c,
        obs.battery,
    ]
    from sporadic.strategy import ball_edge_gaps

    assert ball_edge_gaps(w)[0] == pytest.approx(0.2, abs=1e-6)
    assert agent._at_edge[0]  # already at the edge: no reward for it later


def test_energy_reward_penalises_running_empty():
    r = RewardRule()
    assert r.energy(0.001, 0.0, 0.1, True) == pytest.approx(-0.001 - 0.02 * 0.1 - 1.0)
    assert r.energy(0.8, 0.79, 1.0, False) == pytest.approx(-0.01)


def test_living_counts_and_recharges_an_empty_battery():
    w = World()
    agent = Agent(w, [Spin("wait", n=50, command=(0.0, 0.0, 1.0, 0.0))], seed=0)
    rep = live(agent, 30.0, seed=0, battery=0.002, learn=True)
    assert rep.battery_empty >= 1
    assert math.isclose(rep.seconds, 30.0, abs_tol=5.0 + 1e-9)
    ends = [r.end for r in agent.runs]
    assert "empty" in ends
    assert agent.layer.log.rewards[ends.index("empty"), 1] < -1.0 + 1e-9


def test_edge_trials_report_one_outcome_per_episode():
    agent = small_agent(0)
    ev = edge_trials(agent, 2, seed=0, time_limit=5.0)
    assert ev.success.shape == (2,) and len(ev.end) == 2
    assert 0.0 <= ev.rate <= 1.0


@pytest.mark.slow
def test_trained_imitator_brings_the_ball_to_the_edge():
    world = World()
    agent = Agent(world, imitator_skills(handcrafted_charger=True), seed=0)
    train_agent(None, None, 3600.0, seed=1, progress=False, agent=agent)
    ev = edge_trials(agent, 8, seed=5, time_limit=180.0)
    assert ev.rate >= 0.6, (ev.end, ev.skills)


def test_the_charger_stand_in_drives_to_the_spot_and_charges():
    from sporadic.strategy import ApproachCharger

    w = World()
    cx, cy = w.charger_center
    w.reset(seed=0, robot_poses=[[cx + 2.0, cy, math.pi]], ball_positions=[[2.0, -2.0]])
    w.energy_drives[0].battery = 0.6
    agent = Agent(w, [ApproachCharger()], seed=0)
    run = agent.run_skill(0)
    assert run.end == "done"
    assert run.obs_to.d_c <= 0.25 and run.obs_to.battery >= 0.98
    assert run.rewards[1] > 0.3  # charge gained minus energy spent


def test_charge_on_arrival_waits_on_the_spot_until_full():
    from sporadic.skills.charger import ChargeOnArrival
    from sporadic.strategy import ApproachCharger

    w = World()
    cx, cy = w.charger_center
    w.reset(seed=0, robot_poses=[[cx + 1.0, cy, math.pi]], ball_positions=[[2.0, -2.0]])
    w.energy_drives[0].battery = 0.7
    inner = ApproachCharger(full=0.0)  # done as soon as it is on the spot
    agent = Agent(w, [ChargeOnArrival(inner)], seed=0)
    run = agent.run_skill(0)
    assert run.end == "done" and run.obs_to.battery >= 0.98
    assert agent.skill_names == ["approach_charger"]


def test_on_event_continues_living_and_the_run_ends_after_the_respawn():
    from sporadic.strategy import ball_edge_gaps
    from sporadic.strategy.episodes import _respawn

    w = World()
    c = w.platform_center
    # ball 0.5 m in front of the platform's west side, robot behind it facing east
    w.reset(seed=0, robot_poses=[[c[0] - 2.3, c[1], 0.0]], ball_positions=[[c[0] - 1.2, c[1]]])
    agent = Agent(w, imitator_skills(handcrafted_charger=True), seed=0, skill_timeout=60.0)
    rng = np.random.default_rng(0)
    calls = []

    def go_on(end):
        calls.append(end)
        _respawn(w, rng)
        return True

    agent.on_event = go_on
    run = agent.run_skill(1)  # push
    assert run.end == "edge" and run.continued and not run.ends_episode
    assert calls == ["edge"] and agent.episode_end is None
    assert run.rewards[0] == pytest.approx(0.5)
    # the run's end observation is the respawned world's, the last step's is the edge's
    a = agent.step_arrays()
    last = a["obs_after"][-1]
    assert not np.array_equal(last[:3], run.obs_to.full_vector()[:3])
    assert ball_edge_gaps(w)[0] > RewardRule().edge_gap
    np.testing.assert_array_equal(agent.layer.log.obs_to[-1], run.vec_to)
