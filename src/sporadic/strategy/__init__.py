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

# the agent living in the world (issue 4)
from sporadic.skills.charger import ApproachCharger as ApproachCharger  # noqa: E402
from sporadic.skills.charger import ChargeOnArrival as ChargeOnArrival  # noqa: E402
from sporadic.strategy import episodes as _episodes  # noqa: E402
from sporadic.strategy import rules as _rules  # noqa: E402
from sporadic.strategy._training import imitator_skills as imitator_skills  # noqa: E402
from sporadic.strategy._training import learned_charger as learned_charger  # noqa: E402
from sporadic.strategy.agent import Agent as Agent  # noqa: E402
from sporadic.strategy.agent import SkillRun as SkillRun  # noqa: E402
from sporadic.strategy.agent import idle_commands as idle_commands  # noqa: E402
from sporadic.strategy.credit import credit_rewards as credit_rewards  # noqa: E402
from sporadic.strategy.credit import forget_task_rewards as forget_task_rewards  # noqa: E402
from sporadic.strategy.credit import integrate_skill as integrate_skill  # noqa: E402
from sporadic.strategy.credit import to_delivery_task as to_delivery_task  # noqa: E402
from sporadic.strategy.episodes import *  # noqa: E402, F403 (episodes of an agent)
from sporadic.strategy.rules import *  # noqa: E402, F403 (the rules under their own names)
from sporadic.strategy.runs import RunningSkill as RunningSkill  # noqa: E402

__all__ += [
    *_rules.__all__,
    *_episodes.__all__,
    "Agent",
    "ApproachCharger",
    "ChargeOnArrival",
    "RunningSkill",
    "SkillRun",
    "credit_rewards",
    "forget_task_rewards",
    "idle_commands",
    "imitator_skills",
    "integrate_skill",
    "to_delivery_task",
    "learned_charger",
]
