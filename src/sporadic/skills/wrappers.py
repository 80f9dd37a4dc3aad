"""Skill wrappers for a robot that lives on its own: search first, and back off when stuck.

A learned skill is a law over the situation it was explored in. Two situations of a long
life lie outside every such law, and a robot that meets them stands still for the rest of
its life (measured: the living robots of ``benchmarks/strategy.py`` on seeds 0 and 4 spent
1,100-1,650 of 1,800 s pressed against the platform, running 3-s skills that never moved):

* *no ball in view*: the learned approach ball's law is over the ball's image (Eq. 1 is
  undefined without a ball); :class:`SearchFirst` looks for one first -- the search of the
  handcrafted :class:`~sporadic.skills.handcrafted.ApproachBall` (drive to where the ball was
  last seen, turn once on the spot, drive round the platform, turn again) -- and hands over
  to the learned law as soon as a ball is in view;
* *pressed against an obstacle*: a forward-only law that drives into the platform's side
  cannot back off it. :class:`Unstick` is a stall reflex under any skill, like the bumper
  reflex of a Pioneer's firmware: when the skill has commanded motion for ``window`` s and
  the robot has neither moved nor turned (its pose from the two landmarks, which the robot
  perceives), it reverses and turns for ``back_time`` s, then gives the skill back; after
  ``max_backoffs`` back-offs in one run with no progress of the skill's error between them
  the run ends, so that the strategy chooses again (a skill that stalls again and again
  without getting nearer its goal cannot do it from here).

Both keep the wrapped skill's name and error, and only add steps the wrapped skill could not
take; while a ball is in view and the robot moves, every command is the wrapped skill's.

A third wrapper is for a skill learned by guided exploration: :class:`FromRest` starts it
with the gripper at rest, as its exploration tries did (:func:`gripper_at_rest`).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from typing import Any

import numpy as np

from sporadic.skills.base import Skill
from sporadic.skills.handcrafted import ApproachBall, pose_from_landmarks
from sporadic.world import CHARGER_CENTER, CONTROL_DT, PLATFORM_CENTER, Observation

__all__ = ["HELD_H_B", "REST_MAX", "FromRest", "SearchFirst", "Unstick", "gripper_at_rest"]


def _seconds(name: str, value: float, least: float = 0.0) -> float:
    value = float(value)
    if not np.isfinite(value) or value <= least:
        raise ValueError(f"{name} must be a finite number of seconds > {least}; got {value!r}")
    return value


class SearchFirst:
    """Search for a ball while none is in view, run the wrapped skill while one is.

    Parameters
    ----------
    skill : Skill
        A skill whose law needs the ball in view (the learned approach ball).
    search : Skill, optional
        Whose commands are used while no ball is in view; default the handcrafted
        :class:`~sporadic.skills.handcrafted.ApproachBall` (its search: memory of the last
        sighting, a turn on the spot, a drive round the platform). It is stepped every
        control step, so that it remembers where the ball was last seen.
    max_search : float, default 60.0
        Seconds without a ball in view after which the run ends (done).

    Attributes
    ----------
    searched : float
        Seconds of search in the current run.

    Examples
    --------
    >>> from sporadic.skills import ApproachBall
    >>> SearchFirst(ApproachBall()).name
    'approach_ball'
    """

    def __init__(self, skill: Skill, search: Skill | None = None, max_search: float = 60.0):
        self.skill = skill
        self.search = ApproachBall() if search is None else search
        self.name = skill.name
        self.max_search = _seconds("max_search", max_search)
        self.start(None)

    def error(self, obs: Observation) -> float:
        """The wrapped skill's error."""
        return float(self.skill.error(obs))

    def start(self, obs: Observation | None) -> None:
        """Start the search; the wrapped skill starts when a ball is first in view."""
        self._active = False
        self._unseen = 0
        self.searched = 0.0
        if obs is not None:
            self.search.start(obs)

    def act(self, obs: Observation, actuators: np.ndarray) -> np.ndarray:
        """The wrapped skill's command with a ball in view, else the search's."""
        search_cmd = np.asarray(self.search.act(obs, actuators), dtype=float)
        if obs.ball_in_view:
            if not self._active:
                self.skill.start(obs)
                self._active = True
            self._unseen = 0
            return np.asarray(self.skill.act(obs, actuators), dtype=float)
        self._active = False
        self._unseen += 1
        self.searched += CONTROL_DT
        return search_cmd

    def done(self, obs: Observation) -> bool:
        """The wrapped skill is done (ball in view), or ``max_search`` s without a ball."""
        if obs.ball_in_view and self._active:
            return bool(self.skill.done(obs))
        return self._unseen * CONTROL_DT >= self.max_search - 1e-9


