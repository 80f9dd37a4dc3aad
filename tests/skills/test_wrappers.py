"""SearchFirst and Unstick: what a robot living on its own adds to its learned laws."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sporadic.skills import ApproachBall, PushBall, SearchFirst, Unstick
from sporadic.world import CONTROL_DT, PLATFORM_CENTER, PLATFORM_SIZE, World


class Forward:
    """Drive straight ahead at ``v``; never done (a forward-only law)."""

    name = "forward"

    def __init__(self, v=0.4, omega=0.0):
        self.v, self.omega = v, omega

    def error(self, obs):
        return 1.0

    def start(self, obs):
        self.started = getattr(self, "started", 0) + 1

    def act(self, obs, actuators):
        return np.array([self.v, self.omega, 1.0, 0.0])

    def done(self, obs):
        return False


def _drive(world, skill, seconds):
    obs = world.perceive(0)
    skill.start(obs)
    poses, cmds, seen = [], [], []
    for _ in range(int(round(seconds / CONTROL_DT))):
        cmd = np.asarray(skill.act(obs, world.actuator_values(0)))
        world.step(cmd[None])
        obs = world.perceive(0)
        poses.append(world.robot_pose(0).copy())
        cmds.append(cmd)
        seen.append(obs.ball_in_view)
    return np.array(poses), np.array(cmds), np.array(seen)


def _run_until_done(world, skill, limit):
    """Run ``skill`` from its start until ``done``; returns the number of steps (< limit)."""
    obs = world.perceive(0)
    skill.start(obs)
    steps = 0
    while not skill.done(obs):
        world.step(skill.act(obs, world.actuator_values(0))[None])
        obs = world.perceive(0)
        steps += 1
        assert steps < limit
    return steps


def _facing_the_platform(world, gap=0.9):
    cx, cy = PLATFORM_CENTER
    x = cx - 0.5 * PLATFORM_SIZE - gap
    world.reset(seed=0, robot_poses=[[x, cy, 0.0]], ball_positions=[[-3.0, 3.0]])


def test_a_forward_law_stays_pressed_against_the_platform_and_unstick_backs_it_off():
    w = World()
    _facing_the_platform(w)
    bare, _, _ = _drive(w, Forward(), 12.0)
    # pressed: the last 4 s moved less than 2 cm
    assert np.hypot(*(bare[-1, :2] - bare[-40, :2])) < 0.02
    pressed_x = bare[-1, 0]
    _facing_the_platform(w)
    skill = Unstick(Forward())
    poses, cmds, _ = _drive(w, skill, 12.0)
    assert skill.backoffs >= 1 and skill.total_backoffs == skill.backoffs
    back = np.flatnonzero(cmds[:, 0] < 0)
    # a back-off: 1.5 s in reverse with a turn, fired 2 s after the robot stopped moving
    assert back.size == 15 * skill.backoffs
    assert np.allclose(np.abs(cmds[back, 1]), 0.8)
    end = int(back[-1]) + 1
    assert pressed_x - poses[end, 0] > 0.1 and abs(poses[end, 2]) > 0.5  # off and turned
    # and the same forward law, from there, drives away along the platform's side
    assert np.hypot(*(poses[-1, :2] - poses[end, :2])) > 1.5
    alt = Unstick(Forward())
    alt._side = -1.0  # the next back-off turns the other way
    _facing_the_platform(w)
    _, cmds2, _ = _drive(w, alt, 6.0)
    assert np.sign(cmds2[cmds2[:, 0] < 0, 1]).tolist() == [1.0] * 15


def test_unstick_ends_the_run_after_max_backoffs():
    # backing off straight, the forward law drives into the platform again and again
    w = World()
    _facing_the_platform(w)
    skill = Unstick(Forward(), back_turn=0.0, max_backoffs=2)
    _run_until_done(w, skill, 400)
    # the error (constant) never falls: the 2nd and 3rd back-offs are futile, then done
    assert skill.backoffs == 3 and skill.futile == 2
    # done when the second back-off is over: the robot is off the platform, not pressed
    assert w.robot_pose(0)[0] < 2.0
    unlimited = Unstick(Forward(), back_turn=0.0, max_backoffs=0)
    _facing_the_platform(w)
    _drive(w, unlimited, 20.0)
    assert unlimited.backoffs >= 3 and not unlimited.done(w.perceive(0))
    with pytest.raises(ValueError, match="max_backoffs"):
        Unstick(Forward(), max_backoffs=-1)
    with pytest.raises(ValueError, match="progress"):
        Unstick(Forward(), progress=1.0)


def test_back_offs_that_get_nearer_the_goal_do_not_end_the_run():
    class Closer(Forward):  # its error falls by a tenth between back-offs
        def __init__(self):
            super().__init__()
            self.e = 1.0

        def error(self, obs):
            self.e *= 0.9
            return self.e

    w = World()
    _facing_the_platform(w)
    skill = Unstick(Closer(), back_turn=0.0, max_backoffs=2)
    _drive(w, skill, 20.0)
    assert skill.backoffs >= 3 and skill.futile == 0 and not skill.done(w.perceive(0))


def test_unstick_changes_nothing_while_the_robot_moves():
    w = World()
    w.reset(seed=3, robot_poses=[[-2.0, 0.0, 0.0]], ball_positions=[[-3.0, 3.0]])
    bare_poses, bare_cmds, _ = _drive(w, Forward(0.3, 0.4), 10.0)  # circles in the open
    w.reset(seed=3, robot_poses=[[-2.0, 0.0, 0.0]], ball_positions=[[-3.0, 3.0]])
    skill = Unstick(Forward(0.3, 0.4))
    poses, cmds, _ = _drive(w, skill, 10.0)
    assert skill.backoffs == 0
    np.testing.assert_array_equal(cmds, bare_cmds)
    np.testing.assert_array_equal(poses, bare_poses)


def test_unstick_does_not_fire_while_the_skill_stands_still():
    w = World()
    _facing_the_platform(w)
    skill = Unstick(Forward(0.0, 0.0))
    _, cmds, _ = _drive(w, skill, 5.0)
    assert skill.backoffs == 0 and (cmds[:, 0] == 0).all()


def test_search_first_finds_a_ball_behind_the_robot_and_hands_over():
    w = World()
    # the ball 2 m behind the robot, nothing in view at the start
    w.reset(seed=0, robot_poses=[[-2.0, -1.0, 0.0]], ball_positions=[[-4.0, -1.0]])
    assert not w.perceive(0).ball_in_view
    inner = Forward(0.05, 0.0)
    skill = SearchFirst(inner)
    _, cmds, seen = _drive(w, skill, 15.0)
    first = int(np.argmax(seen))
    assert seen.any() and first * CONTROL_DT < 10.0
    # before: the handcrafted search (turning on the spot); from the sighting on: the inner law
    assert (cmds[:first, 0] == 0.0).all() and (cmds[:first, 1] > 0).all()
    in_view = np.flatnonzero(seen[:-1]) + 1  # commands given with the ball in view
    np.testing.assert_array_equal(cmds[in_view, :2], np.tile([0.05, 0.0], (in_view.size, 1)))
    assert inner.started >= 1
    assert not skill.done(w.perceive(0)) or not w.perceive(0).ball_in_view


def test_search_first_gives_up_after_max_search():
    w = World()
    w.reset(seed=0, robot_poses=[[-2.0, -1.0, 0.0]], ball_positions=[[-4.0, -1.0]])

    class Blind(Forward):  # a search that never turns towards the ball
        def act(self, obs, actuators):
            return np.zeros(4)

    skill = SearchFirst(Forward(), search=Blind(), max_search=2.0)
    steps = _run_until_done(w, skill, 100)
    assert steps == int(round(2.0 / CONTROL_DT)) and skill.searched == pytest.approx(2.0)


def test_wrappers_keep_name_and_error_and_reject_bad_parameters():
    w = World()
    w.reset(seed=1)
    obs = w.perceive(0)
    for wrapped, inner in ((Unstick(PushBall()), PushBall()),
                           (SearchFirst(ApproachBall()), ApproachBall())):
        assert wrapped.name == inner.name
        assert wrapped.error(obs) == inner.error(obs)
    with pytest.raises(ValueError, match="window"):
        Unstick(PushBall(), window=0.0)
    with pytest.raises(ValueError, match="back_speed"):
        Unstick(PushBall(), back_speed=-1.0)
    with pytest.raises(ValueError, match="max_search"):
        SearchFirst(ApproachBall(), max_search=math.nan)
