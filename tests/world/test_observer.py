"""What one robot may observe of another: sight, occlusion, noise, gaps, no leaks."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sporadic.world import World, WorldConfig
from sporadic.world.observer import (
    ObservedEpisode,
    Observer,
    ObserverConfig,
    observe_episode,
    target_visible,
)
from sporadic.world.recording import EpisodeRecorder

NOISELESS = ObserverConfig(pose_noise_xy=0.0, pose_noise_yaw=0.0, ball_noise=0.0,
                           wellbeing_noise=0.0)


@pytest.fixture(scope="module")
def world():
    return World(WorldConfig(n_robots=2, n_balls=1))


def _place(world, observer_pose, target_pose, ball=(0.0, -4.0)):
    world.reset(robot_poses=[observer_pose, target_pose], ball_positions=[ball])


def test_target_in_front_is_seen_behind_or_far_is_not(world):
    _place(world, [-2.0, -2.0, 0.0], [0.0, -2.0, 0.0])
    assert target_visible(world, 0, 1)
    _place(world, [-2.0, -2.0, np.pi], [0.0, -2.0, 0.0])  # looking away
    assert not target_visible(world, 0, 1)
    _place(world, [-2.0, -2.0, np.deg2rad(40.0)], [0.0, -2.0, 0.0])  # 40 deg > fov/2
    assert not target_visible(world, 0, 1)
    assert target_visible(world, 0, 1, ObserverConfig(fov=np.deg2rad(90.0)))
    _place(world, [-4.0, -2.0, 0.0], [4.0, -2.0, 0.0])  # 8 m apart: at the default range
    assert not target_visible(world, 0, 1, ObserverConfig(max_range=5.0))


def test_platform_between_the_robots_hides_the_target(world):
    cx, cy = world.config.platform_center
    _place(world, [cx - 2.0, cy, 0.0], [cx + 1.5, cy, np.pi])
    assert not target_visible(world, 0, 1)
    assert target_visible(world, 0, 1, dataclasses.replace(NOISELESS, occlusion=False))
    # the observer's own gripper never hides the target
    _place(world, [cx - 2.0, cy - 2.0, 0.0], [cx - 1.0, cy - 2.0, 0.0])
    assert target_visible(world, 0, 1)


def test_noiseless_observation_is_the_truth_and_gaps_are_zeros(world):
    _place(world, [-2.0, -2.0, 0.0], [0.0, -2.0, 0.3])
    obs = Observer(target=1, observer=0, config=NOISELESS, seed=0)
    assert obs.observe(world)
    world.step(np.array([[0.0, 1.5, 1.0, 0.0], [0.0, 0.0, 1.0, 0.0]]))
    for _ in range(20):  # the observer turns away: the target leaves its sight
        world.step(np.array([[0.0, 1.5, 1.0, 0.0], [0.0, 0.0, 1.0, 0.0]]))
        obs.observe(world)
    ep = obs.episode()
    assert ep.visible[0] and not ep.visible.all()
    assert np.allclose(ep.pose[0], [0.0, -2.0, 0.3], atol=1e-6)
    assert ep.wellbeing[0] == pytest.approx(world.wellbeing(1).value, abs=0.01)
    assert np.all(ep.pose[~ep.visible] == 0.0)
    assert np.all(ep.balls[~ep.visible] == 0.0)
    assert np.all(ep.wellbeing[~ep.visible] == 0.0)
    assert np.all(np.isfinite(ep.pose))
    assert 0.0 < ep.visible_fraction < 1.0


def test_noise_has_the_configured_standard_deviation(world):
    _place(world, [-2.0, -2.0, 0.0], [0.0, -2.0, 0.0])
    cfg = ObserverConfig(pose_noise_xy=0.05, pose_noise_yaw=0.1, ball_noise=0.03,
                         wellbeing_noise=0.0)
    obs = Observer(target=1, observer=None, config=cfg, seed=3)
    for _ in range(4000):
        obs.observe(world)
        world.data.time += 0.1  # a static scene sampled again and again
    ep = obs.episode()
    err = ep.pose - world.robot_pose(1)
    assert np.std(err[:, 0]) == pytest.approx(0.05, rel=0.05)
    assert np.std(err[:, 2]) == pytest.approx(0.1, rel=0.05)
    assert np.std(ep.balls[:, 0, 2] - world.ball_position(0)[2]) == pytest.approx(0.03, rel=0.05)
    assert abs(np.mean(err[:, 1])) < 0.005


def test_an_observed_episode_holds_nothing_of_the_demonstrators_internals():
    names = {f.name for f in dataclasses.fields(ObservedEpisode)}
    assert names == {"times", "visible", "pose", "balls", "wellbeing", "target", "observer",
                     "config"}


def test_observing_a_recording_equals_observing_live():
    world = World(WorldConfig(n_robots=2, n_balls=1))
    world.reset(robot_poses=[[-2.0, -2.0, 0.0], [0.0, -2.0, 0.0]], ball_positions=[[1.0, 1.0]])
    rec = EpisodeRecorder()
    live = Observer(target=1, observer=0, seed=11)
    cmd = np.array([[0.0, 0.8, 1.0, 0.0], [0.5, 0.0, 1.0, 0.0]])
    for _ in range(30):
        world.step(cmd)
        rec.record(world, cmd)
        live.observe(world)
    seen_live = live.episode()
    state = world.data.qpos.copy()
    seen_rec = observe_episode(rec.episode(), target=1, observer=0, seed=11, world=world)
    assert np.array_equal(world.data.qpos, state)  # the world is given back unchanged
    for name in ("times", "visible", "pose", "balls", "wellbeing"):
        assert np.array_equal(getattr(seen_live, name), getattr(seen_rec, name)), name
    assert seen_live.visible.any() and not seen_live.visible.all()
    window = observe_episode(rec.episode(), target=1, steps=slice(5, 15), seed=0)
    assert len(window) == 10 and window.visible.all()


def test_same_seed_same_observation():
    world = World(WorldConfig(n_robots=2, n_balls=1))
    world.reset(seed=5)
    a = Observer(target=1, seed=5)
    b = Observer(target=1, seed=5)
    for _ in range(5):
        world.step(np.zeros((2, 4)))
        a.observe(world)
        b.observe(world)
    assert np.array_equal(a.episode().pose, b.episode().pose)


def test_validation_errors_name_the_problem():
    t = np.array([0.1, 0.2])
    ok = dict(times=t, visible=np.array([True, False]), pose=np.zeros((2, 3)),
              balls=np.zeros((2, 1, 3)), wellbeing=np.zeros(2))
    ObservedEpisode(**ok)
    with pytest.raises(ValueError, match="pose must have shape"):
        ObservedEpisode(**dict(ok, pose=np.zeros((2, 2))))
    with pytest.raises(TypeError, match="visible must be a bool"):
        ObservedEpisode(**dict(ok, visible=np.array([1, 0])))
    with pytest.raises(ValueError, match="finite"):
        ObservedEpisode(**dict(ok, pose=np.full((2, 3), np.nan)))
    with pytest.raises(ValueError, match="strictly increasing"):
        ObservedEpisode(**dict(ok, times=t[::-1]))
    with pytest.raises(ValueError, match=r"wellbeing must lie in \[0, 1\]"):
        ObservedEpisode(**dict(ok, wellbeing=np.array([0.5, 1.5])))
    with pytest.raises(ValueError, match="fov"):
        ObserverConfig(fov=0.0)
    with pytest.raises(ValueError, match="pose_noise_xy"):
        ObserverConfig(pose_noise_xy=-1.0)
    with pytest.raises(ValueError, match="observer and target must differ"):
        Observer(target=1, observer=1)