class Unstick:
    """Stall reflex: back off when the wrapped skill drives but the robot does not move.

    The robot's pose comes from its perception (:func:`pose_from_landmarks`, the platform and
    the charger); stalled means: over the last ``window`` s the commanded speed averaged at
    least ``min_speed`` m/s (or the turn rate ``min_turn`` rad/s) while the robot moved less
    than ``min_motion`` m and turned less than ``min_rotation`` rad. Then for ``back_time`` s
    it reverses at ``back_speed`` m/s and turns at ``back_turn`` rad/s (alternating sides
    from one back-off to the next), paddles and lift as the skill last commanded; then the
    wrapped skill goes on. A back-off at which the skill's error is not lower by ``progress``
    (relative) than at every earlier back-off of the run counts as *futile* (the first never
    does); after ``max_backoffs``
    futile back-offs in a row the run ends once the robot is free (``done``). Without the
    limit a push against a stuck ball went on between back-offs for 30 minutes and the
    battery ran empty; ending every run at its second back-off instead cut pushes that were
    getting somewhere (edge success of the scripted rule 0.86 -> 0.66 on one seed).
    ``done`` is False while backing off.

    With ``peel=True`` every third and fourth back-off of four drives *forward* instead
    (reverse one side, reverse the other, forward one side, forward the other, and again;
    counted over the wrapper's life, so a run restarted after its futile back-offs goes on
    with the next): a robot lying along a wall with its side on it can neither turn in place
    (both ends swing into the wall) nor reverse away when its back points at the wall, but
    it peels off forwards turning away from it; alone at the north wall with its charger
    approach, reversing only backed off 34 times in 120 s and stayed (the society's robots
    use it).

    Parameters
    ----------
    skill : Skill
    window : float, default 2.0
    min_speed : float, default 0.1
    min_turn : float, default 0.3
    min_motion : float, default 0.03
    min_rotation : float, default 0.05
    back_time : float, default 1.5
    back_speed : float, default 0.2
    back_turn : float, default 0.8
    max_backoffs : int, default 3
        Futile back-offs in a row after which the run ends (0: no limit).
    progress : float, default 0.05
        Relative fall of the error between two back-offs that makes the second not futile.
    peel : bool, default False
        Forward back-offs too (see above).
    platform_center, charger_center : (x, y), optional
        The landmarks the pose is triangulated from (default: the arena's).

    Attributes
    ----------
    backoffs : int
        Back-offs in the current run.
    futile : int
        Futile back-offs in a row (see above).
    total_backoffs : int
        Back-offs since the wrapper was made.

    Examples
    --------
    >>> from sporadic.skills import PushBall
    >>> Unstick(PushBall()).name
    'push_ball'
    """

    def __init__(
        self,
        skill: Skill,
        window: float = 2.0,
        min_speed: float = 0.1,
        min_turn: float = 0.3,
        min_motion: float = 0.03,
        min_rotation: float = 0.05,
        back_time: float = 1.5,
        back_speed: float = 0.2,
        back_turn: float = 0.8,
        max_backoffs: int = 3,
        progress: float = 0.05,
        platform_center: Sequence[float] = PLATFORM_CENTER,
        charger_center: Sequence[float] = CHARGER_CENTER,
        peel: bool = False,
    ) -> None:
        self.skill = skill
        self.peel = bool(peel)
        self.name = skill.name
        self.window = _seconds("window", window, least=CONTROL_DT)
        self.back_time = _seconds("back_time", back_time)
        for key, val in (("min_speed", min_speed), ("min_turn", min_turn),
                         ("min_motion", min_motion), ("min_rotation", min_rotation),
                         ("back_speed", back_speed), ("back_turn", back_turn)):  # fmt: skip
            if not np.isfinite(val) or val < 0.0:
                raise ValueError(f"{key} must be finite and >= 0; got {val!r}")
        self.min_speed, self.min_turn = float(min_speed), float(min_turn)
        self.min_motion, self.min_rotation = float(min_motion), float(min_rotation)
        self.back_speed, self.back_turn = float(back_speed), float(back_turn)
        if isinstance(max_backoffs, bool) or not isinstance(max_backoffs, int | np.integer) or (
            max_backoffs < 0
        ):
            raise ValueError(f"max_backoffs must be an int >= 0; got {max_backoffs!r}")
        self.max_backoffs = int(max_backoffs)
        if not np.isfinite(progress) or not 0.0 <= progress < 1.0:
            raise ValueError(f"progress must be in [0, 1); got {progress!r}")
        self.progress = float(progress)
        self.platform_center = tuple(platform_center)
        self.charger_center = tuple(charger_center)
        self.total_backoffs = 0
        self._side = 1.0
        self.start(None)

    def error(self, obs: Observation) -> float:
        """The wrapped skill's error."""
        return float(self.skill.error(obs))

    def start(self, obs: Observation | None) -> None:
        """Start the wrapped skill with an empty stall window."""
        self.backoffs = 0
        self.futile = 0
        self._err_at_backoff = np.inf
        self._back = 0
        self._last = np.array([0.0, 0.0, 1.0, 0.0])
        n = max(1, int(round(self.window / CONTROL_DT)))
        self._poses: deque[np.ndarray] = deque(maxlen=n + 1)
        self._cmds: deque[tuple[float, float]] = deque(maxlen=n)
        if obs is not None:
            self.skill.start(obs)

    def _stalled(self) -> bool:
        if len(self._cmds) < self._cmds.maxlen:
            return False
        n = len(self._cmds)
        speed = sum(abs(v) for v, _ in self._cmds) / n
        turn = sum(abs(w) for _, w in self._cmds) / n
        if speed < self.min_speed and turn < self.min_turn:
            return False  # not trying to move
        (ax, ay, ayaw), (bx, by, byaw) = self._poses[0].tolist(), self._poses[-1].tolist()
        moved = math.hypot(bx - ax, by - ay)
        turned = abs(math.remainder(byaw - ayaw, 2.0 * math.pi))
        return moved < self.min_motion and turned < self.min_rotation

    def act(self, obs: Observation, actuators: np.ndarray) -> np.ndarray:
        """The wrapped skill's command, or the back-off while stalled."""
        self._poses.append(pose_from_landmarks(obs, self.platform_center, self.charger_center))
        if self._back == 0 and self._stalled():
            self.backoffs += 1
            self.total_backoffs += 1
            err = float(self.skill.error(obs))
            if err < self._err_at_backoff * (1.0 - self.progress):
                self.futile = 0  # nearer the goal than at the last back-off
            else:
                self.futile += 1
            self._err_at_backoff = min(self._err_at_backoff, err)
            self._side = -self._side
            forward = getattr(self, "peel", False) and (self.total_backoffs - 1) // 2 % 2 == 1
            self._dir = 1.0 if forward else -1.0
            self._back = max(1, int(round(self.back_time / CONTROL_DT)))
        if self._back > 0:
            self._back -= 1
            if self._back == 0:  # a fresh stall window for the skill
                self._poses.clear()
                self._cmds.clear()
            return np.array([getattr(self, "_dir", -1.0) * self.back_speed,
                             self._side * self.back_turn, self._last[2], self._last[3]])
        cmd = np.asarray(self.skill.act(obs, actuators), dtype=float)
        self._last = cmd
        self._cmds.append((float(cmd[0]), float(cmd[1])))
        return cmd

    def done(self, obs: Observation) -> bool:
        """The wrapped skill's ``done``, or ``max_backoffs`` futile back-offs in a row.

        Never while backing off.
        """
        if self._back > 0:
            return False
        if self.max_backoffs and self.futile >= self.max_backoffs:
            return True
        return bool(self.skill.done(obs))


