"""World.sight_matrix: who sees whom, against a pair-by-pair reference and hand-made scenes."""

import math

import mujoco
import numpy as np
import pytest

from sporadic.world import (
    ACTUATOR_HIGH,
    ACTUATOR_LOW,
    ObserverConfig,
    World,
    WorldConfig,
    target_visible,
)


def _reference_sees(world, i, j, cfg):
    """The pair test as ``target_visible`` did it before the batched query (verbatim logic)."""
    m, d = world.model, world.data
    cam = np.array(d.cam_xpos[m.camera(f"robot{i}_cam").id])
    tgt = np.array(d.xipos[m.body(f"robot{j}").id])
    dx, dy = tgt[:2] - cam[:2]
    if float(np.hypot(dx, dy)) > cfg.max_range:
        return False
    bearing = (np.arctan2(dy, dx) - world.robot_pose(i)[2] + np.pi) % (2 * np.pi) - np.pi
    if abs(bearing) > cfg.fov / 2:
        return False
    if not cfg.occlusion:
        return True
    own, target = m.body(f"robot{i}").id, m.body(f"robot{j}").id
    geomid = np.zeros(1, dtype=np.int32)
    pnt = cam.copy()
    for _ in range(2 * m.ngeom + 1):
        vec = tgt - pnt
        dist = mujoco.mj_ray(m, d, pnt, vec, None, 1, -1, geomid)
        if geomid[0] < 0 or dist < 0 or dist >= 1.0:
            return True
        root = m.body_rootid[m.geom_bodyid[geomid[0]]]
        if root == target:
            return True
        if root != own:
            return False
        pnt = pnt + vec * (dist + 1e-6)
    return False


@pytest.mark.parametrize("occlusion", [True, False])
def test_sight_matrix_equals_the_pair_by_pair_reference_on_random_walks(occlusion):
    world = World(WorldConfig(n_robots=10, n_balls=6))
    cfg = ObserverConfig(occlusion=occlusion, max_range=6.0)
    rng = np.random.default_rng(3)
    n_seen = n_pairs_in_cone = 0
    for seed in range(4):
        world.reset(seed=seed)
        for k in range(30):
            if k % 5 == 0:
                cmd = rng.uniform(ACTUATOR_LOW * 0.5, ACTUATOR_HIGH * 0.5, size=(10, 4))
            world.step(cmd)
            got = world.sight_matrix(cfg)
            ref = np.array([[i != j and _reference_sees(world, i, j, cfg) for j in range(10)]
                            for i in range(10)])
            assert np.array_equal(got, ref)
            assert np.array_equal(world.sees(k % 10, cfg), ref[k % 10])
            n_seen += int(got.sum())
            n_pairs_in_cone += int(
                sum(_reference_sees(world, i, j, ObserverConfig(occlusion=False, max_range=6.0))
                    for i in range(10) for j in range(10) if i != j)
            )
    # both branches of the test were taken: pairs seen, and pairs in the cone but hidden
    assert n_seen > 50
    if occlusion:
        assert n_pairs_in_cone > n_seen


def test_the_platform_and_robots_occlude_and_the_cone_is_60_degrees():
    world = World(WorldConfig(n_robots=4, n_balls=0))
    cx, cy = world.platform_center
    # 0 and 1 face each other across the platform; 3 stands behind 2, both facing +x
    world.reset(robot_poses=[
        [cx - 1.5, cy, 0.0],
        [cx + 1.5, cy, math.pi],
        [-2.0, -3.0, 0.0],
        [-4.0, -3.0, 0.0],
    ])
    s = world.sight_matrix()
    assert not s[0, 1] and not s[1, 0]  # the platform is between them
    assert s[3, 2] and not s[2, 3]  # 3 sees 2's back, 2 does not look back
    assert not np.diag(s).any()
    # without the occlusion test the platform no longer hides them
    assert world.sight_matrix(ObserverConfig(occlusion=False))[0, 1]
    # the cone: targets at 30 deg -+ 2 deg off the heading, facing the observer (so that
    # their centre of mass, behind the axle, lies on the line of sight)
    half, r, ox, oy = math.radians(30.0), 2.5, -3.0, -3.0
    a_in, a_out = half - math.radians(2.0), -(half + math.radians(2.0))
    world.reset(robot_poses=[
        [ox, oy, 0.0],
        [cx + 1.5, cy, math.pi],
        [ox + r * math.cos(a_in), oy + r * math.sin(a_in), a_in + math.pi],
        [ox + r * math.cos(a_out), oy + r * math.sin(a_out), a_out + math.pi],
    ])
    s = world.sight_matrix()
    assert s[0, 2] and not s[0, 3]
    # target_visible (the observer's pair test) is the same query
    for i in range(4):
        for j in range(4):
            if i != j:
                assert target_visible(world, i, j) == s[i, j]


def test_range_limits_sight():
    world = World(WorldConfig(n_robots=2, n_balls=0))
    world.reset(robot_poses=[[-4.0, -2.0, 0.0], [3.5, -2.0, 0.0]])
    d = float(np.hypot(*(world.data.xipos[world.model.body("robot1").id][:2]
                         - world.data.cam_xpos[world.model.camera("robot0_cam").id][:2])))
    assert world.sight_matrix(ObserverConfig(max_range=d + 0.01))[0, 1]
    assert not world.sight_matrix(ObserverConfig(max_range=d - 0.01))[0, 1]
