"""PushBall and a ball pinned at a wall (issue 4): it pulls the ball off, then pushes.

The old phase logic is the verbatim copy ``OldPushBall`` in ``benchmarks/push_wall.py``.
"""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from sporadic.skills.handcrafted import ApproachBall, PushBall
from sporadic.strategy import ball_edge_gaps
from sporadic.world import FIELD_SIZE, PLATFORM_CENTER, World

BENCH = Path(__file__).resolve().parents[2] / "benchmarks" / "push_wall.py"

# A ball 0.24 m from the south wall, straight below the platform; the robot 1.7 m in
# front of it, facing it. The stage point behind the ball lies 0.81 m outside the reachable
# field (0.45 m inside the walls): y = -4.76 - 0.6 u_y ~ -5.36.
WALL_START = (np.array([2.9, -3.0, -1.6]), np.array([2.8, -4.76]))
OPEN_START = (np.array([-1.0, -1.0, 0.3]), np.array([0.5, -0.6]))


@pytest.fixture(scope="module")
def world():
    return World()


@pytest.fixture(scope="module")
def old_push_ball():
    spec = importlib.util.spec_from_file_location("push_wall_bench", BENCH)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.OldPushBall


def run(world, push, start, max_time=150.0):
    """Approach ball until it succeeds, then push; repeat until the edge or ``max_time``.

    Returns (reached the edge, commands of every step (n, 4), PushBall phases seen).
    """
    pose, ball = start
    world.reset(robot_poses=pose[None], ball_positions=ball[None])
    approach = ApproachBall()
    skill = approach
    obs = world.perceive(0)
    skill.start(obs)
    cmds, phases = [], []
    for _ in range(int(round(max_time / world.config.control_dt))):
        c = skill.act(obs, world.actuator_values(0))
        cmds.append(c)
        if skill is push:
            phases.append(push._phase)
        assert not world.step(c[None]).tipped[0]
        obs = world.perceive(0)
        if ball_edge_gaps(world)[0] <= 0.3 and not world.ball_on_platform(0):
            return True, np.array(cmds), phases
        if skill.done(obs):
            skill = push if (skill is approach and approach.succeeded) else approach
            skill.start(obs)
    return False, np.array(cmds), phases


def test_the_wall_start_pins_the_ball():
    _, ball = WALL_START
    u = np.asarray(PLATFORM_CENTER) - ball
    u /= np.linalg.norm(u)
    lim = 0.5 * FIELD_SIZE - 0.45
    assert u[1] == pytest.approx(1.0, abs=1e-3)
    assert PushBall._excess(ball, u, lim) == pytest.approx(4.76 + 0.6 - lim, abs=1e-3)
    assert PushBall._excess(ball, u, lim) > PushBall.pin_tolerance


def test_old_phase_logic_is_stuck_at_the_wall(world, old_push_ball):
    ok, _, phases = run(world, old_push_ball(), WALL_START, max_time=100.0)
    assert not ok
    # it keeps retreating, staging and pushing off the line
    runs = [p for i, p in enumerate(phases) if i == 0 or phases[i - 1] != p]
    assert runs.count("push") >= 5
    assert ball_edge_gaps(world)[0] > 1.0


def test_push_ball_pulls_the_ball_off_the_wall_and_reaches_the_edge(world):
    ok, cmds, phases = run(world, PushBall(), WALL_START)
    assert ok
    assert ball_edge_gaps(world)[0] <= 0.3
    assert not world.ball_on_platform(0)
    assert {"wall_catch", "wall_grip", "wall_pull", "wall_release", "push"} <= set(phases)
    # the paddles closed (the pull) but the lift never moved
    assert np.any(cmds[:, 2] == 0.0)
    assert np.all(cmds[:, 3] == 0.0)
    assert world.ball_position(0)[2] == pytest.approx(0.11, abs=0.01)


def test_push_ball_near_a_wall_is_deterministic(world):
    a_ok, a_cmds, a_phases = run(world, PushBall(), WALL_START, max_time=40.0)
    qa = world.data.qpos.copy()
    b_ok, b_cmds, b_phases = run(world, PushBall(), WALL_START, max_time=40.0)
    assert a_ok == b_ok
    assert a_phases == b_phases
    np.testing.assert_array_equal(a_cmds, b_cmds)
    np.testing.assert_array_equal(qa, world.data.qpos)


def test_unchanged_where_the_stage_point_is_reachable(world, old_push_ball):
    new_ok, new_cmds, new_phases = run(world, PushBall(), OPEN_START, max_time=60.0)
    q_new = world.data.qpos.copy()
    old_ok, old_cmds, _ = run(world, old_push_ball(), OPEN_START, max_time=60.0)
    assert new_ok and old_ok
    assert "push" in new_phases
    assert not any(p.startswith("wall_") for p in new_phases)
    np.testing.assert_array_equal(new_cmds, old_cmds)
    np.testing.assert_array_equal(q_new, world.data.qpos)
