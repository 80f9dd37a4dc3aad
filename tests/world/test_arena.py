"""Arena: the named geometric queries against brute force, and its checks."""

import mujoco
import numpy as np
import pytest

from sporadic.world import Arena, World, WorldConfig


def _square_points(arena, n=400):
    """A dense grid of the platform's footprint (the brute-force oracle's square)."""
    h = 0.5 * arena.platform_size
    u = np.linspace(-h, h, n)
    g = np.stack(np.meshgrid(u, u), axis=-1).reshape(-1, 2)
    return g + np.asarray(arena.platform_center)


def test_platform_gap_is_the_distance_to_the_footprint():
    arena = Arena(platform_center=(-1.0, 2.0), platform_size=1.5)
    pts = _square_points(arena)
    rng = np.random.default_rng(0)
    xy = rng.uniform(-5, 5, size=(200, 2))
    brute = np.min(np.linalg.norm(pts[None] - xy[:, None], axis=2), axis=1)
    got = np.array([arena.platform_gap(p) for p in xy])
    inside = np.all(np.abs(xy - arena.platform_center) <= 0.75, axis=1)
    assert np.all(got[inside] == 0.0)
    # the grid spacing (1.5 / 399 m) bounds the brute force's error
    assert got[~inside] == pytest.approx(brute[~inside], abs=0.004)
    assert arena.platform_gaps(xy).tolist() == got.tolist()


def test_segment_crosses_platform_agrees_with_dense_sampling():
    arena = Arena(platform_center=(1.0, -1.0), platform_size=1.0)
    rng = np.random.default_rng(1)
    n_cross = 0
    for _ in range(400):
        p, q = rng.uniform(-4, 4, size=(2, 2))
        margin = float(rng.uniform(0.0, 0.5))
        t = np.linspace(0.0, 1.0, 20001)[:, None]
        pts = p + t * (q - p)
        brute = bool(np.any(np.all(np.abs(pts - arena.platform_center) < 0.5 + margin, axis=1)))
        got = arena.segment_crosses_platform(p, q, margin)
        # sampling at 1/20000 of the segment can only miss a corner clipped by less
        if got != brute:
            assert got and not brute
        else:
            n_cross += got
    assert n_cross > 40
    # the sampled test of the handcrafted skills is never more than the exact one
    for _ in range(200):
        p, q = rng.uniform(-4, 4, size=(2, 2))
        if arena.path_samples_cross_platform(p, q, 0.3):
            assert arena.segment_crosses_platform(p, q, 0.3)


def test_platform_occludes_agrees_with_mujoco_rays():
    arena = Arena(platform_center=(-2.0, 1.5))
    world = World(WorldConfig.in_arena(arena, n_robots=1, n_balls=0))
    world.reset(robot_poses=[[4.0, -4.0, 0.0]])
    m, d = world.model, world.data
    box = m.geom("platform_geom").id
    rng = np.random.default_rng(2)
    geomid = np.zeros(1, dtype=np.int32)
    n_hidden = n_box = 0
    for _ in range(300):
        start = np.array([*rng.uniform(-4.5, 4.5, 2), rng.uniform(0.05, 0.6)])
        end = np.array([*rng.uniform(-4.5, 4.5, 2), rng.uniform(0.05, 0.6)])
        if arena.platform_gap(start[:2]) < 0.05 or arena.platform_gap(end[:2]) < 0.05:
            continue
        hidden = bool(arena.platform_occludes(start, end[None])[0])
        dist = mujoco.mj_ray(m, d, start, end - start, None, 1, -1, geomid)
        # the first geom on the segment is the platform's box: the slab test must say hidden
        if 0 <= dist < 1.0 and geomid[0] == box:
            assert hidden
            n_box += 1
        n_hidden += hidden
    assert n_box > 10 and n_hidden >= n_box


def test_world_config_in_arena_round_trips_and_bad_arenas_name_the_field():
    arena = Arena(field_size=12.0, platform_center=(-3.0, 4.0), platform_size=0.8,
                  platform_height=0.25, charger_center=(4.0, 4.0), charger_radius=0.5)
    cfg = WorldConfig.in_arena(arena, n_robots=2)
    assert cfg.arena == arena and cfg.n_robots == 2
    assert World(cfg).arena == arena
    with pytest.raises(ValueError, match="platform"):
        Arena(platform_center=(4.8, 0.0))
    with pytest.raises(ValueError, match="charger_center"):
        Arena(charger_center=(float("nan"), 0.0))
    with pytest.raises(ValueError, match="platform_size"):
        Arena(platform_size=-1.0)
    with pytest.raises(TypeError, match="Arena"):
        WorldConfig.in_arena({"platform_center": (0, 0)})
