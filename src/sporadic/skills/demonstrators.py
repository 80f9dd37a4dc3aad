"""The rule-based demonstrators: chains of handcrafted skills with a label per step (Sec. 5).

* :class:`ScriptedDemonstrator` chains approach ball -> lift ball -> approach goal by simple
  rules and exposes the active skill per step (:attr:`ScriptedDemonstrator.current_skill`);
* :class:`PushDemonstrator` chains approach ball -> push ball (it never lifts);
* :class:`SkillsetDemonstrator` is made of the imitator's own skills (the control: nothing
  in it is new to the imitator);
* :class:`TwoGapDemonstrator` lifts, then turns away with the ball held up
  (:class:`~sporadic.skills.handcrafted.TurnHeld`), then approaches the goal: two things the
  imitator cannot do;
* :class:`WanderDemonstrator` only wanders (random drive commands, never a delivery);
* :func:`run_demonstration` runs one episode of a demonstrator.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Self

import numpy as np

from sporadic.skills.handcrafted import (
    IDLE,
    ApproachBall,
    ApproachGoal,
    LiftBall,
    PlatformApproach,
    PushBall,
    TurnHeld,
    _command,
)
from sporadic.skills.learned import LearnedSkill
from sporadic.world import (
    CHARGER_CENTER,
    PLATFORM_CENTER,
    PLATFORM_SIZE,
    Observation,
    World,
)

__all__ = [
    "EpisodeResult",
    "PushDemonstrator",
    "ScriptedDemonstrator",
    "SkillsetDemonstrator",
    "TwoGapDemonstrator",
    "WanderDemonstrator",
    "run_demonstration",
]


class MapDemonstrator:
    """Base of the demonstrators that chain handcrafted skills on a world's map.

    ``skills`` maps labels to the skills (:meth:`_make_skills`, each skill that knows the map
    built on it); an episode starts with approach ball.

    Parameters
    ----------
    platform_center, charger_center : (2,) sequence of float
        The map: landmarks for the pose, the platform to go round and to deliver onto.
    platform_size : float
        Side of the platform (m).
    **arena : float
        ``field_size``, ``platform_height`` (:class:`~sporadic.skills.handcrafted.MapSkill`).
    """

    skills: dict[str, Any]

    def __init__(
        self,
        platform_center: Sequence[float] = PLATFORM_CENTER,
        charger_center: Sequence[float] = CHARGER_CENTER,
        platform_size: float = PLATFORM_SIZE,
        **arena: float,
    ):
        where = (platform_center, charger_center, platform_size)
        self.skills = self._make_skills(lambda skill: skill(*where, **arena))
        self.reset(None)

    def _make_skills(self, on_map: Callable[[type], Any]) -> dict[str, Any]:
        raise NotImplementedError

    @classmethod
    def from_world(cls, world: World, **kwargs: Any) -> Self:
        """A demonstrator with the map (platform, charger, field) of ``world``'s arena."""
        a = world.config.arena
        return cls(a.platform_center, a.charger_center, a.platform_size,
                   field_size=a.field_size, platform_height=a.platform_height, **kwargs)

    def reset(self, obs: Observation | None) -> None:
        """Start a new episode with approach ball."""
        self.finished = False
        self.current_skill = "approach_ball"
        self.skills["approach_ball"].start(obs)


class ScriptedDemonstrator(MapDemonstrator):
    """The demonstrator: approach ball -> lift ball -> approach goal, by simple rules.

    Rules: start with approach ball. When it succeeds, lift; when lifting fails, approach
    the ball again. When the ball is up, approach the goal. When the goal skill released
    the ball and backed off, the task is done: :attr:`current_skill` becomes
    :data:`IDLE` and the robot stands still. If the ball is lost on the way, approach it
    again. The parameters are the map's (:class:`MapDemonstrator`).

    Attributes
    ----------
    current_skill : str
        Ground-truth label of the skill that produced the last command (one of
        :attr:`labels`).
    finished : bool
        Whether the task is done.

    Examples
    --------
    >>> from sporadic.world import World
    >>> w = World()
    >>> w.reset(robot_poses=[[0.0, 0.0, 0.0]], ball_positions=[[1.0, 0.0]])
    >>> demo = ScriptedDemonstrator()
    >>> demo.reset(w.perceive(0))
    >>> _ = w.step(demo.act(w.perceive(0), w.actuator_values(0))[None])
    >>> demo.current_skill
    'approach_ball'
    """

    labels = ("approach_ball", "lift_ball", "approach_goal", IDLE)
    """Skill labels, in task order."""

    def _make_skills(self, on_map: Callable[[type], Any]) -> dict[str, Any]:
        return {"approach_ball": on_map(ApproachBall), "lift_ball": LiftBall(),
                "approach_goal": on_map(ApproachGoal)}

    def _switch(self, name: str, obs: Observation) -> None:
        self.current_skill = name
        if name != IDLE:
            self.skills[name].start(obs)
        else:
            self.finished = True

    def _transition(self, obs: Observation) -> None:
        name = self.current_skill
        skill = self.skills[name]
        if not skill.done(obs):
            return
        if name == "approach_ball":
            self._switch("lift_ball" if skill.succeeded else "approach_ball", obs)
        elif name == "lift_ball":
            self._switch("approach_goal" if skill.succeeded else "approach_ball", obs)
        elif name == "approach_goal":
            self._switch(IDLE if skill.succeeded else "approach_ball", obs)

    def act(self, obs: Observation, actuators: np.ndarray) -> np.ndarray:
        """Command (4,) for this step; updates :attr:`current_skill` first."""
        if self.current_skill != IDLE:
            self._transition(obs)
        if self.current_skill == IDLE:
            return _command(0.0, 0.0, 1.0, 0.0)
        return self.skills[self.current_skill].act(obs, np.asarray(actuators, dtype=float))


