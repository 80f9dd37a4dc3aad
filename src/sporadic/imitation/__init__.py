"""imitation layer: Viterbi, RECOGNIZE (Alg. 1) and its baselines.

Public API::

    viterbi(log_startprob, log_transmat, log_emission) -> (path, logprob)
    RecognitionModel(...)                  # the validated input arrays
    recognize(model, decoding="viterbi")   # -> Recognition (Gamma, Psi, labels, regions)
    worth_imitating(wellbeing)             # Alg. 1's input condition e_1 < e_T
    rise_test(wellbeing, seen, noise_std)  # ... as a one-sided test against the noise
    rts_smooth(times, values, seen, ...)   # the track smoother that knows the sensor
    explained_segments(step_votes, theta)  # where the missing links are
    homogeneous_subgaps(deltas, epsilon, min_len)   # Sec. 6: a gap needing several skills
    recognize_argmax(model), recognize_greedy(model, greedy)   # evaluation baselines
"""

from sporadic.imitation.baselines import recognize_argmax, recognize_greedy
from sporadic.imitation.model import RecognitionModel
from sporadic.imitation.recognize import (
    DECODER_ALGORITHMS,
    KERNELS,
    VOTE_FLOOR,
    MissingLink,
    Recognition,
    Transition,
    recognize,
    resolve_kernel,
    worth_imitating,
)
from sporadic.imitation.segments import (
    MIN_EXPLAINED,
    MIN_GAP,
    SubGap,
    explained_segments,
    homogeneous_subgaps,
)
from sporadic.imitation.viterbi import viterbi

__all__ = [
    "DECODER_ALGORITHMS",
    "KERNELS",
    "MIN_EXPLAINED",
    "MIN_GAP",
    "VOTE_FLOOR",
    "MissingLink",
    "Recognition",
    "RecognitionModel",
    "SubGap",
    "Transition",
    "explained_segments",
    "homogeneous_subgaps",
    "recognize",
    "recognize_argmax",
    "recognize_greedy",
    "resolve_kernel",
    "viterbi",
    "worth_imitating",
]

# --- perspective transform (Alg. 1 line 1) and the RECOGNIZE input from the imitator ---
from sporadic.imitation.build import (  # noqa: E402
    ImitatorKnowledge,
    SkillVotes,
    build_recognition_model,
    change_noise,
    marginal_log_emission,
    window_changes,
)
from sporadic.imitation.perspective import (  # noqa: E402
    SubjectiveEpisode,
    perspective_transform,
)
from sporadic.imitation.rise import RiseTest, rise_test  # noqa: E402
from sporadic.imitation.smoothing import MotionModel, TrackEstimate, rts_smooth  # noqa: E402

__all__ += [
    "MotionModel",
    "RiseTest",
    "TrackEstimate",
    "rise_test",
    "rts_smooth",
    "ImitatorKnowledge",
    "SkillVotes",
    "SubjectiveEpisode",
    "build_recognition_model",
    "change_noise",
    "marginal_log_emission",
    "perspective_transform",
    "window_changes",
]

# --- guided exploration (beyond the paper; imitation.guided): hints -> exploration -> skill ---
from sporadic.imitation.explorers import (  # noqa: E402
    ExplorationBatch,
    GapExplorationConfig,
    GapExplorer,
    GapSkillFit,
    UnguidedExplorer,
    learn_gap_skill,
    learn_unguided_skill,
    own_moved_dimensions,
    reach_start,
)
from sporadic.imitation.gaps import (  # noqa: E402
    ExplorationGoal,
    GapHint,
    StartCondition,
    exploration_goal,
    gap_hints,
    moved_dimensions,
    noise_scale,
    start_condition,
    subgap_links,
)

__all__ += [
    "ExplorationBatch",
    "ExplorationGoal",
    "GapExplorationConfig",
    "GapExplorer",
    "GapHint",
    "GapSkillFit",
    "StartCondition",
    "UnguidedExplorer",
    "exploration_goal",
    "gap_hints",
    "learn_gap_skill",
    "learn_unguided_skill",
    "moved_dimensions",
    "noise_scale",
    "own_moved_dimensions",
    "reach_start",
    "start_condition",
    "subgap_links",
]
