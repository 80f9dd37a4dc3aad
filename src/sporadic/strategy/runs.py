"""Skill runs: the record of a finished run, and the state of a run in progress.

A :class:`RunningSkill` is created by :meth:`sporadic.strategy.Agent.start_skill` (or by
:meth:`~sporadic.strategy.Agent.act` when no run is going), advanced by one
:meth:`~sporadic.strategy.Agent.act` and one :meth:`~sporadic.strategy.Agent.observe_step`
per control step, and ends with a reason from
:data:`~sporadic.strategy.rules.END_REASONS`; the agent then learns from it and keeps the
finished run as a :class:`SkillRun`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sporadic.strategy.rules import Task
from sporadic.world import DRIVE_NAMES, Observation

__all__ = ["RunningSkill", "SkillRun"]


@dataclass(frozen=True)
class SkillRun:
    """One run of one skill, as the agent lived it.

    Attributes
    ----------
    skill : int
        Skill id (index into :attr:`Agent.skill_names`).
    chosen : str
        How it was chosen, one of :data:`CHOICE_KINDS`.
    obs_from, obs_to : Observation
        Perception at the start and at the end.
    vec_from, vec_to : ndarray of shape (d,)
        Their region vectors.
    region_from, region_to : int
        Regions at the time of the run (``region_to`` after the regions were extended).
    rewards : ndarray of shape (n_drives,)
        Reward per drive summed over the run.
    duration : float
        Simulated seconds (> 0).
    n_steps : int
        Control steps.
    end : str
        One of :data:`END_REASONS`.
    t_start : float
        The agent's age (simulated s of living) when the run started.
    continued : bool
        An event ended the run but :attr:`Agent.on_event` re-set the world to go on (e.g.
        a new ball); ``obs_to``/``vec_to``/``region_to`` are then taken after that.
    """

    skill: int
    chosen: str
    obs_from: Observation
    obs_to: Observation
    vec_from: np.ndarray
    vec_to: np.ndarray
    region_from: int
    region_to: int
    rewards: np.ndarray
    duration: float
    n_steps: int
    end: str
    t_start: float
    continued: bool = False

    @property
    def ends_episode(self) -> bool:
        """Whether an event (edge, delivery, tipping, empty battery) ended the episode."""
        return self.end not in ("done", "timeout") and not self.continued



class RunningSkill:
    """A skill run in progress: the state machine that :meth:`Agent.act` advances.

    Started by :meth:`Agent.start_skill` (or by :meth:`Agent.act` when no run is going);
    each control step is one :meth:`Agent.act` (the command, from :attr:`obs`) followed by
    one :meth:`Agent.observe_step` (the world's report: rewards, the step's record, the
    events); it ends with a :attr:`reason` from :data:`END_REASONS`, after which the agent
    has logged the experience, updated its model, replanned and put the finished
    :class:`SkillRun` in :attr:`record`.

    Attributes
    ----------
    skill : int
        The running skill's id.
    chosen : str
        How it was chosen (:data:`CHOICE_KINDS`).
    learn : bool
        Whether the run will be learned from.
    task : Task
        The events that end it.
    obs : Observation
        The latest perception (the next command is computed from it).
    n_steps : int
        Control steps so far.
    max_steps : int
        Steps after which it times out.
    rewards : ndarray of shape (n_drives,)
        Reward per drive so far.
    reason : str or None
        Why it ended; None while it runs.
    record : SkillRun or None
        The finished run; None while it runs.
    """

    def __init__(self, skill: int, chosen: str, learn: bool, task: Task, obs: Observation,
                 vec: np.ndarray, region: int, errors: np.ndarray, max_steps: int,
                 first_record: int) -> None:
        self.skill, self.chosen, self.learn, self.task = skill, chosen, learn, task
        self.obs = self.obs_from = obs
        self.vec_from, self.region_from = vec, region
        self.errors = errors
        self.max_steps = max_steps
        self.first_record = first_record
        self.n_steps = 0
        self.rewards = np.zeros(len(DRIVE_NAMES))
        self.reason: str | None = None
        self.record: SkillRun | None = None
        self.battery_before: float | None = None  # set by act: the world must step next

    @property
    def done(self) -> bool:
        """Whether the run has ended."""
        return self.reason is not None

    @property
    def awaiting_step(self) -> bool:
        """Whether :meth:`Agent.act` gave a command whose step was not observed yet."""
        return self.battery_before is not None

    def __repr__(self) -> str:
        state = f"ended: {self.reason}" if self.done else "running"
        return f"RunningSkill(skill={self.skill}, steps={self.n_steps}, {state})"