class PushDemonstrator(MapDemonstrator):
    """Control variant: approach the ball, then push it towards the platform; never lift.

    Rules: approach ball until the ball sits between the open paddles, then push ball
    towards the platform (it gets behind the ball again by itself when the ball drifts);
    when at the platform, back off for 2 s and approach again (the ball stays on the
    floor). :attr:`current_skill` is
    one of :attr:`labels`.
    """

    labels = ("approach_ball", "push_ball", "back_off")
    """Skill labels."""

    def _make_skills(self, on_map: Callable[[type], Any]) -> dict[str, Any]:
        return {"approach_ball": on_map(ApproachBall), "push_ball": on_map(PushBall)}

    def reset(self, obs: Observation | None) -> None:
        """Start a new episode with approach ball."""
        super().reset(obs)
        self._back = 0

    def act(self, obs: Observation, actuators: np.ndarray) -> np.ndarray:
        """Command (4,) for this step; updates :attr:`current_skill` first."""
        a = np.asarray(actuators, dtype=float)
        name = self.current_skill
        if name == "approach_ball" and self.skills[name].done(obs):
            nxt = "push_ball" if self.skills[name].succeeded else "approach_ball"
            self.current_skill = nxt
            self.skills[nxt].start(obs)
        elif name == "push_ball" and self.skills[name].done(obs):
            self.current_skill, self._back = "back_off", 0
        elif name == "back_off" and self._back >= 20:
            self.current_skill = "approach_ball"
            self.skills["approach_ball"].start(obs)
        if self.current_skill == "back_off":
            self._back += 1
            return _command(-0.3, 0.0, 1.0, 0.0)
        return self.skills[self.current_skill].act(obs, a)


class WanderDemonstrator:
    """A demonstrator that only wanders: random drive commands, no task, never a delivery.

    Translation uniform in [-0.3, 0.6] m/s and rotation in [-1.5, 1.5] rad/s, each pair
    held for 0.5-3 s; paddles open, lift down. Label ``"wander"``.
    """

    labels = ("wander",)

    def __init__(self, rng: np.random.Generator, dt: float = 0.1):
        self.rng, self.dt = rng, dt
        self.reset(None)

    def reset(self, obs) -> None:
        """Start a new random command."""
        self.current_skill, self._left, self._cmd = "wander", 0.0, np.zeros(4)

    def act(self, obs, actuators):
        """Command (4,) for this step."""
        if self._left <= 0.0:
            self._cmd = np.array([self.rng.uniform(-0.3, 0.6), self.rng.uniform(-1.5, 1.5),
                                  1.0, 0.0])
            self._left = self.rng.uniform(0.5, 3.0)
        self._left -= self.dt
        return self._cmd.copy()


@dataclass(frozen=True)
class EpisodeResult:
    """Outcome of :func:`run_demonstration`.

    Attributes
    ----------
    success : bool
        A ball rested on the platform (on top, not gripped) for ``rest_time`` s in a row.
    time : float
        Simulated seconds until success, or the episode length.
    labels : tuple of str
        Demonstrator's :attr:`current_skill` per control step.
    tipped : bool
        Whether the robot tipped over (the episode then stops).
    diverged : bool
        Whether MuJoCo raised a warning (:class:`~sporadic.world.SimulationDiverged`).
    """

    success: bool
    time: float
    labels: tuple[str, ...]
    tipped: bool
    diverged: bool


