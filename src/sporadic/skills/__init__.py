"""skills layer."""
# skill learning (traces, pipeline, learned skills, votes); "X as X" marks a re-export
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
from sporadic.skills.votes import step_votes as step_votes
