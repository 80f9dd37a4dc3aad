"""Drives and well-being (Sec. 3.1 of the paper).

Each robot has designer-given drives, each with a *satisfaction* in [0, 1]. The
*motivation* of a drive is how unsatisfied it is, ``1 - satisfaction``. The robot's
*well-being* is its visible summary of its drives: observers see it (the ``e_t`` of the
paper's Alg. 1), while the per-drive vector stays available to the robot itself.

Two drives:

* :class:`TaskDrive` -- balls delivered onto the platform. Each delivery raises the
  satisfaction by :data:`DELIVERY_GAIN` (capped at 1); between deliveries it decays
  exponentially with time constant :data:`TASK_DECAY_TIME`, so a robot that has done its
  job stays content for minutes, not forever.
* :class:`EnergyDrive` -- a battery. Satisfaction equals the charge. It drains with an idle
  load plus terms for wheel speed and for gripper motion, and recharges on the charging spot.

The constants are chosen so that one 90 s delivery episode uses a tenth of the battery or
less, and a full recharge takes about a minute on the spot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

DELIVERY_GAIN = 0.8
"""Rise of the task satisfaction per delivered ball (capped at 1)."""
TASK_DECAY_TIME = 600.0
"""Time constant (s) of the exponential decay of the task satisfaction."""
TASK_INITIAL = 0.0
"""Task satisfaction at reset: nothing delivered yet."""

BATTERY_IDLE_DRAIN = 2.0e-4
"""Battery drain per second when standing (fraction of a full charge per s)."""
BATTERY_DRIVE_DRAIN = 6.0e-4
"""Extra drain per second per (m/s) of mean wheel surface speed."""
BATTERY_GRIPPER_DRAIN = 2.0e-3
"""Extra drain per metre of paddle or lift travel."""
BATTERY_CHARGE_RATE = 1.0 / 60.0
"""Charge per second on the charging spot (an empty battery fills in a minute)."""

DRIVE_NAMES = ("task", "energy")
"""Names of the drives, in the order of :attr:`WellBeing.satisfaction`."""


class TaskDrive:
    """Drive to deliver balls onto the platform.

    Parameters
    ----------
    gain : float
        Rise of satisfaction per delivery.
    decay_time : float
        Time constant (s) of the exponential decay between deliveries.
    initial : float
        Satisfaction at :meth:`reset`.

    Examples
    --------
    >>> d = TaskDrive()
    >>> d.update(0.1, deliveries=1)
    >>> round(d.satisfaction, 4), round(d.motivation, 4)
    (0.8, 0.2)
    >>> d.update(60.0)
    >>> round(d.satisfaction, 4)
    0.7239
    """

    name = "task"

    def __init__(
        self,
        gain: float = DELIVERY_GAIN,
        decay_time: float = TASK_DECAY_TIME,
        initial: float = TASK_INITIAL,
    ):
        if not 0.0 <= initial <= 1.0:
            raise ValueError(f"initial must be in [0, 1], got {initial}")
        if decay_time <= 0.0:
            raise ValueError(f"decay_time must be > 0 s, got {decay_time}")
        self.gain = gain
        self.decay_time = decay_time
        self.initial = initial
        self.satisfaction = initial
        self.delivered = 0

    def reset(self) -> None:
        """Back to the initial satisfaction, nothing delivered."""
        self.satisfaction = self.initial
        self.delivered = 0

    def update(self, dt: float, deliveries: int = 0) -> None:
        """Advance by ``dt`` seconds: decay, then add ``deliveries`` times the gain."""
        self.satisfaction *= math.exp(-dt / self.decay_time)
        if deliveries:
            self.delivered += deliveries
            self.satisfaction = min(1.0, self.satisfaction + self.gain * deliveries)

    @property
    def motivation(self) -> float:
        """How unsatisfied the drive is, ``1 - satisfaction``."""
        return 1.0 - self.satisfaction


class EnergyDrive:
    """Drive to keep the battery charged; satisfaction = battery level in [0, 1].

    The battery changes over ``dt`` by

    ``db = -dt (idle + k_v |s|) - k_g |dq_gripper| + dt * charge * on_charger``

    with ``s`` the mean wheel surface speed (m/s) and ``dq_gripper`` the paddle and lift
    travel (m) in the step, clipped to [0, 1].

    Parameters
    ----------
    initial : float
        Battery level at :meth:`reset`.
    idle, drive, gripper, charge : float
        The drain and charge constants (see the module constants).

    Examples
    --------
    >>> e = EnergyDrive(initial=0.5)
    >>> e.update(1.0, wheel_speed=0.0, gripper_travel=0.0, on_charger=True)
    >>> round(e.battery, 4)
    0.5165
    """

    name = "energy"

    def __init__(
        self,
        initial: float = 1.0,
        idle: float = BATTERY_IDLE_DRAIN,
        drive: float = BATTERY_DRIVE_DRAIN,
        gripper: float = BATTERY_GRIPPER_DRAIN,
        charge: float = BATTERY_CHARGE_RATE,
    ):
        if not 0.0 <= initial <= 1.0:
            raise ValueError(f"initial battery must be in [0, 1], got {initial}")
        self.initial = initial
        self.idle = idle
        self.drive = drive
        self.gripper = gripper
        self.charge = charge
        self.battery = initial

    def reset(self) -> None:
        """Back to the initial charge."""
        self.battery = self.initial

    def update(
        self, dt: float, *, wheel_speed: float, gripper_travel: float, on_charger: bool
    ) -> None:
        """Drain for ``dt`` seconds of use, charge if ``on_charger``."""
        db = -dt * (self.idle + self.drive * abs(wheel_speed)) - self.gripper * abs(gripper_travel)
        if on_charger:
            db += dt * self.charge
        self.battery = min(1.0, max(0.0, self.battery + db))

    @property
    def satisfaction(self) -> float:
        """The battery level."""
        return self.battery

    @property
    def motivation(self) -> float:
        """How unsatisfied the drive is, ``1 - battery``."""
        return 1.0 - self.battery

    @property
    def empty(self) -> bool:
        """True when the battery is flat (the wheels then get no power)."""
        return self.battery <= 0.0


@dataclass(frozen=True)
class WellBeing:
    """The visible summary of a robot's drives.

    Attributes
    ----------
    value : float
        Well-being in [0, 1]: the mean satisfaction of the drives. This is what an observer
        sees of another robot (the ``e_t`` of Alg. 1).
    satisfaction : ndarray of shape (n_drives,)
        Satisfaction per drive, in :data:`DRIVE_NAMES` order.
    names : tuple of str
        Drive names.
    """

    value: float
    satisfaction: np.ndarray
    names: tuple[str, ...] = DRIVE_NAMES

    @property
    def motivation(self) -> np.ndarray:
        """Motivation per drive, ``1 - satisfaction``, shape (n_drives,)."""
        return 1.0 - self.satisfaction

    @classmethod
    def from_drives(cls, task: TaskDrive, energy: EnergyDrive) -> WellBeing:
        """Summarise a task and an energy drive.

        Examples
        --------
        >>> w = WellBeing.from_drives(TaskDrive(initial=0.2), EnergyDrive(initial=1.0))
        >>> w.value, w.motivation.tolist()
        (0.6, [0.8, 0.0])
        """
        s = np.array([task.satisfaction, energy.satisfaction])
        return cls(value=float(s.mean()), satisfaction=s, names=DRIVE_NAMES)
