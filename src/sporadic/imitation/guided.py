r"""Guided exploration: learn the missing skill from the hints of RECOGNIZE (DESIGN.md Sec. 6).

The paper stops at the hints; this package closes the loop, in two modules:

* :mod:`sporadic.imitation.gaps` -- the gap analysis, pure functions over arrays: which
  perception dimensions a missing link changed (:func:`moved_dimensions`; those the
  imitator's own skills move are measured by running them, :func:`own_moved_dimensions`, in
  the explorers' module), the exploration
  goal (:func:`exploration_goal`), the start condition (:func:`start_condition`), the
  sub-gaps of a link that needs more than one new skill (:func:`subgap_links`), and the
  hints (:func:`gap_hints`);
* :mod:`sporadic.imitation.explorers` -- exploring from the start condition and learning
  the skill (:class:`GapExplorer`, :func:`learn_gap_skill`), and the unguided baseline
  (:class:`UnguidedExplorer`, :func:`learn_unguided_skill`).

What belongs to the strategy -- adding the learned skill to the agent's SMDP and crediting
:math:`\Gamma` (:func:`sporadic.strategy.integrate_skill`), and the episodes of the delivery
task (:func:`sporadic.strategy.delivery_trials`, :func:`sporadic.strategy.practice`) -- is in
:mod:`sporadic.strategy`. This module gathers the two imitation modules' names.
"""

from sporadic.imitation.explorers import (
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
from sporadic.imitation.gaps import (
    ANGLE_FIELDS,
    FIELD_RESOLUTION,
    GOAL_THRESHOLD,
    START_DIMS,
    START_TOLERANCE,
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
from sporadic.skills.wrappers import FromRest, gripper_at_rest

__all__ = [
    "ANGLE_FIELDS",
    "FIELD_RESOLUTION",
    "GOAL_THRESHOLD",
    "START_DIMS",
    "START_TOLERANCE",
    "ExplorationBatch",
    "ExplorationGoal",
    "FromRest",
    "GapExplorationConfig",
    "GapExplorer",
    "GapHint",
    "GapSkillFit",
    "StartCondition",
    "UnguidedExplorer",
    "exploration_goal",
    "gap_hints",
    "gripper_at_rest",
    "learn_gap_skill",
    "learn_unguided_skill",
    "moved_dimensions",
    "noise_scale",
    "own_moved_dimensions",
    "reach_start",
    "start_condition",
    "subgap_links",
]
