"""The skill protocol shared by every skill, handcrafted or learned (Sec. 3.2).

A skill minimises an error function e(o) over the robot's perception. It is started in
some situation, then asked for a command at every control step until it reports that it
is done: its goal is reached or its error stopped improving.
"""

from __future__ import annotations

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
