"""The charger approach in a crowded arena: the way round the platform, and the peel-off."""

from __future__ import annotations

import numpy as np
import pytest

from sporadic.skills import Unstick
from sporadic.skills.charger import ApproachCharger
from sporadic.world import World, WorldConfig


def _drive_to_pad(pose, peel, seconds=120.0):
    """One robot with the society's charger approach (1 m pad) from ``pose``; (d_c, pose)."""
    w = World(WorldConfig(n_robots=1, n_balls=1, paddles_hit_robots=False, charger_radius=1.0))
    w.reset(seed=0, robot_poses=np.array([pose]), ball_positions=np.array([[0.0, 0.0]]))
    a = w.config.arena
    c = Unstick(ApproachCharger(dock_radius=0.85, platform_center=a.platform_center,
                                charger_center=a.charger_center, platform_size=a.platform_size),
                peel=peel)
    o = w.perceive(0)
    c.start(o)
    for _ in range(int(round(seconds / w.config.control_dt))):
        w.step(c.act(o, w.actuator_values(0))[None])
        o = w.perceive(0)
        if c.done(o):
            c.start(o)
        if o.d_c <= 0.85:
            break
    return float(o.d_c), w.robot_pose(0)


def test_the_way_round_from_behind_the_platform_on_the_diagonal_goes_by_two_corners():
    """At the corner on the diagonal through the spot, one corner does not do (its leg to
    the spot crosses the platform): the next waypoint is an adjacent corner, not itself
    (the old rule chose the corner it stood on and stopped there for good)."""
    c = ApproachCharger(platform_center=(3.0, 3.0), charger_center=(-3.5, -3.5),
                        platform_size=1.0)
    c.start(None)
    q = c._via(np.array([4.25, 4.25, np.pi]))
    assert sorted(np.round(q, 2).tolist()) == [1.75, 4.25]  # (4.25, 1.75) or (1.75, 4.25)
    d_c, _ = _drive_to_pad((4.7, 3.91, np.pi), peel=False, seconds=60.0)
    assert d_c <= 0.85


@pytest.mark.parametrize("peel", [False, True])
def test_a_robot_along_a_wall_peels_off_forwards_only_with_peel(peel):
    """Its side on the north wall, facing east: turning in place swings an end into the
    wall, reversing drives into it; only forward back-offs free it."""
    d_c, pose = _drive_to_pad((-3.68, 4.74, -0.25), peel=peel)
    if peel:
        assert d_c <= 0.85
    else:
        assert d_c > 7.0 and pose[1] > 4.6  # still at the wall, 8 m from the pad
