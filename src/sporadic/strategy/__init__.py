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
from sporadic.strategy._training import imitator_skills as imitator_skills  # noqa: E402
from sporadic.strategy._training import learned_charger as learned_charger  # noqa: E402
from sporadic.strategy.agent import CHOICE_KINDS as CHOICE_KINDS  # noqa: E402
from sporadic.strategy.agent import END_REASONS as END_REASONS  # noqa: E402
from sporadic.strategy.agent import REGION_FIELDS as REGION_FIELDS  # noqa: E402
from sporadic.strategy.agent import REGION_RANGES as REGION_RANGES  # noqa: E402
from sporadic.strategy.agent import Agent as Agent  # noqa: E402
from sporadic.strategy.agent import ExplorationRule as ExplorationRule  # noqa: E402
from sporadic.strategy.agent import RewardRule as RewardRule  # noqa: E402
from sporadic.strategy.agent import SkillRun as SkillRun  # noqa: E402
from sporadic.strategy.agent import ball_edge_gaps as ball_edge_gaps  # noqa: E402
from sporadic.strategy.agent import idle_commands as idle_commands  # noqa: E402
from sporadic.strategy.agent import region_vector as region_vector  # noqa: E402
from sporadic.strategy.credit import credit_rewards as credit_rewards  # noqa: E402
from sporadic.strategy.credit import integrate_skill as integrate_skill  # noqa: E402
from sporadic.strategy.episodes import DeliveryTrials as DeliveryTrials  # noqa: E402
from sporadic.strategy.episodes import EdgeTrials as EdgeTrials  # noqa: E402
from sporadic.strategy.episodes import Episode as Episode  # noqa: E402
from sporadic.strategy.episodes import LearningLog as LearningLog  # noqa: E402
from sporadic.strategy.episodes import LivingReport as LivingReport  # noqa: E402
from sporadic.strategy.episodes import delivery_trials as delivery_trials  # noqa: E402
from sporadic.strategy.episodes import edge_trials as edge_trials  # noqa: E402
from sporadic.strategy.episodes import live as live  # noqa: E402
from sporadic.strategy.episodes import live_together as live_together  # noqa: E402
from sporadic.strategy.episodes import practice as practice  # noqa: E402
from sporadic.strategy.episodes import run_episode as run_episode  # noqa: E402
from sporadic.strategy.episodes import step_agents as step_agents  # noqa: E402
from sporadic.strategy.episodes import train_agent as train_agent  # noqa: E402
from sporadic.strategy.rules import DELIVERY_TASK as DELIVERY_TASK  # noqa: E402
from sporadic.strategy.rules import EDGE_TASK as EDGE_TASK  # noqa: E402
from sporadic.strategy.rules import EVENTS as EVENTS  # noqa: E402
from sporadic.strategy.rules import Task as Task  # noqa: E402
from sporadic.strategy.runs import RunningSkill as RunningSkill  # noqa: E402

__all__ += [
    "CHOICE_KINDS",
    "DELIVERY_TASK",
    "EDGE_TASK",
    "END_REASONS",
    "EVENTS",
    "REGION_FIELDS",
    "REGION_RANGES",
    "Agent",
    "ApproachCharger",
    "ChargeOnArrival",
    "DeliveryTrials",
    "EdgeTrials",
    "Episode",
    "ExplorationRule",
    "LearningLog",
    "LivingReport",
    "RewardRule",
    "RunningSkill",
    "SkillRun",
    "Task",
    "ball_edge_gaps",
    "credit_rewards",
    "delivery_trials",
    "edge_trials",
    "idle_commands",
    "imitator_skills",
    "integrate_skill",
    "learned_charger",
    "live",
    "live_together",
    "practice",
    "region_vector",
    "run_episode",
    "step_agents",
    "train_agent",
]
