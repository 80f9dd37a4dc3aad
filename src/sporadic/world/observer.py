"""What one robot may observe of another (DESIGN.md §2, "Observation of others").

An imitator sees of a demonstrator only three things: its pose, the balls' positions and
its well-being (the e_t of Alg. 1). Nothing of its internal state, its actuator values,
its commands or its skill labels. Each seen value carries Gaussian noise, and when the
demonstrator is out of the observer's sight -- outside its horizontal field of view, beyond
its range, or hidden behind something (an ``mj_ray`` from the observer's camera to the
demonstrator) -- the step is a gap: ``visible`` is False and the values of that step are
0.0 (never NaN), so that nobody can use them by accident without looking at the mask.

``observer=None`` stands for an external, always-seeing tracker (an overhead camera):
every step is visible, still with noise.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from sporadic._arrays import Size
from sporadic.rng import check_random_state
from sporadic.world.perception import wrap_angle
from sporadic.world.sight import sight_matrix

if TYPE_CHECKING:
    from sporadic.world.recording import Episode

__all__ = [
    "ObservedEpisode",
    "Observer",
    "ObserverConfig",
    "lose_bursts",
    "observe_episode",
    "target_visible",
]


@dataclass(frozen=True)
class ObserverConfig:
    """Sight and noise of an observing robot.

    Attributes
    ----------
    fov : float
        Horizontal field of view in rad (the robot camera's 60°); the demonstrator's centre
        must lie within ±fov/2 of the observer's heading.
    max_range : float
        Farthest distance (m) at which the demonstrator is seen.
    occlusion : bool
        Check with ``mj_ray`` that nothing stands between the observer's camera and the
        demonstrator (about 10-40 µs per check).
    pose_noise_xy : float
        Standard deviation (m) of the Gaussian noise on the demonstrator's x and y.
    pose_noise_yaw : float
        Standard deviation (rad) of the noise on its yaw (result wrapped to (-pi, pi]).
    ball_noise : float
        Standard deviation (m) of the noise on each ball coordinate.
    wellbeing_noise : float
        Standard deviation of the noise on the well-being (result clipped to [0, 1]).
    """

    fov: float = float(np.deg2rad(60.0))
    max_range: float = 8.0
    occlusion: bool = True
    pose_noise_xy: float = 0.02
    pose_noise_yaw: float = 0.02
    ball_noise: float = 0.02
    wellbeing_noise: float = 0.01

    def __post_init__(self) -> None:
        if not 0.0 < self.fov <= 2.0 * np.pi:
            raise ValueError(f"fov must be in (0, 2*pi] rad, got {self.fov}")
        if not self.max_range > 0.0:
            raise ValueError(f"max_range must be > 0 m, got {self.max_range}")
        for name in ("pose_noise_xy", "pose_noise_yaw", "ball_noise", "wellbeing_noise"):
            val = getattr(self, name)
            if not (np.isfinite(val) and val >= 0.0):
                raise ValueError(f"{name} must be a finite standard deviation >= 0, got {val}")


@dataclass(frozen=True)
class ObservedEpisode:
    """One demonstrator as seen by one observer over an episode.

    Attributes
    ----------
    times : ndarray of shape (T,)
        Simulated time (s) of each step, strictly increasing.
    visible : ndarray of shape (T,), dtype bool
        Whether the demonstrator was in sight at that step.
    pose : ndarray of shape (T, 3)
        Observed x (m), y (m), yaw (rad); 0.0 where not visible.
    balls : ndarray of shape (T, n_balls, 3)
        Observed ball positions (m); 0.0 where not visible.
    wellbeing : ndarray of shape (T,)
        Observed well-being in [0, 1]; 0.0 where not visible.
    target : int
        Index of the observed robot.
    observer : int or None
        Index of the observing robot, None for an external tracker.
    """

    times: np.ndarray
    visible: np.ndarray
    pose: np.ndarray
    balls: np.ndarray
    wellbeing: np.ndarray
    target: int = 0
    observer: int | None = None
    config: ObserverConfig = field(default_factory=ObserverConfig)

    def __post_init__(self) -> None:
        times = np.asarray(self.times, dtype=float)
        visible = np.asarray(self.visible)
        pose = np.asarray(self.pose, dtype=float)
        balls = np.asarray(self.balls, dtype=float)
        wellbeing = np.asarray(self.wellbeing, dtype=float)
        if times.ndim != 1:
            raise ValueError(f"times must have shape (T,), got {times.shape}")
        n = times.shape[0]
        if visible.dtype != bool:
            raise TypeError(
                f"visible must be a bool array of shape (T,), got dtype {visible.dtype}"
            )
        expected = {
            "visible": (visible, (n,)),
            "pose": (pose, (n, 3)),
            "wellbeing": (wellbeing, (n,)),
        }
        for name, (arr, shape) in expected.items():
            if arr.shape != shape:
                raise ValueError(
                    f"{name} must have shape {shape} (T={n} from times), got {arr.shape}"
                )
        if balls.ndim != 3 or balls.shape[0] != n or balls.shape[2] != 3:
            raise ValueError(f"balls must have shape (T={n}, n_balls, 3), got {balls.shape}")
        for name, arr in (("times", times), ("pose", pose), ("balls", balls),
                          ("wellbeing", wellbeing)):
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"{name} must be finite (gaps are marked by `visible`, not NaN)")
        if n > 1 and not np.all(np.diff(times) > 0):
            raise ValueError("times must be strictly increasing")
        if np.any((wellbeing < 0.0) | (wellbeing > 1.0)):
            raise ValueError("wellbeing must lie in [0, 1]")
        for name, arr in (("times", times), ("visible", visible), ("pose", pose),
                          ("balls", balls), ("wellbeing", wellbeing)):
            arr = arr.copy()
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    def __len__(self) -> int:
        return int(self.times.shape[0])

    n_balls = Size("balls", 1, "Number of balls.")

    @property
    def visible_fraction(self) -> float:
        """Fraction of steps in which the demonstrator was seen (0.0 for an empty episode)."""
        return float(self.visible.mean()) if len(self) else 0.0


# --------------------------------------------------------------------------- geometry
def lose_bursts(
    observed: ObservedEpisode,
    fraction: float,
    burst_seconds: tuple[float, float],
    rng: np.random.Generator,
) -> ObservedEpisode:
    """``observed`` with bursts of frames lost (unseen), until ``fraction`` of them are.

    Bursts of a length uniform in ``burst_seconds`` start at uniformly drawn frames (they may
    overlap and merge) until at least ``fraction`` of all frames are lost; lost frames get
    ``visible = False`` and zero values, as a gap in sight does.
    """
    if not 0.0 <= fraction < 1.0:
        raise ValueError(f"lost_fraction must lie in [0, 1); got {fraction!r}")
    lo, hi = (float(x) for x in burst_seconds)
    if not 0.0 < lo <= hi:
        raise ValueError(f"burst_seconds must be (lo, hi) with 0 < lo <= hi; got {burst_seconds}")
    n = len(observed)
    lost = np.zeros(n, dtype=bool)
    if fraction <= 0.0 or n < 2:
        return observed
    dt = float(np.median(np.diff(observed.times)))
    while lost.mean() < fraction:
        length = max(1, int(round(rng.uniform(lo, hi) / dt)))
        start = int(rng.integers(0, n))
        lost[start:start + length] = True
    vis = observed.visible & ~lost
    return dataclasses.replace(
        observed, visible=vis,
        pose=np.where(vis[:, None], observed.pose, 0.0),
        balls=np.where(vis[:, None, None], observed.balls, 0.0),
        wellbeing=np.where(vis, observed.wellbeing, 0.0),
    )


def _body_id(model: mujoco.MjModel, name: str) -> int:
    bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
    if bid < 0:
        raise ValueError(f"the world's model has no body named {name!r}")
    return int(bid)


def _camera_id(model: mujoco.MjModel, name: str) -> int:
    cid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, name)
    if cid < 0:
        raise ValueError(f"the world's model has no camera named {name!r}")
    return int(cid)


def target_visible(
    world: Any,
    observer: int,
    target: int,
    config: ObserverConfig | None = None,
) -> bool:
    """Whether robot ``observer`` can see robot ``target`` in the world's current state.

    Seen means: the target's body centre is within ``config.max_range`` of the observer's
    camera, within ±``config.fov``/2 of the observer's heading, and (if
    ``config.occlusion``) the straight line from the camera to it crosses no other body.

    Parameters
    ----------
    world : World
        Must have ``model``, ``data`` (kinematics up to date) and ``robot_pose(i)``.
    observer, target : int
        Robot indices, different from each other.
    config : ObserverConfig, optional
        Sight limits; the defaults when None.

    Returns
    -------
    bool
    """
    cfg = config or ObserverConfig()
    if observer == target:
        raise ValueError(f"observer and target must be different robots, both are {observer}")
    model, data = world.model, world.data
    tgt_body = int(model.body_rootid[_body_id(model, f"robot{target}")])
    obs_body = int(model.body_rootid[_body_id(model, f"robot{observer}")])
    cam = _camera_id(model, f"robot{observer}_cam")
    yaw = float(world.robot_pose(observer)[2])
    seen = sight_matrix(
        model,
        data,
        np.array([cam]),
        np.array([obs_body, tgt_body]),
        np.array([yaw, 0.0]),
        fov=cfg.fov,
        max_range=cfg.max_range,
        occlusion=cfg.occlusion,
        observers=[0],
    )
    return bool(seen[0, 1])


# --------------------------------------------------------------------------- observing
class Observer:
    """Accumulates what robot ``observer`` sees of robot ``target``, one step at a time.

    Parameters
    ----------
    target : int
        The observed robot (the demonstrator).
    observer : int or None
        The observing robot (the imitator); None for an external tracker that always sees.
    config : ObserverConfig, optional
        Sight and noise; the defaults when None.
    seed : int, Generator or None
        Source of the observation noise.

    Examples
    --------
    Typical use inside a run loop (``world`` is a :class:`World` with two robots)::

        obs = Observer(target=0, observer=1, seed=0)
        for _ in range(100):
            world.step(commands)
            obs.observe(world)
        seen = obs.episode()
    """

    def __init__(
        self,
        target: int,
        observer: int | None = None,
        config: ObserverConfig | None = None,
        seed: int | np.random.Generator | None = None,
    ) -> None:
        self.target = int(target)
        self.observer = None if observer is None else int(observer)
        if self.observer is not None and self.observer == self.target:
            raise ValueError(f"observer and target must differ, both are {self.target}")
        self.config = config or ObserverConfig()
        self._rng = check_random_state(seed)
        self._times: list[float] = []
        self._visible: list[bool] = []
        self._pose: list[np.ndarray] = []
        self._balls: list[np.ndarray] = []
        self._wellbeing: list[float] = []

    def _add(self, time: float, visible: bool, pose: np.ndarray, balls: np.ndarray,
             wellbeing: float) -> None:
        cfg = self.config
        if visible:
            noisy_pose = pose + self._rng.normal(
                0.0, [cfg.pose_noise_xy, cfg.pose_noise_xy, cfg.pose_noise_yaw]
            )
            noisy_pose[2] = float(wrap_angle(float(noisy_pose[2])))
            noisy_balls = balls + self._rng.normal(0.0, cfg.ball_noise, size=balls.shape)
            noisy_wb = float(np.clip(wellbeing + self._rng.normal(0.0, cfg.wellbeing_noise),
                                     0.0, 1.0))
        else:
            noisy_pose = np.zeros(3)
            noisy_balls = np.zeros_like(balls)
            noisy_wb = 0.0
        self._times.append(float(time))
        self._visible.append(bool(visible))
        self._pose.append(noisy_pose)
        self._balls.append(noisy_balls)
        self._wellbeing.append(noisy_wb)

    def observe(self, world: Any) -> bool:
        """Observe the target in the world's current state; return whether it was seen."""
        from sporadic.world.recording import _drive_state, _n_balls

        visible = self.observer is None or target_visible(
            world, self.observer, self.target, self.config
        )
        pose = np.asarray(world.robot_pose(self.target), dtype=float)
        balls = np.array([world.ball_position(j) for j in range(_n_balls(world))], dtype=float)
        self._add(float(world.time), visible, pose, balls.reshape(-1, 3),
                  _drive_state(world, self.target)[2])
        return visible

    def episode(self) -> ObservedEpisode:
        """Everything observed so far as an :class:`ObservedEpisode`."""
        n_b = self._balls[0].shape[0] if self._balls else 0
        return ObservedEpisode(
            times=np.array(self._times, dtype=float),
            visible=np.array(self._visible, dtype=bool),
            pose=np.array(self._pose, dtype=float).reshape(-1, 3),
            balls=np.array(self._balls, dtype=float).reshape(-1, n_b, 3),
            wellbeing=np.array(self._wellbeing, dtype=float),
            target=self.target,
            observer=self.observer,
            config=self.config,
        )


