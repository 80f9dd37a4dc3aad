"""Perspective transform: the demonstrator's episode through the imitator's own perception."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sporadic.imitation.perspective import (
    SubjectiveEpisode,
    perspective_transform,
    platform_occludes,
)
from sporadic.skills.demonstrators import ScriptedDemonstrator
from sporadic.skills.handcrafted import IDLE
from sporadic.world import (
    EpisodeRecorder,
    ObservedEpisode,
    ObserverConfig,
    World,
    WorldConfig,
    observe_episode,
)

NOISELESS = ObserverConfig(
    pose_noise_xy=0.0, pose_noise_yaw=0.0, ball_noise=0.0, wellbeing_noise=0.0
)


@pytest.fixture(scope="module")
def recorded():
    """One scripted demonstration (approach, lift, carry) recorded in a 1-robot world."""
    cfg = WorldConfig()
    world = World(cfg)
    world.reset(seed=3)
    demo = ScriptedDemonstrator()
    rec = EpisodeRecorder()
    obs = world.perceive(0)
    demo.reset(obs)
    for _ in range(700):
        cmd = demo.act(obs, world.actuator_values(0))[None]
        report = world.step(cmd)
        rec.record(world, cmd, ["" if demo.current_skill == IDLE else demo.current_skill],
                   report=report)
        if demo.finished:
            break
        obs = world.perceive(0)
    return rec.episode(), cfg


def test_perfect_observer_gives_the_demonstrators_own_perception(recorded):
    episode, cfg = recorded
    seen = observe_episode(episode, target=0, observer=None, config=NOISELESS, seed=0)
    sub = perspective_transform(seen, cfg)
    own = episode.obs[:, 0]
    assert sub.obs.shape == own.shape == (len(episode), 6)
    # the ball-in-view flag agrees (occlusion by the platform modelled; no robot occludes here)
    assert np.mean(sub.ball_in_view == episode.ball_in_view[:, 0]) >= 0.99
    both = sub.ball_in_view & episode.ball_in_view[:, 0]
    err = np.abs(sub.obs - own)
    # image coordinates: the analytic camera assumes an upright robot (pitch < 1 deg)
    assert err[both, :3].max() < 0.02
    # h_b, d_z, theta_z are exact functions of pose and balls
    assert err[:, 3:].max() < 1e-6
    assert np.all(sub.valid) and np.all(sub.observed)
    assert sub.wellbeing == pytest.approx(episode.wellbeing[:, 0])
    labels = episode.labels[:, 0]
    assert {"approach_ball", "lift_ball", "approach_goal"} <= set(labels.tolist())


def test_lifted_ball_shows_as_h_b_in_the_subjective_view(recorded):
    episode, cfg = recorded
    seen = observe_episode(episode, target=0, observer=None, config=NOISELESS, seed=0)
    sub = perspective_transform(seen, cfg)
    carry = episode.labels[:, 0] == "approach_goal"
    assert np.median(sub.obs[carry, 3]) > 0.3  # the ball is up at the gripper


def _episode(visible, n_balls=1):
    n = len(visible)
    t = 0.1 * np.arange(1, n + 1)
    pose = np.column_stack([np.linspace(-3.0, -1.0, n), np.full(n, -2.0), np.full(n, 3.1)])
    pose[:, 2] = np.where(np.arange(n) % 2, 3.1, -3.1)  # yaw wraps at +-pi every frame
    balls = np.tile(np.array([[-4.0, -2.0, 0.11]] * n_balls), (n, 1, 1))
    vis = np.asarray(visible, dtype=bool)
    z = lambda a: np.where(vis.reshape((-1,) + (1,) * (a.ndim - 1)), a, 0.0)  # noqa: E731
    return ObservedEpisode(times=t, visible=vis, pose=z(pose), balls=z(balls),
                           wellbeing=z(np.full(n, 0.5)))


def test_short_gaps_are_bridged_long_gaps_and_ends_are_invalid():
    vis = [True, True, False, False, True, True, False, False, False, False, False, False,
           True, True, False]
    sub = perspective_transform(_episode(vis), max_gap=3)
    assert sub.observed.tolist() == vis
    assert sub.valid.tolist() == [True] * 6 + [False] * 6 + [True, True, False]
    assert np.all(np.isfinite(sub.obs))
    assert sub.step_valid.tolist() == [
        True, True, True, True, True, False, False, False, False, False, False, False, True,
        False,
    ]
    # bridged frames interpolate the track: d_z changes smoothly through the gap, and the
    # yaw's wrap at +-pi does not make the bearing jump
    dz = sub.field("d_z")[:6]
    assert np.all(np.abs(np.diff(dz)) < 0.5)
    assert np.all(np.abs(np.diff(sub.field("theta_z")[:6])) < 0.1)


def test_smoothing_reduces_noise_on_the_track():
    n = 60
    rng = np.random.default_rng(0)
    ep = _episode([True] * n)
    noisy = dataclasses.replace(ep, pose=ep.pose + rng.normal(0, [0.02, 0.02, 0.0], (n, 3)))
    clean = perspective_transform(ep).field("d_z")
    raw = perspective_transform(noisy).field("d_z")
    smooth = perspective_transform(noisy, smooth=5).field("d_z")
    assert np.std(np.diff(smooth) - np.diff(clean)) < 0.5 * np.std(np.diff(raw) - np.diff(clean))


def test_platform_hides_a_ball_behind_it():
    # behind the platform (the line of sight crosses it low), off to the side, short of it,
    # and high above its top
    hidden = platform_occludes(
        [1.0, 3.0, 0.27],
        np.array([[5.0, 3.0, 0.11], [5.0, 0.0, 0.11], [2.0, 3.0, 0.11], [5.0, 3.0, 0.9]]),
        (3.0, 3.0), 1.0, 0.3,
    )
    assert hidden.tolist() == [True, False, False, False]


def test_bad_input_gives_clear_errors():
    with pytest.raises(ValueError, match="at least 2"):
        perspective_transform(_episode([True]))
    with pytest.raises(ValueError, match="never seen"):
        perspective_transform(_episode([False, False, False]))
    with pytest.raises(TypeError, match="ObservedEpisode"):
        perspective_transform(np.zeros((5, 6)))
    with pytest.raises(ValueError, match="max_gap"):
        perspective_transform(_episode([True, True]), max_gap=-1)
    with pytest.raises(ValueError, match="smooth"):
        perspective_transform(_episode([True, True]), smooth=0)
    with pytest.raises(ValueError, match="battery"):
        perspective_transform(_episode([True, True])).field("battery")
    assert isinstance(perspective_transform(_episode([True, True])), SubjectiveEpisode)
