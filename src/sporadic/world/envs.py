"""Gymnasium and PettingZoo environments: put a ball onto the platform.

* :class:`BallToPlatformEnv` -- one robot, one ball; registered as
  ``sporadic/BallToPlatform-v0`` when :mod:`sporadic.world` is imported::

      import gymnasium as gym
      import sporadic.world  # registers the id
      env = gym.make("sporadic/BallToPlatform-v0")

* :class:`BallToPlatformParallelEnv` -- several robots and balls in one arena, a
  PettingZoo ``ParallelEnv``; :func:`parallel_env` is its raw factory.

The environments hold a :class:`~sporadic.world.World`; geometry and perception stay in
the world (its named queries), reward and episode end belong here.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from sporadic.world.perception import Observation
from sporadic.world.world import ACTUATOR_HIGH, ACTUATOR_LOW, ACTUATOR_NAMES, World, WorldConfig

__all__ = [
    "ENV_ID",
    "MAX_EPISODE_STEPS",
    "OBSERVATION_NAMES",
    "BallToPlatformEnv",
    "BallToPlatformParallelEnv",
    "parallel_env",
    "register_envs",
]

ENV_ID = "sporadic/BallToPlatform-v0"
"""Gymnasium id of :class:`BallToPlatformEnv`; bump the version when the dynamics change."""

MAX_EPISODE_STEPS = 900
"""Steps before truncation (``TimeLimit``): 90 s of simulated time at 10 Hz."""

OBSERVATION_NAMES = (
    "x_b", "y_b", "w_b", "h_b", "d_z", "theta_z", "ball_in_view", "d_c", "theta_c",
    "battery", "I_v", "I_omega", "I_paddle", "I_lift",
)
"""Names of the observation vector's entries, in order (see the env docstring's table)."""

def _obs_bounds(cfg: WorldConfig) -> tuple[np.ndarray, np.ndarray]:
    """Finite bounds of the observation vector (see the table in BallToPlatformEnv)."""
    diag = math.sqrt(2.0) * cfg.field_size
    low = [-1, -1, 0, 0, 0, -math.pi, 0, 0, -math.pi, 0,
           -2 * ACTUATOR_HIGH[0], -2 * ACTUATOR_HIGH[1], -0.5, -0.1]
    high = [1, 1, 4, 1, diag, math.pi, 1, diag, math.pi, 1,
            2 * ACTUATOR_HIGH[0], 2 * ACTUATOR_HIGH[1], 1.5, ACTUATOR_HIGH[3] + 0.1]
    return np.array(low, dtype=np.float32), np.array(high, dtype=np.float32)


def _observation_space(cfg: WorldConfig) -> spaces.Box:
    low, high = _obs_bounds(cfg)
    return spaces.Box(low, high, dtype=np.float32)


def _action_space() -> spaces.Box:
    return spaces.Box(
        ACTUATOR_LOW.astype(np.float32), ACTUATOR_HIGH.astype(np.float32), dtype=np.float32
    )


def _obs_vector(obs: Observation, actuators: np.ndarray, space: spaces.Box) -> np.ndarray:
    vec = np.empty(len(OBSERVATION_NAMES), dtype=np.float32)
    vec[:6] = obs.vector()
    vec[6] = 1.0 if obs.ball_in_view else 0.0
    vec[7:10] = (obs.d_c, obs.theta_c, obs.battery)
    vec[10:] = actuators
    return np.clip(vec, space.low, space.high)


def _check_render_mode(render_mode: str | None, modes: list[str]) -> None:
    if render_mode is not None and render_mode not in modes:
        raise ValueError(f"render_mode must be None or one of {modes}, got {render_mode!r}")


def _check_action(action: Any, space: spaces.Box, who: str) -> np.ndarray:
    try:
        a = np.asarray(action, dtype=float)
    except (TypeError, ValueError) as err:
        raise TypeError(
            f"{who} must be an array of {len(ACTUATOR_NAMES)} numbers {ACTUATOR_NAMES}, "
            f"got {type(action).__name__}"
        ) from err
    if a.shape != space.shape:
        raise ValueError(
            f"{who} must have shape {space.shape} ({', '.join(ACTUATOR_NAMES)}), got {a.shape}"
        )
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{who} must be finite, got {a.tolist()}")
    return a


class _Renderer:
    """Lazily created overview-camera renderer (needs ``MUJOCO_GL=egl`` when headless)."""

    def __init__(self, world: World, width: int, height: int) -> None:
        self.world, self.width, self.height = world, int(width), int(height)
        self._r: Any = None

    def frame(self) -> np.ndarray:
        import mujoco

        if self._r is None:
            m = self.world.model
            m.vis.global_.offwidth = max(int(m.vis.global_.offwidth), self.width)
            m.vis.global_.offheight = max(int(m.vis.global_.offheight), self.height)
            self._r = mujoco.Renderer(m, height=self.height, width=self.width)
        self._r.update_scene(self.world.data, camera="overview")
        return self._r.render().copy()

    def close(self) -> None:
        if self._r is not None:
            self._r.close()
            self._r = None


class BallToPlatformEnv(gym.Env):
    """One Pioneer-like robot must put one ball onto the elevated platform.

    The ball cannot be pushed up the platform's vertical sides: the robot has to grip it,
    lift it over the edge and let it go. Physics runs at 500 Hz, control at 10 Hz; the
    world checks at construction that the control step is an integer multiple of the
    physics step.

    Action space
    ------------
    ``Box(4,)`` float32, the skill layer's input I; out-of-range values are clipped by the
    world and reported in ``info["clipped"]``; NaN, inf or a wrong shape raise ValueError.

    =====  ==========  ========  =============  ===========================================
    index  name        unit      range          meaning
    =====  ==========  ========  =============  ===========================================
    0      v           m/s       [-1.2, 1.2]    translation velocity
    1      omega       rad/s     [-5.24, 5.24]  rotation velocity, counter-clockwise
    2      paddle      --        [0, 1]         paddle opening (1 = open, 0 = closed)
    3      lift        m         [0, 0.5]       lift height
    =====  ==========  ========  =============  ===========================================

    Observation space
    -----------------
    ``Box(14,)`` float32: the robot's own perception (the paper's o, Sec. 5, plus the flag
    and the energy drive's inputs) and its measured actuator values I. Values are clipped
    to the bounds below (D = field diagonal, 14.1 m for the 10 m field).

    =====  ============  =====  ================  =========================================
    index  name          unit   bounds            meaning
    =====  ============  =====  ================  =========================================
    0      x_b           --     [-1, 1]           ball image x (0 = centre, + right)
    1      y_b           --     [-1, 1]           ball image y (0 = centre, + up)
    2      w_b           --     [0, 4]            ball width / image width
    3      h_b           m      [0, 1]            height of the ball at the gripper
    4      d_z           m      [0, D]            distance of the platform centre
    5      theta_z       rad    [-pi, pi]         bearing of the platform centre
    6      ball_in_view  --     {0, 1}            1 if a ball is seen (else 0-2 are 0)
    7      d_c           m      [0, D]            distance of the charging spot
    8      theta_c       rad    [-pi, pi]         bearing of the charging spot
    9      battery       --     [0, 1]            battery level
    10     I_v           m/s    [-2.4, 2.4]       measured translation velocity
    11     I_omega       rad/s  [-10.5, 10.5]     measured rotation velocity
    12     I_paddle      --     [-0.5, 1.5]       measured paddle opening (about [0, 1])
    13     I_lift        m      [-0.1, 0.6]       measured lift height (about [0, 0.5])
    =====  ============  =====  ================  =========================================

    Rewards
    -------
    +1 when the ball comes to rest on the platform (the task drive's delivery). With
    ``shaping > 0`` a potential-based term is added, ``F = Phi(s') - Phi(s)`` with
    ``Phi = -shaping * (|robot - ball| + |ball - platform centre|)`` (horizontal distances,
    m); it leaves the optimal policy unchanged (Ng et al. 1999). Default 0: sparse.

    Episode end
    -----------
    Terminated when the ball is delivered or the robot has tipped over (roll or pitch over
    45°). Truncated by gymnasium's ``TimeLimit`` after :data:`MAX_EPISODE_STEPS` steps
    (set in the registration, not here). A diverging simulation raises
    :class:`~sporadic.world.SimulationDiverged`.

    Parameters
    ----------
    render_mode : {None, "rgb_array"}
        ``"rgb_array"``: :meth:`render` returns the ``overview`` camera image.
    shaping : float
        Weight of the potential-based shaping term, >= 0.
    world_config : WorldConfig, optional
        Arena; must have one robot and one ball. Default ``WorldConfig()``.
    render_width, render_height : int
        Size of rendered frames.

    Starts are random (robot pose, ball position) from ``self.np_random``, seeded only
    through ``reset(seed=...)``; ``options={"robot_pose": (x, y, yaw), "ball_position":
    (x, y)}`` fixes them.

    Info
    ----
    ``delivered`` (bool), ``tipped`` (bool), ``clipped`` (bool array (4,)),
    ``ball_in_gripper`` (bool), ``battery_empty`` (bool), ``time`` (s),
    ``wellbeing`` (float).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        render_mode: str | None = None,
        *,
        shaping: float = 0.0,
        world_config: WorldConfig | None = None,
        render_width: int = 640,
        render_height: int = 480,
    ) -> None:
        _check_render_mode(render_mode, self.metadata["render_modes"])
        if not (np.isfinite(shaping) and shaping >= 0.0):
            raise ValueError(f"shaping must be a finite weight >= 0, got {shaping}")
        cfg = world_config if world_config is not None else WorldConfig()
        if cfg.n_robots != 1 or cfg.n_balls != 1:
            raise ValueError(
                f"BallToPlatformEnv has one robot and one ball; world_config has "
                f"n_robots={cfg.n_robots}, n_balls={cfg.n_balls}. Use "
                "BallToPlatformParallelEnv for several"
            )
        self.render_mode = render_mode
        self.shaping = float(shaping)
        self.world = World(cfg)
        self.metadata = {**self.metadata, "render_fps": round(1.0 / cfg.control_dt)}
        self.action_space = _action_space()
        self.observation_space = _observation_space(cfg)
        self._renderer = _Renderer(self.world, render_width, render_height)
        self._potential = 0.0

    def _phi(self) -> float:
        if self.shaping == 0.0:
            return 0.0
        r = self.world.robot_pose(0)[:2]
        b = self.world.ball_position(0)[:2]
        p = self.world.platform_center
        return -self.shaping * float(np.hypot(*(r - b)) + np.hypot(*(b - p)))

    def _obs(self) -> np.ndarray:
        return _obs_vector(
            self.world.perceive(0), self.world.actuator_values(0), self.observation_space
        )

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode; see the class docstring for ``options``."""
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = set(options) - {"robot_pose", "ball_position"}
        if unknown:
            raise ValueError(
                f"unknown reset options {sorted(unknown)}; known: 'robot_pose', 'ball_position'"
            )
        poses = None if "robot_pose" not in options else np.asarray([options["robot_pose"]])
        balls = None if "ball_position" not in options else np.asarray([options["ball_position"]])
        self.world.reset(seed=self.np_random, robot_poses=poses, ball_positions=balls)
        self._potential = self._phi()
        return self._obs(), {"time": self.world.time, "wellbeing": self.world.wellbeing(0).value}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Hold ``action`` for one control step (0.1 s)."""
        a = _check_action(action, self.action_space, "action")
        report = self.world.step(a[None, :])
        delivered = len(report.deliveries) > 0
        tipped = bool(report.tipped[0])
        potential = self._phi()
        reward = float(len(report.deliveries)) + (potential - self._potential)
        self._potential = potential
        info = {
            "delivered": delivered,
            "tipped": tipped,
            "clipped": report.clipped[0].copy(),
            "ball_in_gripper": self.world.ball_in_gripper(0) is not None,
            "battery_empty": bool(report.battery_empty[0]) if report.battery_empty.size else False,
            "time": report.time,
            "wellbeing": self.world.wellbeing(0).value,
        }
        return self._obs(), reward, delivered or tipped, False, info

    def render(self) -> np.ndarray | None:
        """The ``overview`` camera image, (H, W, 3) uint8, when ``render_mode="rgb_array"``."""
        if self.render_mode is None:
            gym.logger.warn(
                "render() called without a render_mode; make the env with "
                'render_mode="rgb_array"'
            )
            return None
        return self._renderer.frame()

    def close(self) -> None:
        """Free the renderer."""
        self._renderer.close()


class BallToPlatformParallelEnv(ParallelEnv):
    """Several robots put several balls onto the platform (PettingZoo ``ParallelEnv``).

    Agents are ``"robot_0" ... "robot_{n-1}"``. Each agent's action and observation
    spaces are those of :class:`BallToPlatformEnv` (same tables), for its own robot.

    Rewards
    -------
    +1 to the robot credited with a delivery (the last one that held the ball); a ball
    that reaches the platform without having been held credits nobody.

    Episode end
    -----------
    An agent is terminated when its robot tips over (it then stands still for the rest
    of the episode); every agent is terminated when all balls are on the platform. All
    agents are truncated after ``max_cycles`` steps.

    Parameters
    ----------
    n_robots, n_balls : int
        Arena population (ignored when ``world_config`` is given).
    max_cycles : int
        Steps before truncation; default :data:`MAX_EPISODE_STEPS`.
    render_mode : {None, "rgb_array"}
    world_config : WorldConfig, optional
    render_width, render_height : int

    Seeding: ``reset(seed=...)`` seeds the starts; without a seed the previous generator
    continues.
    """

    metadata = {"render_modes": ["rgb_array"], "name": "ball_to_platform_v0", "render_fps": 10}

    def __init__(
        self,
        n_robots: int = 2,
        n_balls: int = 2,
        *,
        max_cycles: int = MAX_EPISODE_STEPS,
        render_mode: str | None = None,
        world_config: WorldConfig | None = None,
        render_width: int = 640,
        render_height: int = 480,
    ) -> None:
        _check_render_mode(render_mode, self.metadata["render_modes"])
        if isinstance(max_cycles, bool) or not isinstance(max_cycles, int) or max_cycles < 1:
            raise ValueError(f"max_cycles must be an int >= 1, got {max_cycles!r}")
        cfg = world_config if world_config is not None else WorldConfig(
            n_robots=n_robots, n_balls=n_balls
        )
        self.world = World(cfg)
        self.render_mode = render_mode
        self.max_cycles = max_cycles
        self.possible_agents = [f"robot_{i}" for i in range(cfg.n_robots)]
        self.agents: list[str] = []
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        self._obs_space = _observation_space(cfg)
        self._act_space = _action_space()
        self._renderer = _Renderer(self.world, render_width, render_height)
        self._rng: np.random.Generator | None = None
        self._cycles = 0
        self._hold = np.zeros((cfg.n_robots, 4))

    def observation_space(self, agent: str) -> spaces.Box:
        """The observation space of ``agent`` (the table of :class:`BallToPlatformEnv`).

        The same object on every call, as PettingZoo requires (seeding works through it).
        """
        return self._obs_space

    def action_space(self, agent: str) -> spaces.Box:
        """The action space of ``agent`` (the table of :class:`BallToPlatformEnv`)."""
        return self._act_space

    def _obs(self, agent: str) -> np.ndarray:
        i = self._index[agent]
        return _obs_vector(self.world.perceive(i), self.world.actuator_values(i), self._obs_space)

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, Any]]]:
        """Start an episode; returns observations and infos per agent."""
        if seed is not None or self._rng is None:
            self._rng = np.random.default_rng(seed)
        self.world.reset(seed=self._rng)
        self.agents = list(self.possible_agents)
        self._cycles = 0
        self._hold = np.zeros((self.world.n_robots, 4))
        self._hold[:, 2] = 1.0
        obs = {a: self._obs(a) for a in self.agents}
        return obs, {a: {} for a in self.agents}

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        """Apply one action per live agent for one control step."""
        if not isinstance(actions, dict):
            raise TypeError(f"actions must be a dict agent -> action, got {type(actions).__name__}")
        unknown = set(actions) - set(self.agents)
        if unknown:
            raise ValueError(
                f"actions for agents that are not live: {sorted(unknown)}; live: {self.agents}"
            )
        cmd = self._hold.copy()
        cmd[:, :2] = 0.0  # robots without an action stand still, gripper held
        for agent, action in actions.items():
            cmd[self._index[agent]] = _check_action(action, self._act_space, f"actions[{agent!r}]")
        report = self.world.step(cmd)
        self._hold[:, 2:] = np.clip(cmd[:, 2:], ACTUATOR_LOW[2:], ACTUATOR_HIGH[2:])
        self._cycles += 1
        rewards = dict.fromkeys(self.agents, 0.0)
        for _ball, robot in report.deliveries:
            name = self.possible_agents[robot] if robot >= 0 else None
            if name in rewards:
                rewards[name] += 1.0
        all_done = self.world.n_balls > 0 and all(
            self.world.ball_on_platform(j) for j in range(self.world.n_balls)
        )
        terminations = {a: bool(report.tipped[self._index[a]]) or all_done for a in self.agents}
        trunc = self._cycles >= self.max_cycles
        truncations = dict.fromkeys(self.agents, trunc)
        obs = {a: self._obs(a) for a in self.agents}
        infos = {
            a: {
                "tipped": bool(report.tipped[self._index[a]]),
                "clipped": report.clipped[self._index[a]].copy(),
                "ball_in_gripper": self.world.ball_in_gripper(self._index[a]) is not None,
                "wellbeing": self.world.wellbeing(self._index[a]).value,
            }
            for a in self.agents
        }
        self.agents = [a for a in self.agents if not (terminations[a] or truncations[a])]
        return obs, rewards, terminations, truncations, infos

    def render(self) -> np.ndarray | None:
        """The ``overview`` camera image when ``render_mode="rgb_array"``."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode")
            return None
        return self._renderer.frame()

    def close(self) -> None:
        """Free the renderer."""
        self._renderer.close()


def parallel_env(**kwargs: Any) -> BallToPlatformParallelEnv:
    """The raw PettingZoo parallel environment, no wrappers (PettingZoo's convention)."""
    return BallToPlatformParallelEnv(**kwargs)


def register_envs() -> None:
    """Register :data:`ENV_ID` with gymnasium (idempotent)."""
    if ENV_ID not in gym.registry:
        gym.register(
            id=ENV_ID,
            entry_point="sporadic.world.envs:BallToPlatformEnv",
            max_episode_steps=MAX_EPISODE_STEPS,
        )
