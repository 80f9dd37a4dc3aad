"""Strategy layer (Sec. 3.1): state abstraction, SMDP model, value iteration, drives."""

from sporadic.strategy.abstraction import (
    EVENT_KINDS,
    AbstractionEvent,
    NearestNeighbourAbstraction,
)
from sporadic.strategy.adapt import SPLIT_CRITERIA, MergeGroup, SplitMergeRules, SplitProposal
from sporadic.strategy.smdp import SOURCES, ExperienceLog, SMDPModel
from sporadic.strategy.strategies import (
    CHOICE_RULES,
    FORMAT_NAME,
    FORMAT_VERSION,
    DriveStrategies,
    StrategyLayer,
    load_strategy,
    save_strategy,
)
from sporadic.strategy.value_iteration import (
    STOPPING_RULES,
    VIResult,
    stack_transitions,
    value_iteration,
)

__all__ = [
    "CHOICE_RULES",
    "EVENT_KINDS",
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "SOURCES",
    "SPLIT_CRITERIA",
    "STOPPING_RULES",
    "AbstractionEvent",
    "DriveStrategies",
    "ExperienceLog",
    "MergeGroup",
    "NearestNeighbourAbstraction",
    "SMDPModel",
    "SplitMergeRules",
    "SplitProposal",
    "StrategyLayer",
    "VIResult",
    "load_strategy",
    "save_strategy",
    "stack_transitions",
    "value_iteration",
]
