"""Charging: the handcrafted approach-charger stand-in, and waiting on the spot until charged.

* :class:`ApproachCharger` -- drive to the charging spot, round the platform when it is in
  the way (the stand-in for the learned approach charger, and the energy reflex of the
  society's robots);
* :class:`ChargeOnArrival` -- wrap an approach-charger skill so that it waits on the spot
  until the battery is full (or stops rising).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from sporadic.skills.base import Skill
from sporadic.skills.errors import approach_charger_error
from sporadic.skills.handcrafted import pose_from_landmarks
from sporadic.world import CHARGER_CENTER, CONTROL_DT, PLATFORM_CENTER, PLATFORM_SIZE, Observation
from sporadic.world.arena import segment_samples_in_square as _segment_hits_square

__all__ = ["ApproachCharger", "ChargeOnArrival"]


class ApproachCharger:
    """Drive to the charging spot and stay on it until the battery is full (stand-in).

    A handcrafted stand-in for the imitator's *learned* approach-charger skill (error
    :func:`~sporadic.skills.errors.approach_charger_way_error` over the way round the
    platform): it steers
    by the charger's bearing (``omega = 2 theta_c``, ``v = 0.5 cos^3(theta_c) min(1, d_c)``
    m/s), going round the platform by its nearest free corner when the platform is in the
    way (the pose comes from the two landmarks), stops within ``dock_radius`` of the
    spot's centre, and waits there while charging.

    Done when the battery reaches ``full`` while on the spot, or after ``timeout`` s.

    Parameters
    ----------
    full : float, default 0.98
    dock_radius : float, default 0.15
    timeout : float, default 150.0
    platform_center, charger_center, platform_size :
        The map.
    """

    name = "approach_charger"

    def __init__(
        self,
        full: float = 0.98,
        dock_radius: float = 0.15,
        timeout: float = 150.0,
        platform_center: Sequence[float] = PLATFORM_CENTER,
        charger_center: Sequence[float] = CHARGER_CENTER,
        platform_size: float = PLATFORM_SIZE,
    ) -> None:
        self.full = full
        self.dock_radius = dock_radius
        self.timeout = timeout
        self.platform_center = tuple(platform_center)
        self.charger_center = tuple(charger_center)
        self.platform_size = platform_size
        self.start(None)

    def error(self, obs: Observation) -> float:
        """:func:`~sporadic.skills.errors.approach_charger_error`."""
        return float(approach_charger_error(obs))

    def start(self, obs: Observation | None) -> None:
        """Reset the step counter and the detour."""
        self.steps = 0
        self._corner: np.ndarray | None = None

    def _via(self, pose: np.ndarray) -> np.ndarray:
        """The next waypoint: the spot, or the first corner of the shortest way round.

        The way round is the shortest of pose -> corner (-> adjacent corner) -> spot whose
        legs keep 0.3 m off the platform (corners 0.75 m out from its faces, diagonally);
        a corner within 0.3 m counts as reached. From behind the platform on the diagonal
        through the spot, one corner does not do: its leg to the spot crosses the platform.
        """
        c = np.asarray(self.platform_center, dtype=float)
        goal = np.asarray(self.charger_center, dtype=float)
        half = 0.5 * self.platform_size
        if self._corner is not None:
            if float(np.linalg.norm(self._corner - pose[:2])) > 0.3:
                return self._corner
            self._corner = None
        if not _segment_hits_square(pose[:2], goal, c, half + 0.4):
            return goal

        def free(a: np.ndarray, b: np.ndarray) -> bool:
            return not _segment_hits_square(a, b, c, half + 0.3)

        corners = [c + (half + 0.75) * np.array([sx, sy])
                   for sx in (-1.0, 1.0) for sy in (-1.0, 1.0)]
        best, best_len = goal, math.inf
        for q in corners:
            to_q = float(np.linalg.norm(q - pose[:2]))
            if to_q <= 0.3 or not free(pose[:2], q):
                continue
            for r in (None, *corners):
                if r is None:
                    ok, length = free(q, goal), to_q + float(np.linalg.norm(goal - q))
                else:
                    ok = r is not q and free(q, r) and free(r, goal)
                    length = (to_q + float(np.linalg.norm(r - q))
                              + float(np.linalg.norm(goal - r)))
                if ok and length < best_len:
                    best, best_len = q, length
        self._corner = None if best is goal else best
        return best

    def act(self, obs: Observation, actuators: np.ndarray) -> np.ndarray:
        """Command (4,): drive to the spot with open paddles and the lift down, then wait."""
        self.steps += 1
        if obs.d_c <= self.dock_radius:
            return np.array([0.0, 0.0, 1.0, 0.0])
        pose = pose_from_landmarks(obs, self.platform_center, self.charger_center)
        target = self._via(pose)
        dx, dy = target[0] - pose[0], target[1] - pose[1]
        dist = math.hypot(dx, dy)
        bearing = (math.atan2(dy, dx) - pose[2] + math.pi) % (2 * math.pi) - math.pi
        omega = float(np.clip(2.0 * bearing, -1.5, 1.5))
        v = 0.5 * max(0.0, math.cos(bearing)) ** 3 * min(1.0, dist)
        return np.array([v, omega, 1.0, 0.0])

    def done(self, obs: Observation) -> bool:
        """Charged on the spot, or timed out."""
        if obs.d_c <= self.dock_radius + 0.1 and obs.battery >= self.full:
            return True
        return self.steps * CONTROL_DT >= self.timeout - 1e-9


class ChargeOnArrival:
    """Run an approach-charger skill, stop on the spot and wait there until charged.

    A learned approach-charger skill steers by the charger's error; it does not know that
    a battery has to fill on the spot, and its stopping rule (no improvement for
    ``patience`` steps) also fires when it was knocked off course (a ball in the way, a
    turn on the spot that first raises the error). This wrapper adds only *when* to stop,
    never how to steer:

    * it runs the wrapped skill; the first time the robot is within ``dock_radius`` of
      the charger's centre (or the skill is done there) it stands still while the battery
      rises, until ``full`` (or until the battery has not risen for ``patience`` s: not
      on the spot after all);
    * if the wrapped skill ends away from the spot, it is started again from where the
      robot is, until ``retry`` s have passed since the run began (0: never).

    Same name and error as the wrapped skill.

    Parameters
    ----------
    skill : Skill
        The approach-charger skill.
    full : float, default 0.98
    dock_radius : float, default 0.35
        The charging spot's radius is 0.4 m (of the robot's axle centre).
    patience : float, default 2.0
    retry : float, default 30.0
        Seconds since the start within which a skill that ended off the spot is restarted.

    Attributes
    ----------
    restarts : int
        Restarts of the wrapped skill in the current run.
    """

    def __init__(
        self,
        skill: Skill,
        full: float = 0.98,
        dock_radius: float = 0.35,
        patience: float = 2.0,
        retry: float = 30.0,
    ) -> None:
        self.skill = skill
        self.name = skill.name
        self.full = full
        self.dock_radius = dock_radius
        self.patience = patience
        self.retry = retry
        self.start(None)

    def error(self, obs: Observation) -> float:
        """The wrapped skill's error."""
        return float(self.skill.error(obs))

    def start(self, obs: Observation | None) -> None:
        """Start the wrapped skill."""
        self._waiting = False
        self._best = -1.0
        self._since = 0
        self._steps = 0
        self.restarts = 0
        if obs is not None:
            self.skill.start(obs)

    def act(self, obs: Observation, actuators: np.ndarray) -> np.ndarray:
        """The wrapped skill's command, then standing still with open paddles."""
        if self._waiting:
            return np.array([0.0, 0.0, 1.0, 0.0])
        return np.asarray(self.skill.act(obs, actuators), dtype=float)

    def done(self, obs: Observation) -> bool:
        """Charged, or the wrapped skill ended away from the spot and no retry is left."""
        self._steps += 1
        if not self._waiting:
            arrived = obs.d_c <= self.dock_radius
            if not arrived and not self.skill.done(obs):
                return False
            if not arrived:
                if self._steps * CONTROL_DT < self.retry - 1e-9:
                    self.skill.start(obs)
                    self.restarts += 1
                    return False
                return True
            if obs.battery >= self.full:
                return True
            self._waiting = True
            self._best, self._since = obs.battery, 0
            return False
        if obs.battery >= self.full:
            return True
        if obs.battery > self._best + 1e-9:
            self._best, self._since = obs.battery, 0
        else:
            self._since += 1
        return self._since * CONTROL_DT >= self.patience