# ------------------------------------------------------------------ rest first
REST_MAX: float = 3.0
"""Longest rest between tries (s)."""
REST_PADDLE: float = 0.95
"""Measured paddle opening at which the gripper counts as at rest."""
REST_LIFT: float = 0.02
"""Measured lift height (m) below which the gripper counts as at rest."""
HELD_H_B: float = 0.02
"""``h_b`` (m) above which a ball counts as held up (no rest then: it would drop it)."""


def gripper_at_rest(actuators: np.ndarray) -> bool:
    """Whether the measured paddles are open and the lift is down (the rest posture)."""
    return bool(actuators[2] >= REST_PADDLE and actuators[3] <= REST_LIFT)


class FromRest:
    """A learned gap skill that starts with the gripper at rest, as its tries did.

    The explorers rest between tries (``sporadic.imitation.guided``: standing, paddles open, lift
    down, until the gripper is there), so every trace began with the gripper at rest; the
    imitator's other skills keep the gripper where they find it. When this skill starts
    with the gripper elsewhere (after a failed try of its own: paddles shut, lift raised)
    and no ball held up (``h_b`` at most :data:`HELD_H_B`), it first rests the same way
    (at most :data:`REST_MAX` s), then runs ``skill``. Measured: without it, a lift that
    failed once was retried from shut paddles and failed again until the test episode's
    end (the commonest failure of guided seeds 6 and 7). ``error``, ``name``, ``save`` and
    the rest are ``skill``'s; ``done`` is False while resting.

    Parameters
    ----------
    skill : LearnedSkill
    dt : float
        Control step (s), to bound the rest (default the world's).
    """

    def __init__(self, skill: Any, dt: float = CONTROL_DT) -> None:
        self.skill = skill
        self.name = skill.name
        self._max_steps = max(1, int(round(REST_MAX / dt)))
        self._resting, self._steps, self._first = False, 0, True

    def __getattr__(self, name: str) -> Any:
        if name == "skill":  # not set yet (while unpickling)
            raise AttributeError(name)
        return getattr(self.skill, name)

    def error(self, obs: Any) -> Any:
        """The skill's error."""
        return self.skill.error(obs)

    def start(self, obs: Any) -> None:
        """Start; whether to rest first is decided at the first :meth:`act`."""
        self._resting, self._steps, self._first = False, 0, True
        self.skill.start(obs)

    def act(self, obs: Any, actuators: np.ndarray) -> np.ndarray:
        """The rest posture's command while resting, then the skill's."""
        if self._first:
            self._first = False
            self._resting = not gripper_at_rest(actuators) and float(obs.h_b) <= HELD_H_B
        if self._resting:
            if gripper_at_rest(actuators) or self._steps >= self._max_steps:
                self._resting = False
                self.skill.start(obs)
            else:
                self._steps += 1
                return np.array([0.0, 0.0, 1.0, 0.0])
        return self.skill.act(obs, actuators)

    def done(self, obs: Any) -> bool:
        """False while resting, then the skill's stopping rule."""
        return False if self._resting else self.skill.done(obs)

    def __repr__(self) -> str:
        return f"FromRest({self.skill!r})"