def run_demonstration(
    world,
    demonstrator,
    *,
    robot: int = 0,
    max_time: float = 90.0,
    rest_time: float = 2.0,
    others=None,
) -> EpisodeResult:
    """Run ``demonstrator`` on robot ``robot`` of ``world`` from its current state.

    Parameters
    ----------
    world : sporadic.world.World
        The world, already reset.
    demonstrator : ScriptedDemonstrator or PushDemonstrator
        Controller of robot ``robot``.
    robot : int
        Index of the demonstrating robot.
    max_time, rest_time : float
        Episode length and how long a ball must rest on the platform (s).
    others : callable or None
        ``others(world) -> ndarray (n_robots, 4)`` commands for the other robots; default
        zeros with open paddles.

    Returns
    -------
    EpisodeResult
    """
    from sporadic.world import SimulationDiverged

    obs = world.perceive(robot)
    demonstrator.reset(obs)
    labels: list[str] = []
    rest_steps = int(round(rest_time / world.config.control_dt))
    rested = 0
    n_steps = int(round(max_time / world.config.control_dt))
    for _ in range(n_steps):
        cmd = np.zeros((world.n_robots, 4)) if others is None else np.array(others(world))
        if others is None:
            cmd[:, 2] = 1.0
        cmd[robot] = demonstrator.act(obs, world.actuator_values(robot))
        labels.append(demonstrator.current_skill)
        try:
            report = world.step(cmd)
        except SimulationDiverged:
            return EpisodeResult(False, world.time, tuple(labels), False, True)
        if report.tipped[robot]:
            return EpisodeResult(False, world.time, tuple(labels), True, False)
        if any(world.ball_resting_on_platform(j) for j in range(world.n_balls)):
            rested += 1
            if rested >= rest_steps:
                return EpisodeResult(True, world.time, tuple(labels), False, False)
        else:
            rested = 0
        obs = world.perceive(robot)
    return EpisodeResult(False, world.time, tuple(labels), False, False)




class SkillsetDemonstrator(MapDemonstrator):
    """Control demonstrator made of the imitator's own skills.

    Approach ball -- the imitator's own learned skill when given (``approach_ball``, the
    control of the issue: the demonstrator uses only skills the imitator has), else the
    handcrafted :class:`~sporadic.skills.ApproachBall` -- then approach goal without
    lifting (:class:`PlatformApproach`, the imitator's own), which pushes the ball between
    its open paddles towards the platform and stops at the platform's edge (the end of the
    imitator's own task). If approach ball did not reach its goal, or approach goal fails, it
    approaches the ball again. Labels ``approach_ball`` and ``approach_goal``;
    :attr:`finished` once at the platform's edge.
    """

    labels = ("approach_ball", "approach_goal")

    def __init__(self, *args: Any, approach_ball: Any = None, **kwargs: Any) -> None:
        self._own_approach_ball = approach_ball
        super().__init__(*args, **kwargs)

    def _make_skills(self, on_map: Callable[[type], Any]) -> dict[str, Any]:
        own = self._own_approach_ball
        return {"approach_ball": on_map(ApproachBall) if own is None else own,
                "approach_goal": on_map(PlatformApproach)}

    def reset(self, obs) -> None:
        """Start with approach ball."""
        self.finished = False
        self.current_skill = "approach_ball"
        if obs is not None or not isinstance(self.skills["approach_ball"], LearnedSkill):
            self.skills["approach_ball"].start(obs)

    @staticmethod
    def _succeeded(skill, obs) -> bool:
        if hasattr(skill, "succeeded"):
            return bool(skill.succeeded)
        goal = getattr(skill, "goal_error", None)  # a learned skill: did it reach its goal?
        return goal is not None and skill.error(obs) <= goal

    def act(self, obs, actuators):
        """Command (4,) for this step; updates :attr:`current_skill` first."""
        name = self.current_skill
        skill = self.skills[name]
        if not self.finished and skill.done(obs):
            ok = self._succeeded(skill, obs)
            if name == "approach_ball":
                self.current_skill = "approach_goal" if ok else "approach_ball"
            else:
                self.finished = ok
                self.current_skill = "approach_goal" if ok else "approach_ball"
            self.skills[self.current_skill].start(obs)
        if self.finished:
            return np.array([0.0, 0.0, 1.0, 0.0])
        cmd = self.skills[self.current_skill].act(obs, np.asarray(actuators, dtype=float))
        return np.asarray(cmd, dtype=float)


class TwoGapDemonstrator(ScriptedDemonstrator):
    """Approach ball -> lift ball -> turn held -> approach goal: two things the imitator cannot.

    :class:`~sporadic.skills.ScriptedDemonstrator` with :class:`TurnHeld` between the lift
    and the approach goal (a manoeuvre the imitator never uses: it turns *away* from the
    platform with the ball up, which none of its skills' errors explains). Built from the
    handcrafted skills; :attr:`current_skill` labels every step.
    """

    labels = ("approach_ball", "lift_ball", "turn_held", "approach_goal", IDLE)
    """Skill labels, in task order."""

    def __init__(self, *args: Any, angle: float = 1.5, rate: float = 1.0, speed: float = 0.0,
                 **kwargs: Any) -> None:
        self._turn = TurnHeld(angle=angle, rate=rate, speed=speed)
        super().__init__(*args, **kwargs)
        self.skills["turn_held"] = self._turn

    def _transition(self, obs: Observation) -> None:
        name = self.current_skill
        if name not in ("lift_ball", "turn_held"):
            super()._transition(obs)
            return
        skill = self.skills[name]
        if not skill.done(obs):
            return
        if name == "lift_ball":
            self._switch("turn_held" if skill.succeeded else "approach_ball", obs)
        else:
            self._switch("approach_goal", obs)