def observe_episode(
    episode: Episode,
    target: int,
    observer: int | None = None,
    *,
    config: ObserverConfig | None = None,
    seed: int | np.random.Generator | None = None,
    world: Any = None,
    steps: Sequence[int] | slice | None = None,
) -> ObservedEpisode:
    """What ``observer`` would have seen of ``target`` in a recorded episode.

    Parameters
    ----------
    episode : Episode
        A recording (see :mod:`sporadic.world.recording`).
    target : int
        The observed robot.
    observer : int or None
        The observing robot; None for an external tracker.
    config : ObserverConfig, optional
        Sight and noise; the defaults when None.
    seed : int, Generator or None
        Source of the observation noise.
    world : World, optional
        A world built from the same config as the recording. Needed when ``observer`` is
        not None: each step's ``qpos`` is written into it (``mj_forward``) to evaluate sight
        and occlusion exactly as live; its previous state is restored afterwards.
    steps : sequence of int or slice, optional
        The steps to observe (a "sporadic" window); default all.

    Returns
    -------
    ObservedEpisode
    """
    cfg = config or ObserverConfig()
    obs = Observer(target=target, observer=observer, config=cfg, seed=seed)
    if not 0 <= target < episode.n_robots:
        raise ValueError(f"target must be a robot index in [0, {episode.n_robots}), got {target}")
    if observer is not None and not 0 <= observer < episode.n_robots:
        raise ValueError(
            f"observer must be a robot index in [0, {episode.n_robots}) or None, got {observer}"
        )
    idx = np.arange(len(episode))
    if steps is not None:
        idx = idx[steps] if isinstance(steps, slice) else np.asarray(steps, dtype=int)
    if observer is not None and world is None:
        raise ValueError(
            "observe_episode needs `world` (built from the episode's config) when an observer "
            "robot is given, to evaluate its sight; pass world=World(config) or observer=None"
        )
    saved = None
    if world is not None:
        if world.model.nq != episode.qpos.shape[1]:
            raise ValueError(
                f"world has nq={world.model.nq} but the episode's qpos has "
                f"{episode.qpos.shape[1]} columns; build the world from the episode's config"
            )
        saved = (world.data.qpos.copy(), world.data.qvel.copy(), float(world.data.time))
    try:
        for k in idx:
            visible = True
            if observer is not None:
                world.data.qpos[:] = episode.qpos[k]
                mujoco.mj_forward(world.model, world.data)
                visible = target_visible(world, observer, target, cfg)
            obs._add(
                float(episode.times[k]),
                visible,
                np.array(episode.robot_pose[k, target], dtype=float),
                np.array(episode.balls[k], dtype=float),
                float(episode.wellbeing[k, target]),
            )
    finally:
        if saved is not None:
            world.data.qpos[:] = saved[0]
            world.data.qvel[:] = saved[1]
            world.data.time = saved[2]
            mujoco.mj_forward(world.model, world.data)
    if not obs._times:
        return ObservedEpisode(
            times=np.zeros(0), visible=np.zeros(0, dtype=bool), pose=np.zeros((0, 3)),
            balls=np.zeros((0, episode.n_balls, 3)), wellbeing=np.zeros(0),
            target=target, observer=observer, config=cfg,
        )
    return obs.episode()
