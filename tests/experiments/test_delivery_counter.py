"""The unguided learner's delivery counter, and that it learns once given deliveries (issue 15).

Every exploration ratio against the unguided learner rests on its count of traces during
which a ball was delivered ("0 in 200,000 s"). Here the count is held to the world's own
ground truth: in a planted situation -- the scripted demonstrator has carried the ball
over the platform and is about to release it -- a random action that opens the paddles
delivers, and the counter must count exactly the traces whose ball then lies on the
platform; from a floor start (the ball on the floor, where no single action can raise it
onto the platform) it must count nothing. Given the delivering traces, the unguided learner
must learn a skill, and that skill must open the paddles there.
"""

import numpy as np
import pytest

from sporadic.experiments.guided import GuidedConfig, learning_loop
from sporadic.imitation.guided import (
    GapExplorationConfig,
    UnguidedExplorer,
    learn_unguided_skill,
)
from sporadic.skills.demonstrators import ScriptedDemonstrator
from sporadic.skills.explore import place_ball_in_view
from sporadic.skills.handcrafted import ApproachBall
from sporadic.strategy.agent import Agent
from sporadic.world import World

# every actuator, the exploration's own ranges: about half of the tries open the paddles
EXPLORATION = GapExplorationConfig(tries_per_episode=1)
CONFIG = GuidedConfig(budget=1.0, tries_per_batch=10, practice_time=0.0, n_test=1,
                      test_time=0.5, precheck_runs=0)


def plant_over_platform(world, rng):
    """A fresh start; the scripted demonstrator runs until the step it would release."""
    place_ball_in_view(world, rng)
    demo = ScriptedDemonstrator.from_world(world)
    obs = world.perceive(0)
    demo.reset(obs)
    goal = demo.skills["approach_goal"]
    for _ in range(1500):
        cmd = demo.act(obs, world.actuator_values(0))
        if demo.current_skill == "approach_goal" and goal.released:
            return
        world.step(cmd[None])
        obs = world.perceive(0)
    raise AssertionError("the scripted demonstrator never reached the release")


def delivered_now(world):
    """The world's ground truth: the ball lies on the platform's top, out of the gripper."""
    return world.ball_on_platform(0) and world.ball_in_gripper(0) is None


class GroundTruth:
    """A reset that notes, before each new start, whether the last try left a ball delivered."""

    def __init__(self, reset):
        self.reset, self.on_platform, self.world = reset, [], None

    def __call__(self, world, rng):
        if self.world is not None:
            self.on_platform.append(delivered_now(world))
        self.world = world
        self.reset(world, rng)

    def finish(self):
        self.on_platform.append(delivered_now(self.world))
        return np.array(self.on_platform)


def explore_once(reset, seed):
    agent = Agent(World(), [ApproachBall()], seed=seed)
    truth = GroundTruth(reset)
    explorer = UnguidedExplorer(agent, config=EXPLORATION, rng=seed, follow_time=(0.0, 0.0),
                                reset=truth)
    fits = []

    def learn(traces, errors):
        fits.append(learn_unguided_skill(traces, errors, config=EXPLORATION, random_state=seed))
        return fits[-1]

    res = learning_loop(agent, explorer, learn, agent.add_skill, CONFIG)
    return res, truth.finish(), fits


@pytest.fixture(scope="module")
def planted():
    return explore_once(plant_over_platform, seed=3)


def test_counter_counts_exactly_the_traces_that_delivered(planted):
    res, delivered, fits = planted
    assert len(delivered) == CONFIG.tries_per_batch
    assert 2 <= delivered.sum() < len(delivered)  # some tries opened the paddles, some not
    assert res["n_events"] == delivered.sum()
    # the unguided learner learns from them: one improving trace per delivery
    assert fits[-1] is not None and fits[-1].n_improving == delivered.sum()
    assert res["skill"] is not None and res["n_fits"] == 1


def test_counter_counts_nothing_where_no_action_can_deliver():
    res, delivered, fits = explore_once(place_ball_in_view, seed=3)
    assert not delivered.any()
    assert res["n_events"] == 0
    assert fits == [None] and res["skill"] is None and res["n_fits"] == 0


def test_learned_unguided_skill_opens_the_paddles_where_that_delivers(planted):
    _, _, fits = planted
    skill = fits[-1].skill.skill  # the learned skill inside FromRest (which would rest first)
    opened = []
    for k in range(3):
        world = World()
        plant_over_platform(world, np.random.default_rng([11, k]))
        obs, act = world.perceive(0), world.actuator_values(0)
        skill.start(obs)
        opened.append(skill.act(obs, act)[2] - act[2])
    assert np.all(np.array(opened) > 0), opened


def test_planted_release_delivers_and_holding_on_does_not():
    # the planted situation is what the tests above say it is: opening the paddles there
    # puts the ball onto the platform, closing them and backing off does not
    outcomes = {}
    for name, cmd in {"open": [0.0, 0.0, 1.0, None], "hold": [-0.3, 0.0, 0.0, None]}.items():
        world = World()
        plant_over_platform(world, np.random.default_rng(0))
        got = 0
        for _ in range(30):
            c = np.array(cmd, dtype=object)
            c[3] = world.actuator_values(0)[3]
            got += sum(r == 0 for _, r in world.step(c.astype(float)[None]).deliveries)
        outcomes[name] = got
    assert outcomes == {"open": 1, "hold": 0}
