import math

import numpy as np
import pytest

from sporadic.world import DRIVE_NAMES, EnergyDrive, TaskDrive, WellBeing, World
from sporadic.world.drives import (
    BATTERY_CHARGE_RATE,
    BATTERY_DRIVE_DRAIN,
    BATTERY_IDLE_DRAIN,
    DELIVERY_GAIN,
    TASK_DECAY_TIME,
)


def test_task_satisfaction_rises_on_delivery_and_decays_exponentially():
    d = TaskDrive()
    assert d.satisfaction == 0.0 and d.motivation == 1.0
    d.update(0.1, deliveries=1)
    assert d.satisfaction == pytest.approx(DELIVERY_GAIN)
    d.update(100.0)
    assert d.satisfaction == pytest.approx(DELIVERY_GAIN * math.exp(-100.0 / TASK_DECAY_TIME))
    d.update(0.1, deliveries=5)
    assert d.satisfaction == 1.0 and d.delivered == 6
    d.reset()
    assert d.satisfaction == 0.0 and d.delivered == 0


def test_energy_drive_closed_form_drain_and_charge():
    e = EnergyDrive(initial=0.8)
    e.update(10.0, wheel_speed=0.5, gripper_travel=0.0, on_charger=False)
    assert e.battery == pytest.approx(0.8 - 10 * (BATTERY_IDLE_DRAIN + 0.5 * BATTERY_DRIVE_DRAIN))
    b = e.battery
    e.update(2.0, wheel_speed=0.0, gripper_travel=0.0, on_charger=True)
    assert e.battery == pytest.approx(b + 2 * (BATTERY_CHARGE_RATE - BATTERY_IDLE_DRAIN))
    e.update(1e6, wheel_speed=0.0, gripper_travel=0.0, on_charger=True)
    assert e.battery == 1.0
    e.update(1e6, wheel_speed=1.0, gripper_travel=1.0, on_charger=False)
    assert e.battery == 0.0 and e.empty and e.motivation == 1.0


def test_drive_arguments_are_checked():
    with pytest.raises(ValueError, match="initial"):
        TaskDrive(initial=1.5)
    with pytest.raises(ValueError, match="decay_time"):
        TaskDrive(decay_time=0.0)
    with pytest.raises(ValueError, match="initial battery"):
        EnergyDrive(initial=-0.1)


def test_wellbeing_is_mean_satisfaction_with_per_drive_vector():
    w = WellBeing.from_drives(TaskDrive(initial=0.4), EnergyDrive(initial=0.8))
    assert w.value == pytest.approx(0.6)
    assert w.satisfaction.tolist() == pytest.approx([0.4, 0.8])
    assert w.motivation.tolist() == pytest.approx([0.6, 0.2])
    assert w.names == DRIVE_NAMES == ("task", "energy")


def test_world_integrates_drives_into_perception_and_wellbeing():
    world = World()
    world.reset(robot_poses=[[0.0, 0.0, 0.0]], ball_positions=[[-3.0, 3.0]])
    w0 = world.wellbeing(0)
    assert w0.value == pytest.approx(0.5)  # nothing delivered, full battery
    c = np.array([[0.5, 0.0, 1.0, 0.0]])
    for _ in range(30):
        world.step(c)
    o = world.perceive(0)
    assert o.battery < 1.0
    assert world.wellbeing(0).satisfaction[1] == o.battery
    assert 0.0 <= world.wellbeing(0).value <= 1.0
