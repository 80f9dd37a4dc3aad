"""The agent acts one control step at a time: one loop runs a skill, N agents share a world."""

from __future__ import annotations

import numpy as np
import pytest

from sporadic.strategy import (
    DELIVERY_TASK,
    EDGE_TASK,
    Agent,
    Task,
    idle_commands,
    imitator_skills,
    live_together,
    step_agents,
)
from sporadic.world import World, WorldConfig


def _agent(world, robot, seed, **kw):
    kw.setdefault("skill_timeout", 8.0)
    return Agent(world, imitator_skills(handcrafted_charger=True), robot=robot, seed=seed, **kw)


def _same_run(a, b):
    assert (a.skill, a.chosen, a.end, a.n_steps, a.continued) == (
        b.skill, b.chosen, b.end, b.n_steps, b.continued)
    assert a.duration == b.duration and a.t_start == b.t_start
    np.testing.assert_array_equal(a.rewards, b.rewards)
    np.testing.assert_array_equal(a.vec_from, b.vec_from)
    np.testing.assert_array_equal(a.vec_to, b.vec_to)
    assert (a.region_from, a.region_to) == (b.region_from, b.region_to)


def test_the_step_wise_loop_gives_the_same_runs_as_run_skill():
    """Driving act/world.step/observe_step by hand is Agent.step, bit for bit."""
    n_runs = 8
    w1, w2 = World(), World()
    w1.reset(seed=4)
    w2.reset(seed=4)
    a1, a2 = _agent(w1, 0, seed=7, skill_timeout=4.0), _agent(w2, 0, seed=7, skill_timeout=4.0)
    for a in (a1, a2):
        a.on_event = lambda end: True  # go on after an event, as living does
    for _ in range(n_runs):
        a1.step()
    finished = []
    while len(finished) < n_runs:
        cmd = idle_commands(w2)
        cmd[0] = a2.act(w2.perceive(0), w2.actuator_values(0))
        assert a2.current is not None and not a2.current.done
        run = a2.observe_step(w2.step(cmd))
        if run is not None:
            assert a2.current is None
            finished.append(run)
    assert len({r.skill for r in a1.runs}) >= 2
    for r1, r2 in zip(a1.runs, finished, strict=True):
        _same_run(r1, r2)
    np.testing.assert_array_equal(w1.robot_poses(), w2.robot_poses())
    np.testing.assert_array_equal(w1.ball_positions(), w2.ball_positions())
    s1, s2 = a1.step_arrays(), a2.step_arrays()
    for k in s1:
        np.testing.assert_array_equal(s1[k], s2[k])
    np.testing.assert_array_equal(a1.layer.model.visits_, a2.layer.model.visits_)


def _society(seed):
    world = World(WorldConfig(n_robots=3, n_balls=3))
    world.reset(seed=seed)
    ss = np.random.SeedSequence(seed).spawn(3)
    agents = [_agent(world, i, seed=np.random.default_rng(ss[i])) for i in range(3)]
    for a in agents:
        a.on_event = lambda end: True
    return world, agents


def _path_lengths(world, agents, seconds):
    start = world.robot_poses()[:, :2].copy()
    dist, prev = np.zeros(len(agents)), start
    runs: list[list] = [[] for _ in agents]
    steps = int(round(seconds / world.config.control_dt))
    for _ in range(steps):
        _, finished = step_agents(agents)
        now = world.robot_poses()[:, :2]
        dist += np.hypot(*(now - prev).T)
        prev = now.copy()
        for k, r in enumerate(finished):
            if r is not None:
                runs[k].append(r)
    return dist, runs


