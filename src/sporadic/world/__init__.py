"""world layer: the MuJoCo arena, Pioneer-like robots, perception and drives."""

from sporadic.world.drives import DRIVE_NAMES, EnergyDrive, TaskDrive, WellBeing
from sporadic.world.perception import (
    OBS_FIELDS,
    Observation,
    PinholeCamera,
    grip_image_target,
    observation_from_poses,
    robot_camera_pose,
)
from sporadic.world.world import (
    ACTUATOR_HIGH,
    ACTUATOR_LOW,
    ACTUATOR_NAMES,
    CONTROL_DT,
    SimulationDiverged,
    StepReport,
    World,
    WorldConfig,
)

__all__ = [
    "ACTUATOR_HIGH",
    "ACTUATOR_LOW",
    "ACTUATOR_NAMES",
    "CONTROL_DT",
    "DRIVE_NAMES",
    "EnergyDrive",
    "OBS_FIELDS",
    "Observation",
    "PinholeCamera",
    "SimulationDiverged",
    "StepReport",
    "TaskDrive",
    "WellBeing",
    "World",
    "WorldConfig",
    "grip_image_target",
    "observation_from_poses",
    "robot_camera_pose",
]
