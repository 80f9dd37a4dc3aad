import itertools

import numpy as np
import pytest

from sporadic.skills.base import Skill
from sporadic.skills.errors import approach_ball_error
from sporadic.skills.handcrafted import (
    IDLE,
    ApproachBall,
    ApproachGoal,
    LiftBall,
    PushBall,
    PushDemonstrator,
    ScriptedDemonstrator,
    pose_from_landmarks,
    run_demonstration,
)
from sporadic.world import World, observation_from_poses


@pytest.fixture(scope="module")
def world():
    return World()


def test_every_handcrafted_skill_implements_the_protocol():
    for skill in (ApproachBall(), LiftBall(), ApproachGoal(), PushBall()):
        assert isinstance(skill, Skill)
        assert isinstance(skill.name, str)


def test_pose_from_landmarks_recovers_random_poses():
    rng = np.random.default_rng(0)
    for _ in range(50):
        pose = np.array([*rng.uniform(-4.5, 4.5, 2), rng.uniform(-np.pi, np.pi)])
        o = observation_from_poses(
            pose, np.zeros((0, 3)), platform_center=(3, 3), charger_center=(-3.5, -3.5)
        )
        assert pose_from_landmarks(o) == pytest.approx(pose, abs=1e-9)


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


def test_approach_ball_lowers_its_error_to_grippable(world):
    world.reset(robot_poses=[[-2.0, -2.0, 0.3]], ball_positions=[[0.0, -1.0]])
    skill = ApproachBall()
    o = world.perceive(0)
    skill.start(o)
    e0 = skill.error(o)
    for _ in range(200):
        if skill.done(o):
            break
        world.step(skill.act(o, world.actuator_values(0))[None])
        o = world.perceive(0)
    assert skill.succeeded
    assert skill.error(o) < 0.5 * e0
    assert approach_ball_error(o) == skill.error(o)


def test_lift_ball_raises_the_gripped_ball_above_the_platform(world):
    world.reset(robot_poses=[[0.0, 0.0, 0.0]], ball_positions=[[0.33, 0.0]])
    skill = LiftBall()
    o = world.perceive(0)
    skill.start(o)
    for _ in range(100):
        if skill.done(o):
            break
        world.step(skill.act(o, world.actuator_values(0))[None])
        o = world.perceive(0)
    assert skill.succeeded and skill.error(o) <= 0.02
    assert world.ball_in_gripper(0) == 0
    assert world.ball_position(0)[2] - 0.11 > world.config.platform_height


def test_lift_ball_fails_cleanly_without_a_ball(world):
    world.reset(robot_poses=[[0.0, 0.0, 0.0]], ball_positions=[[3.0, -3.0]])
    skill = LiftBall()
    o = world.perceive(0)
    skill.start(o)
    for _ in range(100):
        if skill.done(o):
            break
        world.step(skill.act(o, world.actuator_values(0))[None])
        o = world.perceive(0)
    assert skill.done(o) and not skill.succeeded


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
