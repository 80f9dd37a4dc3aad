"""world layer: the MuJoCo arena, Pioneer-like robots, perception and drives."""

from sporadic.world._mjcf import (
    BALL_RADIUS,
    CAMERA_FOVX,
    CAMERA_HEIGHT,
    CAMERA_PITCH,
    CAMERA_POS,
    CAMERA_WIDTH,
    CHASSIS_FRONT,
    LIFT_TRAVEL,
)
from sporadic.world.arena import (
    CHARGER_CENTER,
    CHARGER_RADIUS,
    FIELD_SIZE,
    PLATFORM_CENTER,
    PLATFORM_HEIGHT,
    PLATFORM_SIZE,
    Arena,
)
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
    "BALL_RADIUS",
    "CAMERA_FOVX",
    "CAMERA_HEIGHT",
    "CAMERA_PITCH",
    "CAMERA_POS",
    "CAMERA_WIDTH",
    "CHARGER_CENTER",
    "CHARGER_RADIUS",
    "CHASSIS_FRONT",
    "CONTROL_DT",
    "FIELD_SIZE",
    "LIFT_TRAVEL",
    "PLATFORM_CENTER",
    "PLATFORM_HEIGHT",
    "PLATFORM_SIZE",
    "Arena",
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

# --- world I/O: vision, rendered camera, observer, recording, video, environments ---
from sporadic.world.camera_render import RenderedCamera  # noqa: E402
from sporadic.world.envs import (  # noqa: E402
    ENV_ID,
    BallToPlatformEnv,
    BallToPlatformParallelEnv,
    parallel_env,
    register_envs,
)
from sporadic.world.observer import (  # noqa: E402
    ObservedEpisode,
    Observer,
    ObserverConfig,
    observe_episode,
    target_visible,
)
from sporadic.world.recording import (  # noqa: E402
    FORMAT_VERSION,
    Episode,
    EpisodeFormatError,
    EpisodeRecorder,
)
from sporadic.world.video import (  # noqa: E402
    VideoRecorder,
    read_video_frames,
    render_episode_video,
)
from sporadic.world.vision import BlobDetection, detect_ball  # noqa: E402

register_envs()

__all__ += [
    "ENV_ID",
    "FORMAT_VERSION",
    "BallToPlatformEnv",
    "BallToPlatformParallelEnv",
    "BlobDetection",
    "Episode",
    "EpisodeFormatError",
    "EpisodeRecorder",
    "ObservedEpisode",
    "Observer",
    "ObserverConfig",
    "RenderedCamera",
    "VideoRecorder",
    "detect_ball",
    "observe_episode",
    "parallel_env",
    "read_video_frames",
    "register_envs",
    "render_episode_video",
    "target_visible",
]
