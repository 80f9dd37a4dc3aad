"""skills layer."""
# "X as X" marks a re-export: the skill protocol, error functions and handcrafted skills
# (world engineer), and skill learning -- traces, pipeline, learned skills, votes,
# exploration (skill-layer engineer); one sorted block so that ruff's isort passes
from sporadic.skills.base import Skill as Skill
from sporadic.skills.errors import ERROR_FUNCTIONS as ERROR_FUNCTIONS
from sporadic.skills.errors import approach_ball_error as approach_ball_error
from sporadic.skills.errors import approach_charger_error as approach_charger_error
from sporadic.skills.errors import approach_charger_way_error as approach_charger_way_error
from sporadic.skills.errors import approach_goal_error as approach_goal_error
from sporadic.skills.errors import lift_error as lift_error
from sporadic.skills.errors import way_to_charger as way_to_charger
from sporadic.skills.explore import ExplorationConfig as ExplorationConfig
from sporadic.skills.explore import execute as execute
from sporadic.skills.explore import explore as explore
from sporadic.skills.explore import learn_approach_ball as learn_approach_ball
from sporadic.skills.explore import learn_approach_charger as learn_approach_charger
from sporadic.skills.handcrafted import ApproachBall as ApproachBall
from sporadic.skills.handcrafted import ApproachGoal as ApproachGoal
from sporadic.skills.handcrafted import LiftBall as LiftBall
from sporadic.skills.handcrafted import PushBall as PushBall
from sporadic.skills.handcrafted import PushDemonstrator as PushDemonstrator
from sporadic.skills.handcrafted import ScriptedDemonstrator as ScriptedDemonstrator
from sporadic.skills.handcrafted import run_demonstration as run_demonstration
from sporadic.skills.learned import LearnedSkill as LearnedSkill
from sporadic.skills.pipeline import SituationPCA as SituationPCA
from sporadic.skills.pipeline import SkillLearner as SkillLearner
from sporadic.skills.pipeline import cluster_traces as cluster_traces
from sporadic.skills.pipeline import cut_traces as cut_traces
from sporadic.skills.pipeline import trace_features as trace_features
from sporadic.skills.traces import ACTION_KINDS as ACTION_KINDS
from sporadic.skills.traces import Trace as Trace
from sporadic.skills.traces import Traces as Traces
from sporadic.skills.traces import make_traces as make_traces
from sporadic.skills.votes import VOTE_METHODS as VOTE_METHODS
from sporadic.skills.votes import VoteModel as VoteModel
from sporadic.skills.votes import delta_errors as delta_errors
from sporadic.skills.votes import fit_skill_votes as fit_skill_votes
from sporadic.skills.votes import step_votes as step_votes
from sporadic.skills.wrappers import SearchFirst as SearchFirst
from sporadic.skills.wrappers import Unstick as Unstick
