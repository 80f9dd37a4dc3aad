"""society layer: many robots living in one arena (DESIGN.md Sec. 6a).

Who sees whom (:func:`sight_matrix`) and what each keeps of it (:class:`SightBuffers`),
online recognition of seen windows (:func:`recognize_window`) and hints of one gap
combined (:class:`HintPool`), the robots (:class:`Teacher`, :class:`Learner`), the life
loop with its provenance and checkpoints (:class:`Society`), and the standalone test of
the diffusion curve (:func:`standalone_test`).
"""

from sporadic.society.arena import (
    ArenaConfig,
    BallReturn,
    StuckRescue,
    free_floor_spot,
    park_robot,
    right_robot,
)
from sporadic.society.life import (
    Acquisition,
    LifeConfig,
    Society,
    dump_checkpoint,
    load_checkpoint,
)
from sporadic.society.recognition import (
    HintPool,
    RecognitionSettings,
    Sighting,
    gap_kind,
    reachable_start,
    recognize_window,
)
from sporadic.society.robots import (
    LIFE_TASK,
    REPERTOIRE,
    FreeFaceGoal,
    Learner,
    LearnerSettings,
    Teacher,
    life_rewards,
)
from sporadic.society.sight import SightBuffers, SightConfig, SightWindow, sight_matrix

__all__ = [
    "LIFE_TASK",
    "life_rewards",
    "REPERTOIRE",
    "Acquisition",
    "ArenaConfig",
    "BallReturn",
    "FreeFaceGoal",
    "HintPool",
    "Learner",
    "LearnerSettings",
    "LifeConfig",
    "RecognitionSettings",
    "SightBuffers",
    "SightConfig",
    "SightWindow",
    "Sighting",
    "Society",
    "StuckRescue",
    "Teacher",
    "free_floor_spot",
    "gap_kind",
    "dump_checkpoint",
    "load_checkpoint",
    "park_robot",
    "reachable_start",
    "recognize_window",
    "right_robot",
    "sight_matrix",
]
