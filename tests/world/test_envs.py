"""Gymnasium and PettingZoo conformance, determinism, rewards and clear errors."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import parallel_api_test

import sporadic.world  # noqa: F401  (registers the id)
from sporadic.world import ENV_ID, WorldConfig
from sporadic.world.envs import (
    OBSERVATION_NAMES,
    BallToPlatformEnv,
    BallToPlatformParallelEnv,
    parallel_env,
)


def test_registered_id_makes_the_env_with_a_time_limit():
    env = gym.make(ENV_ID)
    assert env.spec.max_episode_steps == 900
    assert isinstance(env.unwrapped, BallToPlatformEnv)
    env.close()


# The action space is the world's physical limits (the brief's choice), not [-1, 1]:
# gymnasium's checker recommends normalising and says so in a warning; nothing else may warn.
@pytest.mark.filterwarnings("ignore:.*symmetric and normalized space:UserWarning")
def test_gymnasium_env_checker_passes():
    env = gym.make(ENV_ID)
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


def test_parallel_env_passes_the_pettingzoo_api_test():
    env = parallel_env(n_robots=2, n_balls=2, max_cycles=60)
    parallel_api_test(env, num_cycles=60)
    env.close()


def _rollout(env, seed, steps):
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    out = [obs]
    for _ in range(steps):
        obs, rew, term, trunc, _ = env.step(env.action_space.sample())
        out.append(np.append(obs, rew))
        if term or trunc:
            break
    return out


def test_same_seed_gives_the_identical_trajectory_and_another_seed_does_not():
    a = _rollout(BallToPlatformEnv(), 3, 30)
    b = _rollout(BallToPlatformEnv(), 3, 30)
    c = _rollout(BallToPlatformEnv(), 4, 30)
    assert len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert not np.array_equal(a[0], c[0])


def test_parallel_env_is_deterministic_under_a_seed():
    def run(seed):
        env = BallToPlatformParallelEnv(n_robots=2, n_balls=1, max_cycles=20)
        obs, _ = env.reset(seed=seed)
        for agent in env.possible_agents:
            env.action_space(agent).seed(seed)
        trace = [np.concatenate([obs[a] for a in env.possible_agents])]
        while env.agents:
            acts = {a: env.action_space(a).sample() for a in env.agents}
            obs, *_ = env.step(acts)
            trace.append(np.concatenate([obs[a] for a in obs]))
        return trace

    a, b = run(9), run(9)
    assert len(a) == 21 and all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))


def test_observation_vector_follows_the_documented_table():
    env = BallToPlatformEnv()
    obs, _ = env.reset(seed=0, options={"robot_pose": (0.0, 0.0, 0.0),
                                        "ball_position": (2.0, 0.0)})
    assert obs.shape == (len(OBSERVATION_NAMES),) and obs.dtype == np.float32
    o = env.world.perceive(0)
    named = dict(zip(OBSERVATION_NAMES, obs.tolist(), strict=True))
    assert named["ball_in_view"] == 1.0
    assert named["x_b"] == pytest.approx(o.x_b, abs=1e-6)
    assert named["w_b"] == pytest.approx(o.w_b, abs=1e-6)
    assert named["d_z"] == pytest.approx(o.d_z, abs=1e-5)
    assert named["battery"] == pytest.approx(1.0)
    assert named["I_paddle"] == pytest.approx(1.0, abs=1e-6)


def test_delivery_gives_plus_one_and_terminates():
    env = BallToPlatformEnv()
    env.reset(seed=0, options={"robot_pose": (0.0, 0.0, 0.0), "ball_position": (-2.0, -2.0)})
    world = env.world
    cx, cy = world.config.platform_center
    # put the ball just above the platform's top: it drops and rests there
    world.data.qpos[world._ball_qpos[0] : world._ball_qpos[0] + 3] = (cx, cy, 0.5)
    rewards, done = [], False
    for _ in range(30):
        _, r, term, trunc, info = env.step(np.array([0.0, 0.0, 1.0, 0.0], dtype=np.float32))
        rewards.append(r)
        if term:
            done = True
            break
    assert done and info["delivered"] and not info["tipped"]
    assert sum(rewards) == 1.0


def test_shaping_is_potential_based():
    env = BallToPlatformEnv(shaping=0.5)
    env.reset(seed=1)
    phi0 = env._phi()
    total = 0.0
    for _ in range(10):
        _, r, term, _, _ = env.step(np.array([0.6, 0.2, 1.0, 0.0], dtype=np.float32))
        total += r
    # no delivery: the shaped returns telescope to Phi(s_T) - Phi(s_0)
    assert total == pytest.approx(env._phi() - phi0, abs=1e-9)


def test_bad_actions_and_arguments_raise_clear_errors():
    env = BallToPlatformEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action must have shape \(4,\)"):
        env.step(np.zeros(3))
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan, 0, 1, 0]))
    with pytest.raises(TypeError, match="action must be an array"):
        env.step({"v": 1.0})
    _, _, _, _, info = env.step(np.array([5.0, 0.0, 1.0, 0.0]))
    assert info["clipped"][0]
    with pytest.raises(ValueError, match="unknown reset options"):
        env.reset(options={"speed": 1})
    with pytest.raises(ValueError, match="one robot and one ball"):
        BallToPlatformEnv(world_config=WorldConfig(n_robots=2))
    with pytest.raises(ValueError, match="render_mode"):
        BallToPlatformEnv(render_mode="human")
    penv = BallToPlatformParallelEnv(n_robots=2, n_balls=1)
    penv.reset(seed=0)
    with pytest.raises(ValueError, match="not live"):
        penv.step({"robot_7": np.zeros(4)})
    with pytest.raises(ValueError, match=r"actions\['robot_0'\] must have shape"):
        penv.step({"robot_0": np.zeros(5)})


def test_rgb_array_render_returns_an_overview_image():
    env = BallToPlatformEnv(render_mode="rgb_array", render_width=160, render_height=120)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8 and frame.std() > 5
    env.close()
