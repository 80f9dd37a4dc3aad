"""Who sees whom, and what each robot keeps of what it saw (DESIGN.md Sec. 6a).

Sight
-----
Robot ``i`` sees robot ``j`` exactly as :func:`sporadic.world.target_visible` decides
(the centre of ``j``'s body within ``max_range`` of ``i``'s camera, within +-fov/2 of
``i``'s heading, the straight line from the camera to it crossing no other body).
:func:`sight_matrix` evaluates it for every ordered pair at once: distances and bearings
for all pairs in one vectorised pass, and the ``mj_ray`` occlusion check only for the
pairs inside range and cone (a few in a hundred, since sight is sporadic).

Rolling buffers
---------------
Every observer keeps, per other robot, a *sighting window* (:class:`SightWindow`): what
it saw of that robot since it first caught sight of it -- pose, the balls' positions and
the robot's visible well-being, with the observer's noise
(:class:`~sporadic.world.ObserverConfig`, drawn as :class:`~sporadic.world.Observer` does)
and the unseen steps as gaps (``visible`` False, values 0.0). A window ends when the
robot has been out of sight for ``forget`` seconds, and it never grows beyond ``length``
seconds (the oldest steps are dropped). When the seen well-being has risen over the
window -- Alg. 1's e_1 < e_T, with e_1 and e_T the medians of the first and the last
``ends`` seen values and a rise of at least ``min_rise`` above the noise, confirmed by
:func:`sporadic.imitation.worth_imitating` (the one-sided test against the observer's
well-being noise) -- the window is *worth imitating*: :meth:`SightBuffers.push` returns it (as an
:class:`~sporadic.world.ObservedEpisode`) and starts a new one.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from sporadic.imitation import worth_imitating
from sporadic.world import ObservedEpisode, ObserverConfig

__all__ = ["SightConfig", "SightBuffers", "SightWindow", "sight_matrix"]


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def sight_matrix(world, config: ObserverConfig | None = None,
                 active: np.ndarray | None = None) -> np.ndarray:
    """Which robot sees which, in the world's current state: bool array (N, N).

    ``out[i, j]`` is :meth:`sporadic.world.World.sight_matrix` (the same answer as
    :func:`sporadic.world.target_visible` ``(world, i, j, config)``); the diagonal is
    False. ``active`` (bool (N,)) leaves robots out as observers and as targets (e.g. one
    that left the arena).
    """
    out = world.sight_matrix(config or ObserverConfig())
    if active is not None:
        a = np.asarray(active, dtype=bool)
        out &= a[:, None] & a[None, :]
    return out


@dataclass(frozen=True)
class SightConfig:
    """How a robot keeps and judges what it saw of another."""

    observer: ObserverConfig = ObserverConfig()
    """Sight limits and noise (the observer's own, as in the staged experiment)."""
    length: float = 90.0
    """Longest window (s); older steps are dropped."""
    forget: float = 10.0
    """Seconds out of sight after which a window ends."""
    min_rise: float = 0.1
    """Rise of the seen well-being (e_T - e_1) that makes a window worth imitating: above
    the observation noise (0.01) and above a few seconds of charging (about 0.008 per s);
    one delivery raises the well-being by 0.4."""
    ends: int = 3
    """Seen values whose median is e_1 (first) and e_T (last)."""
    min_seen: int = 20
    """Least seen steps in a window before it is judged."""

    def __post_init__(self) -> None:
        if not (self.length > 0 and self.forget > 0 and self.min_rise >= 0):
            raise ValueError(
                f"length and forget must be > 0 s and min_rise >= 0; got {self.length}, "
                f"{self.forget}, {self.min_rise}"
            )
        if self.ends < 1 or self.min_seen < 2 * self.ends:
            raise ValueError(f"ends must be >= 1 and min_seen >= 2*ends; got {self.ends}, "
                             f"{self.min_seen}")


class SightWindow:
    """What one observer saw of one robot since it first caught sight of it.

    Rows are control steps; ``visible[k]`` False marks a gap (values 0.0).
    """

    def __init__(self, n_balls: int, max_steps: int, ends: int = 3) -> None:
        self.times: deque = deque(maxlen=max_steps)
        self.visible: deque = deque(maxlen=max_steps)
        self.pose: deque = deque(maxlen=max_steps)
        self.balls: deque = deque(maxlen=max_steps)
        self.wellbeing: deque = deque(maxlen=max_steps)
        self.truth: deque = deque(maxlen=max_steps)
        self.n_balls = n_balls
        self.unseen = 0
        self.seen = 0
        self.first_seen: list[float] = []  # the first ``ends`` seen well-beings
        self.last_seen: deque = deque(maxlen=ends)  # the last ``ends``
        self._ends = ends

    def __len__(self) -> int:
        return len(self.times)

    def add(self, time: float, visible: bool, pose: np.ndarray, balls: np.ndarray,
            wellbeing: float, truth: str) -> None:
        """Append one step (values already noisy, or 0.0 for a gap)."""
        self.times.append(time)
        self.visible.append(visible)
        self.pose.append(pose)
        self.balls.append(balls)
        self.wellbeing.append(wellbeing)
        self.truth.append(truth)
        self.unseen = 0 if visible else self.unseen + 1
        if visible:
            self.seen += 1
            if len(self.first_seen) < self._ends:
                self.first_seen.append(wellbeing)
            self.last_seen.append(wellbeing)

    def rise(self) -> float:
        """Median of the last ``ends`` seen well-beings minus that of the first ``ends``.

        The first ones are those since the window began (they stay when the oldest steps
        are dropped: e_1 is where the episode began).
        """
        return float(sorted(self.last_seen)[len(self.last_seen) // 2]
                     - sorted(self.first_seen)[len(self.first_seen) // 2])

    def episode(self, target: int, observer: int, config: ObserverConfig) -> ObservedEpisode:
        """The window from its first seen step to its last, as an ObservedEpisode."""
        vis = np.array(self.visible, dtype=bool)
        idx = np.flatnonzero(vis)
        a, b = int(idx[0]), int(idx[-1]) + 1
        return ObservedEpisode(
            times=np.array(self.times, dtype=float)[a:b],
            visible=vis[a:b],
            pose=np.array(self.pose, dtype=float)[a:b],
            balls=np.array(self.balls, dtype=float).reshape(-1, self.n_balls, 3)[a:b],
            wellbeing=np.array(self.wellbeing, dtype=float)[a:b],
            target=target, observer=observer, config=config,
        )

    def truth_labels(self) -> list[str]:
        """What the seen robot really did, first to last seen step (scoring only).

        Never given to recognition.
        """
        vis = np.array(self.visible, dtype=bool)
        idx = np.flatnonzero(vis)
        return list(self.truth)[int(idx[0]) : int(idx[-1]) + 1]


class SightBuffers:
    """The rolling sighting windows of one observer, one per other robot.

    Parameters
    ----------
    observer : int
        The observing robot.
    n_robots, n_balls : int
    config : SightConfig
    dt : float
        Control step (s).
    rng : numpy Generator
        Source of the observation noise.
    """

    def __init__(self, observer: int, n_robots: int, n_balls: int, config: SightConfig,
                 dt: float, rng: np.random.Generator) -> None:
        self.observer = int(observer)
        self.config = config
        self.dt = float(dt)
        self.rng = rng
        self.n_balls = int(n_balls)
        self._max = max(2, int(math.ceil(config.length / dt)))
        self._forget = max(1, int(math.ceil(config.forget / dt)))
        self.windows: dict[int, SightWindow] = {}
        self.steps_seen = np.zeros(n_robots, dtype=np.int64)

    def push(self, time: float, seen: np.ndarray, poses: np.ndarray, balls: np.ndarray,
             wellbeing: np.ndarray, truth: list[str]) -> list[tuple[int, ObservedEpisode,
                                                                    list[str]]]:
        """Add one control step; return the windows that became worth imitating.

        Parameters
        ----------
        time : float
            Simulated time (s).
        seen : bool array (N,)
            Which robots this observer sees now (its row of :func:`sight_matrix`).
        poses : ndarray of shape (N, 3)
            The robots' true poses; the observer's noise is added here.
        balls : ndarray of shape (M, 3)
            The balls' true positions.
        wellbeing : ndarray of shape (N,)
            The robots' true well-being.
        truth : list of str
            What each robot is doing (scoring only).

        Returns
        -------
        list of (target, ObservedEpisode, truth labels)
        """
        cfg, oc = self.config, self.config.observer
        out = []
        for j in np.flatnonzero(seen):
            j = int(j)
            if j not in self.windows:
                self.windows[j] = SightWindow(self.n_balls, self._max, cfg.ends)
        # the observation noise of every robot seen now, in one draw per kind (rows in the
        # order of the windows)
        now = [j for j in self.windows if seen[j]]
        k = len(now)
        if k:
            pose_n = poses[now] + self.rng.normal(
                0.0, [oc.pose_noise_xy, oc.pose_noise_xy, oc.pose_noise_yaw], size=(k, 3))
            pose_n[:, 2] = _wrap(pose_n[:, 2])
            balls_n = balls + self.rng.normal(0.0, oc.ball_noise, size=(k, *balls.shape))
            wb_n = np.clip(wellbeing[now] + self.rng.normal(0.0, oc.wellbeing_noise, size=k),
                           0.0, 1.0).tolist()
        zero_pose, zero_balls = np.zeros(3), np.zeros_like(balls)  # a gap (never written)
        row = 0
        for j in list(self.windows):
            w = self.windows[j]
            if seen[j]:
                self.steps_seen[j] += 1
                w.add(time, True, pose_n[row], balls_n[row], wb_n[row], truth[j])
                row += 1
            else:
                w.add(time, False, zero_pose, zero_balls, 0.0, truth[j])
                if w.unseen >= self._forget:
                    del self.windows[j]
                    continue
            if seen[j] and w.seen >= cfg.min_seen:
                if w.rise() >= cfg.min_rise:
                    ep = w.episode(j, self.observer, oc)
                    # and Alg. 1's condition as the imitation layer tests it, against the noise
                    if worth_imitating(ep.wellbeing, seen=ep.visible,
                                       noise_std=oc.wellbeing_noise):
                        out.append((j, ep, w.truth_labels()))
                    del self.windows[j]
        return out
