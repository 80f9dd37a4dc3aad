"""The demonstrators: chains of handcrafted skills, labelled per step."""

import itertools
import math

import numpy as np
import pytest

from sporadic.skills.demonstrators import (
    PushDemonstrator,
    ScriptedDemonstrator,
    TwoGapDemonstrator,
    run_demonstration,
)
from sporadic.skills.handcrafted import IDLE
from sporadic.world import World


@pytest.fixture(scope="module")
def world():
    return World()


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_scripted_demonstrator_delivers_the_ball(world, seed):
    world.reset(seed=seed)
    r = run_demonstration(world, ScriptedDemonstrator())
    assert r.success and not r.tipped and not r.diverged
    assert r.time < 90.0
    runs = [k for k, _ in itertools.groupby(r.labels)]
    assert runs[:3] == ["approach_ball", "lift_ball", "approach_goal"]
    assert set(r.labels) <= set(ScriptedDemonstrator.labels)


def test_demonstrator_is_deterministic(world):
    world.reset(seed=5)
    a = run_demonstration(world, ScriptedDemonstrator(), max_time=20.0)
    qa = world.data.qpos.copy()
    world.reset(seed=5)
    b = run_demonstration(world, ScriptedDemonstrator(), max_time=20.0)
    assert a.labels == b.labels
    assert np.array_equal(qa, world.data.qpos)


def test_push_demonstrator_never_lifts_and_never_delivers(world):
    world.reset(seed=2)
    demo = PushDemonstrator()
    o = world.perceive(0)
    demo.reset(o)
    labels = []
    closest = np.inf
    for _ in range(700):
        c = demo.act(o, world.actuator_values(0))
        assert c[3] == 0.0
        labels.append(demo.current_skill)
        r = world.step(c[None])
        assert not r.tipped[0]
        o = world.perceive(0)
        closest = min(closest, np.hypot(*(world.ball_position(0)[:2] - world.platform_center)))
    assert "push_ball" in labels and "back_off" in labels
    assert not world.ball_on_platform(0)
    assert world.ball_position(0)[2] == pytest.approx(0.11, abs=0.01)
    # it did push the ball from 7 m away up against the platform's side
    assert closest < 1.0


def test_idle_after_delivery(world):
    world.reset(seed=2)
    r = run_demonstration(world, ScriptedDemonstrator(), rest_time=6.0)
    assert r.success and r.labels[-1] == IDLE


@pytest.mark.slow
def test_scripted_demonstrator_delivers_on_20_seeds(world):
    ok = 0
    for seed in range(100, 120):
        world.reset(seed=seed)
        r = run_demonstration(world, ScriptedDemonstrator())
        assert not r.tipped and not r.diverged
        ok += r.success
    assert ok >= 19


def test_demonstrator_uses_the_map_of_a_moved_platform():
    from sporadic.world import WorldConfig

    w = World(WorldConfig(platform_center=(-2.0, 2.5), charger_center=(3.5, -3.5)))
    w.reset(seed=4)
    r = run_demonstration(w, ScriptedDemonstrator.from_world(w))
    assert r.success
    assert w.ball_position(0)[:2] == pytest.approx([-2.0, 2.5], abs=0.5)


def test_two_gap_demonstrator_lifts_then_turns_away_with_the_ball_up():
    w = World()
    w.reset(seed=4, robot_poses=[[0.0, -2.0, math.pi / 2]], ball_positions=[[0.0, -0.5]])
    demo = TwoGapDemonstrator.from_world(w, angle=1.5)
    obs = w.perceive(0)
    demo.reset(obs)
    labels, theta, h_b = [], [], []
    for _ in range(600):
        cmd = demo.act(obs, w.actuator_values(0))
        labels.append(demo.current_skill)
        w.step(cmd[None])
        obs = w.perceive(0)
        theta.append(obs.theta_z)
        h_b.append(obs.h_b)
        if demo.current_skill == "approach_goal":
            break
    order = [k for i, k in enumerate(labels) if i == 0 or labels[i - 1] != k]
    assert order == ["approach_ball", "lift_ball", "turn_held", "approach_goal"]
    turn = np.flatnonzero(np.array(labels) == "turn_held")
    a, b = turn[0] - 1, turn[-1]
    assert abs(theta[b]) - abs(theta[a]) == pytest.approx(1.5, abs=0.25)  # away from it
    assert min(h_b[a:b]) > 0.3  # the ball stays up
