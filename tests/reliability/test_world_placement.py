"""The world refuses impossible states, and viterbi() refuses probabilities for logs.

Balls and robots placed outside the field, below the floor or inside the platform (a ball
placed inside the platform used to be thrown 41 m up by the contact solver), and NaN in the
world's config, are a one-line ValueError naming the argument; the world is left as it was.
"""

import math

import numpy as np
import pytest

from sporadic.imitation import viterbi
from sporadic.world import World, WorldConfig
from sporadic.world._mjcf import BALL_RADIUS


@pytest.fixture(scope="module")
def world():
    return World(WorldConfig(n_robots=1, n_balls=1))


def _one_line_error(call, *needles):
    with pytest.raises(ValueError) as info:
        call()
    message = str(info.value)
    assert "\n" not in message
    for needle in needles:
        assert needle in message, (needle, message)


def _platform(world):
    cx, cy = world.config.platform_center
    return cx, cy, world.config.platform_size, world.config.platform_height


@pytest.mark.parametrize(
    ("where", "needles"),
    [
        (lambda c: (6.0, 0.0), ["ball_positions[0]", "outside the field"]),
        (lambda c: (0.0, -5.0), ["outside the field"]),
        (lambda c: (c[0] - 3.0, c[1], 0.0), ["below the floor"]),
        (lambda c: (c[0] - 3.0, c[1], -1.0), ["below the floor"]),
        (lambda c: (c[0], c[1]), ["inside the platform"]),
        (lambda c: (c[0] + 0.5 * c[2], c[1], BALL_RADIUS), ["inside the platform"]),
        (lambda c: (c[0], c[1], c[3]), ["inside the platform"]),
    ],
    ids=["x-out", "y-out", "z-0", "z-neg", "platform-centre", "platform-edge", "half-sunk"],
)
def test_impossible_ball_placements_are_refused_and_the_world_is_kept(world, where, needles):
    world.reset(seed=0)
    before = (world.ball_positions().copy(), world.robot_poses().copy(), world.time)
    pos = where(_platform(world))
    _one_line_error(lambda: world.reset(seed=1, ball_positions=[pos]), *needles)
    assert np.array_equal(world.ball_positions(), before[0])
    assert np.array_equal(world.robot_poses(), before[1]) and world.time == before[2]


@pytest.mark.parametrize(
    ("pose", "needles"),
    [
        ((5.5, 0.0, 0.0), ["robot_poses", "inside the field"]),
        ((0.0, math.nan, 0.0), ["robot_poses", "finite"]),
        (None, ["robot_poses[0]", "platform"]),
    ],
    ids=["outside", "nan", "in-platform"],
)
def test_impossible_robot_placements_are_refused(world, pose, needles):
    cx, cy, _, _ = _platform(world)
    pose = pose if pose is not None else (cx, cy, 0.0)
    _one_line_error(lambda: world.reset(seed=0, robot_poses=[pose]), *needles)


def test_a_ball_placed_on_the_platform_stays_there(world):
    cx, cy, _, h = _platform(world)
    robot = (cx - 3.0, cy, 0.0)
    world.reset(seed=0, robot_poses=[robot], ball_positions=[(cx, cy, h + BALL_RADIUS)])
    for _ in range(20):
        world.step(np.array([[0.0, 0.0, 1.0, 0.0]]))
    x, y, z = world.ball_position(0)
    assert z == pytest.approx(h + BALL_RADIUS, abs=0.01)
    assert world.ball_on_platform(0)


@pytest.mark.parametrize("name", ["field_size", "timestep", "control_dt", "platform_height",
                                  "platform_size", "charger_radius", "initial_battery"])
def test_nan_in_the_world_config_is_named(name):
    _one_line_error(lambda: WorldConfig(**{name: math.nan}), name, "finite", "nan")


@pytest.mark.parametrize("name", ["platform_center", "charger_center"])
def test_nan_in_a_world_config_point_is_named(name):
    _one_line_error(lambda: WorldConfig(**{name: (math.nan, 0.0)}), name, "finite")


def test_viterbi_refuses_probabilities_passed_as_logs():
    start, trans = np.array([0.6, 0.4]), np.array([[0.7, 0.3], [0.4, 0.6]])
    log_e = np.log(np.array([[0.5, 0.1], [0.4, 0.3]]))
    _one_line_error(lambda: viterbi(start, np.log(trans), log_e), "log_startprob", "<= 0",
                    "np.log")
    _one_line_error(lambda: viterbi(np.log(start), trans, log_e), "log_transmat", "<= 0")
    import scipy.sparse as sp

    _one_line_error(lambda: viterbi(np.log(start), sp.csr_array(trans), log_e), "log_transmat")
    # logs of probabilities that round a hair above 0 are still logs
    path, _ = viterbi(np.log(start), np.log(trans) + 1e-12, log_e)
    assert path.tolist() == viterbi(np.log(start), np.log(trans), log_e)[0].tolist()
