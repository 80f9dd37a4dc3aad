"""The skill protocol shared by every skill, handcrafted or learned (Sec. 3.2).

A skill minimises an error function e(o) over the robot's perception. It is started in
some situation, then asked for a command at every control step until it reports that it
is done: its goal is reached or its error stopped improving.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from sporadic.world import Observation


@runtime_checkable
class Skill(Protocol):
    """A behaviour that drives the robot to lower an error function.

    Attributes
    ----------
    name : str
        Unique name of the skill (e.g. ``"approach_ball"``).

    Methods
    -------
    error(obs) -> float
        The error function e(o) the skill minimises (>= 0; 0 at the goal).
    start(obs) -> None
        Called once when the skill is selected; resets its internal state.
    act(obs, actuators) -> ndarray of shape (4,)
        The command for this control step, in ``sporadic.world.ACTUATOR_NAMES`` order
        (v m/s, omega rad/s, paddle opening in [0, 1], lift height m), given the
        observation and the current measured actuator values I (shape (4,)).
    done(obs) -> bool
        Whether the goal is reached or the error stopped improving.
    """

    name: str

    def error(self, obs: Observation) -> float:
        """The error e(o) of this skill's goal in observation ``obs``."""
        ...

    def start(self, obs: Observation) -> None:
        """Prepare to run from observation ``obs``."""
        ...

    def act(self, obs: Observation, actuators: np.ndarray) -> np.ndarray:
        """Command of shape (4,) for the next control step."""
        ...

    def done(self, obs: Observation) -> bool:
        """Whether the skill has finished."""
        ...


@dataclass(frozen=True)
class Trials:
    """Repeated runs or episodes of a skill or an agent: which succeeded, how long each took.

    The outcomes of :func:`~sporadic.skills.reach_charger`,
    :func:`~sporadic.strategy.edge_trials` and :func:`~sporadic.strategy.delivery_trials`
    add what else they record.
    """

    success: np.ndarray
    """Whether each succeeded, bool (n,) (what success is: the subclass says)."""
    time: np.ndarray
    """Simulated seconds until it succeeded, or until it stopped, (n,)."""

    @property
    def rate(self) -> float:
        """Fraction of successes (0.0 without any)."""
        return float(self.success.mean()) if self.success.size else 0.0
