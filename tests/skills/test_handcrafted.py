
import numpy as np
import pytest

from sporadic.skills.base import Skill
from sporadic.skills.errors import approach_ball_error
from sporadic.skills.handcrafted import (
    CARRY_LIFT,
    LIFT_COMMAND,
    ApproachBall,
    ApproachGoal,
    HoldingApproach,
    LiftBall,
    PushBall,
    pose_from_landmarks,
)
from sporadic.world import Observation, World, observation_from_poses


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


def _held_obs(h_b):
    return Observation(0.0, 0.0, 0.0, h_b, 2.0, 0.1, False, 5.0, 0.0, 1.0)


def test_holding_approach_carries_a_held_ball_and_rests_otherwise():
    sk = HoldingApproach()
    sk.start(_held_obs(0.38))
    assert sk.holding
    cmd = sk.act(_held_obs(0.38), np.array([0.0, 0.0, 0.0, 0.38]))
    assert cmd[2] == 0.0 and cmd[3] == CARRY_LIFT > LIFT_COMMAND  # paddles closed, lift up
    sk.start(_held_obs(0.0))
    assert not sk.holding
    cmd = sk.act(_held_obs(0.0), np.array([0.0, 0.0, 1.0, 0.0]))
    assert cmd[2] == 1.0 and cmd[3] == 0.0  # gripper at rest
    assert sk.name == "approach_goal"


def test_the_map_skills_take_the_arena_they_run_in():
    from sporadic.experiments.guided import GuidedConfig
    from sporadic.skills.demonstrators import ScriptedDemonstrator
    from sporadic.world import Arena, WorldConfig

    arena = Arena(platform_center=(-2.0, 2.0), platform_height=0.2, field_size=8.0)
    sk = HoldingApproach.from_arena(arena)
    assert (sk.platform_center, sk.platform_height, sk.field_size) == ((-2.0, 2.0), 0.2, 8.0)
    sk.start(_held_obs(0.12))  # above half this platform's height, below the default's
    assert sk.holding
    default = HoldingApproach()
    default.start(_held_obs(0.12))
    assert not default.holding
    push = PushBall.from_arena(arena)
    # no held-ball term with this platform's height either (nothing is lifted)
    assert push.error(_held_obs(0.12)) == pytest.approx(push.error(_held_obs(0.0)))
    demo = ScriptedDemonstrator.from_world(World(WorldConfig.in_arena(arena)))
    assert {s.platform_center for s in (demo.skills["approach_ball"],
                                       demo.skills["approach_goal"])} == {(-2.0, 2.0)}
    assert demo.skills["approach_goal"].field_size == 8.0
    assert GuidedConfig(arena=arena).paper().arena == arena