def _check_society(seconds, seed, min_runs, min_dist):
    world, agents = _society(seed)
    dist, runs = _path_lengths(world, agents, seconds)
    assert world.time == pytest.approx(seconds)
    assert np.all(dist > min_dist), dist  # every robot moved
    for a, rs in zip(agents, runs, strict=True):
        assert a.runs == rs and len(rs) >= min_runs
        assert a.age == pytest.approx(sum(r.duration for r in rs))
        assert a.layer.model.visits_.sum() == pytest.approx(len(rs))  # it learned from them
    assert len({id(a.layer) for a in agents}) == 3  # each its own strategy
    # same seed, same final state, bit for bit
    world2, agents2 = _society(seed)
    live_together(agents2, seconds)
    np.testing.assert_array_equal(world.robot_poses(), world2.robot_poses())
    np.testing.assert_array_equal(world.ball_positions(), world2.ball_positions())
    for a, b in zip(agents, agents2, strict=True):
        assert len(a.runs) == len(b.runs)
        for r1, r2 in zip(a.runs, b.runs, strict=True):
            _same_run(r1, r2)
        np.testing.assert_array_equal(a.layer.model.visits_, b.layer.model.visits_)
        assert a.world.energy_drives[a.robot].battery == b.world.energy_drives[b.robot].battery
    return runs


def test_three_agents_share_one_world_step_deterministically():
    """15 simulated s: three learning agents, one world.step per control step, same state."""
    _check_society(15.0, seed=11, min_runs=1, min_dist=0.3)


@pytest.mark.slow
def test_three_agents_live_in_one_world_each_by_its_own_strategy():
    """120 simulated s: each agent runs, learns and chooses among its own skills."""
    runs = _check_society(120.0, seed=11, min_runs=3, min_dist=1.0)
    for rs in runs:
        assert len({r.skill for r in rs}) >= 2  # it chose among its skills
    assert len({tuple((r.skill, r.n_steps) for r in rs) for rs in runs}) == 3  # three lives


def test_the_one_loop_ends_a_run_on_the_events_its_task_names():
    """A ball at rest on the platform ends a run of the delivery task, not of the edge task."""
    w = World()
    w.reset(seed=0, ball_positions=[[*w.platform_center, w.config.platform_height + 0.11]])
    w.step(idle_commands(w))  # let it settle

    class Wait:
        name = "wait"

        def error(self, obs):
            return 1.0

        def start(self, obs):
            pass

        def act(self, obs, actuators):
            return np.array([0.0, 0.0, 1.0, 0.0])

        def done(self, obs):
            return False

    agent = Agent(w, [Wait()], skill_timeout=3.0, seed=0)
    assert w.ball_resting_on_platform(0)
    run = agent.run_skill(0)
    assert run.end == "timeout" and run.n_steps == 30 and run.rewards[0] == 0.0
    agent.begin_episode()
    run = agent.run_skill(0, task=DELIVERY_TASK)
    assert run.end == "resting" and run.n_steps == 1 and run.ends_episode
    assert run.rewards[0] == agent.rewards.delivery
    assert agent.episode_end == "resting"
    with pytest.raises(ValueError, match="the episode ended"):
        agent.run_skill(0)
    agent.begin_episode()
    run = agent.run_skill(0, task=DELIVERY_TASK, max_time=0.5)
    assert run.end == "resting"
    agent.begin_episode()
    run = agent.run_skill(0, task=Task(ends=("tipped",), goals=()), max_time=0.5)
    assert run.end == "timeout" and run.n_steps == 5


def test_step_wise_misuse_is_a_clear_error():
    w = World()
    w.reset(seed=0)
    agent = _agent(w, 0, seed=0)
    with pytest.raises(RuntimeError, match="observe_step\\(\\) without act"):
        agent.observe_step(w.step(idle_commands(w)))
    cmd = idle_commands(w)
    cmd[0] = agent.act()
    with pytest.raises(RuntimeError, match="act\\(\\) was called twice"):
        agent.act()
    with pytest.raises(RuntimeError, match="a run is going"):
        agent.start_skill(0)
    with pytest.raises(TypeError, match="StepReport"):
        agent.observe_step("report")
    n = len(agent.steps)
    agent.cancel_run()
    assert agent.current is None and len(agent.steps) == n
    with pytest.raises(TypeError, match="Task"):
        agent.start_skill(0, task=("edge",))
    with pytest.raises(ValueError, match="unknown events"):
        Task(ends=("edge", "lifted"))
    w2 = World(WorldConfig(n_robots=2))
    w2.reset(seed=0)
    a, b = _agent(w2, 0, seed=0), _agent(w2, 0, seed=1)
    with pytest.raises(ValueError, match="one per robot"):
        step_agents([a, b])
    assert EDGE_TASK.goals == ("edge", "delivered")
