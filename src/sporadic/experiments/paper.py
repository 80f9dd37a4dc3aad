r"""The paper's experiment (Sec. 5): an imitator recognises a demonstrator's lift as a missing link.

Stages
------
1. :func:`train_imitator` -- the imitator's own life. It learns *approach ball* from
   exploration traces by the skill pipeline (:func:`sporadic.skills.learn_approach_ball`),
   has a handcrafted *approach goal* (:class:`PlatformApproach`: the demonstrator's
   :class:`~sporadic.skills.ApproachGoal` without a held ball, so it ends at the platform's
   edge) and no lift. Its strategy comes from living in the world with those two skills
   (:class:`~sporadic.strategy.agent.Agent`: regions, SMDP, per-drive strategies). Its
   votes are calibrated on its own executions (the agent's per-step error records). The
   trained imitator is saved in a cache directory and reused by every demonstration seed.
2. :func:`observe_demonstration` -- a world with the demonstrator (robot 0) and the imitator
   (robot 1). The demonstrator starts facing a ball (1.5-4 m away, clear of the platform)
   and runs :class:`~sporadic.skills.ScriptedDemonstrator` (``"lift"``: approach ball ->
   lift ball -> approach goal), :class:`~sporadic.skills.PushDemonstrator` (``"push"``, a
   control with behaviour the imitator lacks: approach ball -> back off, drive round
   behind the ball, push it; never lifting) or :class:`SkillsetDemonstrator`
   (``"skillset"``, the issue's control: the imitator's own learned approach ball and its
   approach goal, never lifting). The
   imitator stands at a vantage point from which it sees the demonstrator, the ball and
   the platform, and turns on the spot to keep the demonstrator in view (towards where it
   last saw it; after 3 s out of sight it scans, turning the way the demonstrator was
   last going). It watches from the side of the demonstrator's way to the ball (seen
   head-on, the ball in its paddles hides its body from the observer's line of sight).
   It observes with noise (:class:`~sporadic.world.ObserverConfig` defaults)
   and gaps. It watches until the demonstrator's visible well-being rises (the delivery:
   Alg. 1's :math:`e_1 < e_T`) -- for the push control, until the demonstrator stops at the
   platform -- or ``max_steps``. The true labels are recorded for scoring only.
3. :func:`recognize_episode` -- perspective transform, the RECOGNIZE input from the
   imitator's knowledge (:mod:`sporadic.imitation.build`), and a decoder (``"viterbi"``,
   ``"online"``) or a baseline (``"argmax"``: per-step arg-max of the votes;
   ``"greedy"``: plain Viterbi on the greedy policy's transitions).
4. :func:`episode_metrics` -- scored against the truth: approach ball <-> B, lift <-> missing
   link, approach goal (push ball) <-> G.

Metrics
-------
:mod:`sporadic.experiments.scoring` (``agreement``, ``link_found``, ``link_iou``,
``extra_links``, ``false_link``).
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
import math
import os
import shutil
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from sporadic.experiments.imitator import IMITATOR_ERRORS as IMITATOR_ERRORS
from sporadic.experiments.imitator import TrainedImitator, imitator_errors
from sporadic.experiments.limits import (
    PROBABILITY,
    Limits,
    at_least,
    check_limits,
    greater_than,
    in_range,
    odd,
)
from sporadic.experiments.registry import register
from sporadic.experiments.rundir import (
    CORRUPT_ERRORS,
    RunDir,
    atomic_write_json,
    check_archives,
)
from sporadic.experiments.scoring import SKILL_CLASSES as SKILL_CLASSES
from sporadic.experiments.scoring import TRUE_CLASSES as TRUE_CLASSES
from sporadic.experiments.scoring import episode_metrics, predicted_classes, summarize_metrics
from sporadic.experiments.scoring import step_classes as step_classes
from sporadic.imitation import recognize, recognize_argmax, recognize_greedy
from sporadic.imitation.build import (
    ImitatorKnowledge,
    SkillVotes,
    build_recognition_model,
    change_noise,
    change_range,
    change_ranges,
    greedy_policy,
    value_noise,
)
from sporadic.imitation.perspective import (
    SubjectiveEpisode,
    perspective_transform,
)
from sporadic.imitation.recognize import Recognition, RecognitionModel
from sporadic.imitation.smoothing import MotionModel
from sporadic.rng import stream
from sporadic.skills.demonstrators import (
    PushDemonstrator,
    ScriptedDemonstrator,
    SkillsetDemonstrator,
    WanderDemonstrator,
)
from sporadic.skills.handcrafted import (
    IDLE,
    PlatformApproach,
)
from sporadic.world import (
    OBS_FIELDS,
    Arena,
    Episode,
    EpisodeRecorder,
    ObservedEpisode,
    Observer,
    ObserverConfig,
    World,
    WorldConfig,
)
from sporadic.world.observer import lose_bursts
from sporadic.world.perception import OBS_ALL_FIELDS, robot_camera_pose

__all__ = [
    "DECODERS",
    "METHODS",
    "Demonstration",
    "EpisodeRecognition",
    "PaperConfig",
    "TrainedImitator",
    "WanderDemonstrator",
    "episode_metrics",
    "lose_bursts",
    "observe_demonstration",
    "recognize_episode",
    "run_paper_demo",
    "summarize_metrics",
    "train_imitator",
]

DECODERS = ("viterbi", "online")
"""The two RECOGNIZE decoders."""
METHODS = ("viterbi", "online", "argmax", "greedy")
"""Decoders and baselines, in table order."""
VARIANTS = ("lift", "push", "skillset", "wander")
"""Demonstration variants: ``lift`` (:class:`~sporadic.skills.ScriptedDemonstrator`),
``push`` (:class:`~sporadic.skills.PushDemonstrator`: its push retreats and drives round
behind the ball before pushing, which the imitator cannot do) and ``skillset`` (the
issue's control: only the imitator's own skills, :class:`SkillsetDemonstrator` with its
learned approach ball); ``wander`` (:class:`~sporadic.skills.WanderDemonstrator`: random
drive commands, never a delivery; for the "worth imitating" test)."""
_EPISODE_KEYS = {"wander": 5, "lost_bursts": 11}
"""Keys of the sub-streams of a demonstration's stream (``rng.stream(seed, "paper.<variant>",
key)``): the wanderer's commands, the bursts of lost frames."""

# --------------------------------------------------------------------------- config


@dataclass(frozen=True)
class PaperConfig:
    """The paper's experiment (small-budget defaults suitable for a demo)."""

    seed: int = 0
    """Seed of the demonstration episodes (start, vantage point, observation noise)."""
    imitator_seed: int = 0
    """Seed of the imitator's training; the same trained imitator serves every seed."""
    approach_ball_traces: int = 1000
    """Exploration traces for learning approach ball (Sec. 3.2)."""
    life_seconds: float = 1500.0
    """Simulated seconds the imitator lives with its skills to learn its strategy."""
    runs_per_episode: int = 8
    """Skill runs after which an episode of the imitator's life is reset."""
    skill_timeout: float = 60.0
    """Simulated seconds after which one of the imitator's skill runs is stopped."""
    region_radius: float = 0.35
    """Novelty radius of the imitator's regions (normalised units of its region vector)."""
    smoother: str = "average"
    """Track smoother of the perspective transform: ``"rts"`` (the observer's noise model
    and a constant-velocity motion model, :mod:`sporadic.imitation.smoothing`) or
    ``"average"`` (the moving average of ``smooth`` frames, gaps of ``max_gap`` bridged).
    ``"average"`` stays the default: on the recognition benchmark's seeds the RTS lost the
    approach ball to approach goal more often (docs/results.md, "Robustness")."""
    motion_xy: float = 0.5
    """``"rts"``: acceleration density (m²/s³) of the demonstrator's x and y."""
    motion_yaw: float = 2.0
    """``"rts"``: acceleration density (rad²/s³) of its yaw."""
    motion_ball: float = 0.5
    """``"rts"``: acceleration density (m²/s³) of every ball coordinate."""
    vote_posterior: bool = True
    """``"rts"``: the vote noise from posterior draws of the track; False: from adding the
    sensor noise once more to what was seen and smoothing again (the spread of the
    estimate, without the motion model's own uncertainty)."""
    evidence_posterior: bool = True
    """``"rts"``: the noise of the missing-link evidence from posterior draws of the track
    (like the votes'); False: from adding the sensor noise once more to what was seen, so
    that a change across a bridged gap counts with the bridge's mean timing."""
    max_track_std: float = 0.15
    """``"rts"``: posterior standard deviation (m) of the demonstrator's position above which
    a frame is unknown (neutral votes, no evidence)."""
    smooth: int = 5
    """``"average"``: frames of the moving average on the observed track."""
    max_gap: int = 5
    """``"average"``: longest run of unseen frames that is bridged by interpolation."""
    floor_tolerance: float = 0.05
    """A ball seen less than this (m) above the floor lies on it (perspective transform)."""
    vote_window: int = 9
    """Steps (odd) of the median error change a vote is computed from."""
    vote_prior: float = 0.5
    """Prior of "the skill" against "standing still" in the votes."""
    noise_draws: int = 8
    """Draws of the bootstrap of the observation noise (per episode)."""
    theta: float = 0.5
    """Missing-link threshold on the votes."""
    min_gap: int = 10
    """Shortest unexplained run (steps) that counts as a missing link (viterbi): 1 s. Shorter
    runs of low votes are the slow phases of the imitator's own skills (turning on the spot,
    creeping to the platform) seen through observation noise (docs/results.md has the sweep)."""
    min_explained: int = 3
    """Shortest explained run between two missing links that survives (viterbi)."""
    link_evidence: bool = True
    """A run of low votes is a missing link only if some step in it (or within half a vote
    window) changes an error over ``vote_window`` steps as none of the imitator's own runs
    ever did (viterbi; :func:`~sporadic.imitation.build.novel_steps`). Off: every run of low
    votes is one."""
    evidence_tolerance: float = 4.0
    """Noise standard deviations by which a change must leave the imitator's own range."""
    field_evidence: bool = True
    """With ``link_evidence``: a step over which the ball's height ``h_b`` rose beyond the
    imitator's own largest rise over as many steps (it never lifts), by
    ``evidence_tolerance`` noise standard deviations and by ``floor_tolerance`` (a height
    the perspective transform does not resolve), is evidence too
    (:func:`~sporadic.imitation.novelty.novel_rises`; :data:`NOVELTY_FIELDS`)."""
    field_votes: bool = True
    """With ``field_evidence``: every skill's vote is 0 at the steps inside a seen rise of
    ``h_b`` beyond the imitator's own (no skill of its own, nor standing still, raises the
    ball; :func:`~sporadic.imitation.build.build_recognition_model`'s ``field_votes``)."""
    max_steps: int = 1200
    """Longest observed episode (control steps of 0.1 s)."""
    ball_distance: tuple[float, float] = (1.5, 4.0)
    """Range (m) of the ball's distance from the demonstrator at the start."""
    ball_clearance: float = 1.5
    """Smallest distance (m) of the ball from the platform's edge at the start."""
    vantage_distance: tuple[float, float] = (1.5, 5.0)
    """Range (m) of the imitator's distance from the ball."""
    observation_noise: bool = True
    """Observe with the default noise of :class:`~sporadic.world.ObserverConfig`."""
    noise_scale: float = 1.0
    """Multiplies every noise of :class:`~sporadic.world.ObserverConfig` (robustness)."""
    lost_fraction: float = 0.0
    """Fraction of the observed frames lost in bursts after observing (robustness): the
    demonstrator is marked unseen there, as if it had been hidden."""
    burst_seconds: tuple[float, float] = (0.5, 2.0)
    """Range (s) of the length of each lost burst (uniform)."""
    wander_seconds: float = 60.0
    """Length of a ``"wander"`` demonstration (random drive commands, no task)."""
    arena: Arena = field(default_factory=Arena)
    """Field, platform and charger of every world of the experiment (the imitator's life,
    the demonstrations, the perspective transform; e.g. ``arena.platform_center=-2,2``)."""

    LIMITS: ClassVar[Limits] = {
        "seed": at_least(0), "imitator_seed": at_least(0), "approach_ball_traces": at_least(1),
        "life_seconds": greater_than(0), "runs_per_episode": at_least(1),
        "skill_timeout": greater_than(0), "region_radius": greater_than(0),
        "smooth": at_least(1), "max_gap": at_least(0), "floor_tolerance": at_least(0),
        "vote_window": odd(at_least(1)), "vote_prior": in_range(0, 1, low_open=True,
                                                                 high_open=True),
        "noise_draws": at_least(2), "theta": PROBABILITY, "min_gap": at_least(1),
        "min_explained": at_least(0), "evidence_tolerance": at_least(0),
        "max_steps": at_least(2), "ball_distance": in_range(0, 1e3, low_open=True, ordered=True),
        "ball_clearance": at_least(0),
        "vantage_distance": in_range(0, 1e3, low_open=True, ordered=True),
        "motion_xy": greater_than(0), "motion_yaw": greater_than(0),
        "motion_ball": greater_than(0), "max_track_std": greater_than(0),
        "noise_scale": at_least(0), "lost_fraction": in_range(0, 1, high_open=True),
        "burst_seconds": in_range(0, 1e4, low_open=True, ordered=True),
        "wander_seconds": greater_than(0),
    }

    def __post_init__(self) -> None:
        check_limits(self)


IMITATOR_VERSION = 6
"""Bumped when training changes, so that cached imitators of older code are not reused."""


def _training_key(cfg: PaperConfig) -> str:
    keys = ("version", "imitator_seed", "approach_ball_traces", "life_seconds", "runs_per_episode",
            "skill_timeout", "region_radius", "vote_window", "vote_prior")
    blob = {k: getattr(cfg, k, IMITATOR_VERSION) for k in keys}
    if cfg.arena != Arena():  # the default arena keeps the keys of imitators cached before
        blob["arena"] = dataclasses.asdict(cfg.arena)
    return hashlib.sha256(json.dumps(blob, sort_keys=True).encode()).hexdigest()[:12]


# --------------------------------------------------------------------------- imitator


NOVELTY_FIELDS = ("h_b",)
"""Perception fields whose own changes the imitator records for the missing-link evidence
(:attr:`~sporadic.imitation.build.ImitatorKnowledge.novelty_fields`)."""


def _own_run_traces(agent, key: str, cols: list[int] | None = None
                    ) -> tuple[np.ndarray, np.ndarray]:
    """A per-step record over each of the agent's own runs: (values, lengths).

    ``<key>_before`` of each run's first step, then ``<key>_after`` of every step (columns
    ``cols``, default all).
    """
    a = agent.step_arrays()
    before, after = a[f"{key}_before"], a[f"{key}_after"]
    if cols is not None:
        before, after = before[:, cols], after[:, cols]
    vals, lengths = [], []
    for r in np.unique(a["run"]):
        m = a["run"] == r
        v = np.vstack([before[m][:1], after[m]])
        vals.append(v)
        lengths.append(v.shape[0])
    return np.concatenate(vals), np.asarray(lengths)


def _own_field_traces(agent, fields) -> tuple[np.ndarray, np.ndarray]:
    """The named perception fields over each of the agent's own runs: (values (N, F), lengths)."""
    return _own_run_traces(agent, "obs", [OBS_ALL_FIELDS.index(f) for f in fields])


def _own_all_error_traces(agent) -> tuple[np.ndarray, np.ndarray]:
    """Every skill's error over each of the agent's own runs: (errors (N, B), lengths)."""
    return _own_run_traces(agent, "error")


def train_imitator(
    cfg: PaperConfig | None = None,
    seed: int | None = None,
    *,
    cache_dir: str | Path | None = None,
    log=None,
) -> TrainedImitator:
    """Train the imitator (or load it from ``cache_dir`` if it was trained with this budget).

    Parameters
    ----------
    cfg : PaperConfig, optional
        The budget (default ``PaperConfig()``).
    seed : int, optional
        Overrides ``cfg.imitator_seed``.
    cache_dir : path, optional
        Directory of saved imitators; each budget and seed gets ``imitator-<key>/``.
    log : logging.Logger, optional
        Progress messages.

    Returns
    -------
    TrainedImitator
    """
    from sporadic.skills.explore import learn_approach_ball, place_ball_in_view
    from sporadic.strategy.agent import Agent

    cfg = cfg or PaperConfig()
    if seed is not None:
        cfg = dataclasses.replace(cfg, imitator_seed=int(seed))
    target = None
    if cache_dir is not None:
        target = Path(cache_dir) / f"imitator-{_training_key(cfg)}"
        if (target / "imitator.json").is_file():
            try:
                check_archives(target)
                cached = TrainedImitator.load(target)
            except CORRUPT_ERRORS as err:
                # a cache is only a shortcut: a broken one is dropped and the imitator trained
                msg = (f"imitator: the cached imitator in {target} is unreadable "
                       f"({type(err).__name__}: {err}); discarded, training it again")
                log.warning(msg) if log else warnings.warn(msg, RuntimeWarning, stacklevel=2)
                shutil.rmtree(target)
            else:
                if log:
                    log.info("imitator: loaded from %s", target)
                return cached
    t0 = time.perf_counter()
    rng = np.random.default_rng(cfg.imitator_seed)
    arena = cfg.arena
    learned = learn_approach_ball(
        World(WorldConfig.in_arena(arena)), n_traces=cfg.approach_ball_traces, rng=rng
    )
    t1 = time.perf_counter()
    if log:
        log.info("imitator: approach ball learned from %d traces in %.1f s wall (%s)",
                 cfg.approach_ball_traces, t1 - t0, learned.skill)
    world = World(WorldConfig.in_arena(arena))
    goal = PlatformApproach.from_arena(arena)
    agent = Agent(world, [learned.skill, goal], skill_timeout=cfg.skill_timeout,
                  novelty_radius=cfg.region_radius, seed=rng)
    episodes = 0
    while agent.age < cfg.life_seconds:
        # the imitator's day starts where it sees a ball (it has no search skill)
        place_ball_in_view(world, agent.rng)
        agent.begin_episode()
        for _ in range(cfg.runs_per_episode):
            agent.step()
            if agent.episode_end is not None:
                break
        episodes += 1
    agent.layer.replan()
    t2 = time.perf_counter()
    votes = []
    for b in range(agent.n_skills):
        e, n = agent.error_traces(b)
        votes.append(SkillVotes(window=cfg.vote_window, prior=cfg.vote_prior).fit(e, n))
    ra = agent.run_arrays()
    own_traces = _own_all_error_traces(agent)
    own_range = change_range(*own_traces, span=cfg.vote_window)
    # the own range per span length, for evidence across unseen stretches (up to 10 s)
    own_by_span = change_ranges(*own_traces, max_span=int(round(10.0 / agent.dt)))
    # and how far its own life moved the ball's height (it never lifts), for the same evidence
    field_by_span = change_ranges(*_own_field_traces(agent, NOVELTY_FIELDS),
                                  max_span=int(round(10.0 / agent.dt)))
    stats = {
        "training_key": _training_key(cfg),
        "imitator_seed": cfg.imitator_seed,
        "explore_wall_s": round(t1 - t0, 2),
        "life_wall_s": round(t2 - t1, 2),
        "life_sim_s": round(float(agent.age), 1),
        "episodes": episodes,
        "runs": len(agent.runs),
        "runs_per_skill": [int(np.sum(ra["skill"] == b)) for b in range(agent.n_skills)],
        "regions": int(agent.layer.abstraction.n_regions_),
        "calibration_steps": [int(v.changes_.shape[0]) for v in votes],
        "approach_ball_degrees": list(learned.skill.degrees),
        "change_range": own_range.round(4).tolist(),
    }
    knowledge = ImitatorKnowledge(
        layer=agent.layer, fields=tuple(agent.fields), skill_names=tuple(agent.skill_names),
        error_fns=imitator_errors(arena), votes=tuple(votes), control_dt=agent.dt,
        change_range=own_range, change_by_span=own_by_span,
        novelty_fields=NOVELTY_FIELDS, field_by_span=field_by_span,
    )
    imitator = TrainedImitator(knowledge, learned.skill, stats, arena=arena)
    if log:
        log.info("imitator: lived %.0f s simulated (%d runs, %d regions) in %.1f s wall",
                 agent.age, len(agent.runs), stats["regions"], t2 - t1)
    if target is not None:
        # saved beside, then renamed into place: a killed save leaves no half cache
        tmp = target.with_name(f".{target.name}-{os.getpid()}")
        shutil.rmtree(tmp, ignore_errors=True)
        imitator.save(tmp)
        shutil.rmtree(target, ignore_errors=True)
        os.replace(tmp, target)
        imitator.path = target
    return imitator


# --------------------------------------------------------------------------- observing


@dataclass(frozen=True)
class Demonstration:
    """One observed demonstration.

    Attributes
    ----------
    variant : {"lift", "push", "skillset"}
    seed : int
    episode : Episode
        The recording (both robots; robot 0 is the demonstrator, its true labels in
        ``episode.labels[:, 0]``).
    observed : ObservedEpisode
        What the imitator saw of the demonstrator (the only input of recognition).
    labels : ndarray of shape (T,) of str
        The demonstrator's true skill per recorded step (the skill that produced it).
    delivered : bool
        Whether the demonstrator delivered the ball (lift) within the episode.
    """

    variant: str
    seed: int
    episode: Episode
    observed: ObservedEpisode
    labels: np.ndarray
    delivered: bool


def turn_towards(pose: np.ndarray, point: np.ndarray) -> float:
    """The observer's turn rate (rad/s) towards ``point``: 3 x its bearing, within 2 rad/s."""
    bearing = math.remainder(
        math.atan2(point[1] - pose[1], point[0] - pose[0]) - pose[2], 2 * math.pi)
    return float(np.clip(3.0 * bearing, -2.0, 2.0))


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    ab = b - a
    t = float(np.clip(np.dot(p - a, ab) / max(float(np.dot(ab, ab)), 1e-12), 0.0, 1.0))
    return float(np.linalg.norm(p - (a + t * ab)))


def _scenario(cfg: PaperConfig, wcfg: WorldConfig, rng: np.random.Generator):
    """(demonstrator pose, ball xy, imitator pose) of a demonstration start."""
    arena = wcfg.arena
    half = 0.5 * wcfg.field_size
    platform = np.asarray(wcfg.platform_center, dtype=float)
    for _ in range(10000):
        d = np.array([rng.uniform(-half + 0.6, half - 0.6), rng.uniform(-half + 0.6, half - 0.6),
                      rng.uniform(-math.pi, math.pi)])
        if arena.platform_gap(d[:2]) < 1.0:
            continue
        r = rng.uniform(*cfg.ball_distance)
        bearing = d[2] + math.radians(rng.uniform(-20.0, 20.0))
        ball = d[:2] + r * np.array([math.cos(bearing), math.sin(bearing)])
        if np.any(np.abs(ball) > half - 0.5) or arena.platform_gap(ball) < cfg.ball_clearance:
            continue
        cam = robot_camera_pose(d)[0]
        if arena.platform_occludes(cam, np.array([[ball[0], ball[1], 0.11]]))[0]:
            continue
        for _ in range(200):
            xy = rng.uniform(-half + 0.6, half - 0.6, size=2)
            dist = float(np.linalg.norm(xy - ball))
            if not cfg.vantage_distance[0] <= dist <= cfg.vantage_distance[1]:
                continue
            if np.linalg.norm(xy - d[:2]) < 1.2 or arena.platform_gap(xy) < 1.0:
                continue
            if np.linalg.norm(xy - platform) > 7.0:
                continue
            if (_segment_distance(xy, ball, platform) < 1.2
                    or _segment_distance(xy, d[:2], ball) < 1.0):
                continue
            # watch the approach from the side: seen head-on, the ball in front of the
            # demonstrator hides its body; seen from behind the ball, the ball does
            u, w = xy - ball, d[:2] - ball
            cos = float(np.dot(u, w) / (np.linalg.norm(u) * np.linalg.norm(w)))
            if not -0.35 <= cos <= 0.75:
                continue
            if np.linalg.norm(xy - d[:2]) > 6.5:
                continue
            if not (arena.sight_clear(xy, ball, 0.11) and arena.sight_clear(xy, d[:2], 0.11)):
                continue
            yaw = math.atan2(d[1] - xy[1], d[0] - xy[0])
            return d, ball, np.array([xy[0], xy[1], yaw])
    raise RuntimeError("could not place a demonstration scenario; widen the distance ranges")


def observe_demonstration(
    imitator: TrainedImitator | None,
    seed: int,
    variant: str = "lift",
    cfg: PaperConfig | None = None,
) -> Demonstration:
    """Run one demonstration and record what the imitator sees of it (see the module docstring).

    Parameters
    ----------
    imitator : TrainedImitator or None
        Not consulted while observing (the imitator only turns to watch), except that the
        ``"skillset"`` demonstrator runs a copy of its learned approach ball (None: the
        handcrafted one).
    seed : int
        Seeds the start, the vantage point and the observation noise.
    variant : {"lift", "push", "skillset", "wander"}
        Which demonstrator (see :data:`VARIANTS`).
    cfg : PaperConfig, optional
        Scenario and episode length.

    Returns
    -------
    Demonstration
    """
    if variant not in VARIANTS:
        raise ValueError(f"variant must be one of {VARIANTS}; got {variant!r}")
    cfg = cfg or PaperConfig()
    wcfg = WorldConfig.in_arena(cfg.arena, n_robots=2, n_balls=1)
    world = World(wcfg)
    rng = stream(seed, f"paper.{variant}")
    demo_pose, ball, imit_pose = _scenario(cfg, wcfg, rng)
    world.reset(seed=rng, robot_poses=[demo_pose, imit_pose], ball_positions=[ball])
    max_steps = cfg.max_steps
    if variant == "skillset":
        own = None if imitator is None else copy.deepcopy(imitator.approach_ball)
        demo = SkillsetDemonstrator.from_world(world, approach_ball=own)
    elif variant == "wander":
        demo = WanderDemonstrator(stream(seed, "paper.wander", _EPISODE_KEYS["wander"]),
                                  dt=wcfg.control_dt)
        max_steps = int(round(cfg.wander_seconds / wcfg.control_dt))
    else:
        demo = {"lift": ScriptedDemonstrator, "push": PushDemonstrator}[variant].from_world(world)
    d = ObserverConfig()
    k = float(cfg.noise_scale) if cfg.observation_noise else 0.0
    ocfg = dataclasses.replace(d, pose_noise_xy=k * d.pose_noise_xy,
                               pose_noise_yaw=k * d.pose_noise_yaw, ball_noise=k * d.ball_noise,
                               wellbeing_noise=k * d.wellbeing_noise)
    observer = Observer(target=0, observer=1, config=ocfg, seed=rng)
    rec = EpisodeRecorder(meta={"seed": int(seed), "variant": variant})
    obs = world.perceive(0)
    demo.reset(obs)
    last_seen: np.ndarray | None = None
    unseen, search = 0, 1.0
    delivered = False
    for _ in range(max_steps):
        cmd = np.zeros((2, 4))
        cmd[:, 2] = 1.0
        cmd[0] = demo.act(obs, world.actuator_values(0))
        label = "" if demo.current_skill == IDLE else demo.current_skill
        if label == "back_off" or (variant == "skillset" and demo.finished):
            break  # the push reached the platform: the demonstrator's attempt is over
        me = world.robot_pose(1)
        if last_seen is None or unseen > 30:
            # lost for 3 s (not just hidden for a moment): scan, turning the way the
            # demonstrator was last going
            omega = search
        else:
            omega = turn_towards(me, last_seen)
        cmd[1] = [0.0, omega, 1.0, 0.0]
        report = world.step(cmd)
        rec.record(world, cmd, [label, ""], report=report)
        if observer.observe(world):
            seen_at = observer.episode().pose[-1, :2]
            if last_seen is not None:
                turn = math.atan2(seen_at[1] - me[1], seen_at[0] - me[0]) - math.atan2(
                    last_seen[1] - me[1], last_seen[0] - me[0])
                if abs(math.remainder(turn, 2 * math.pi)) > 1e-3:
                    search = math.copysign(1.0, math.remainder(turn, 2 * math.pi))
            last_seen, unseen = seen_at, 0
        else:
            unseen += 1
        if report.tipped.any():
            break
        if report.deliveries:
            delivered = True
            break  # the demonstrator's well-being rose: the episode is worth imitating
        obs = world.perceive(0)
    episode = rec.episode()
    seen = observer.episode()
    if cfg.lost_fraction > 0.0:
        seen = lose_bursts(seen, cfg.lost_fraction, cfg.burst_seconds,
                           stream(seed, f"paper.{variant}", _EPISODE_KEYS["lost_bursts"]))
    return Demonstration(variant, int(seed), episode, seen, episode.labels[:, 0], delivered)


# --------------------------------------------------------------------------- recognising


@dataclass
class EpisodeRecognition:
    """Recognition of one demonstration by one method, with its scores.

    Attributes
    ----------
    method : str
        ``"viterbi"``, ``"online"``, ``"argmax"`` or ``"greedy"``.
    recognition : Recognition
    model : RecognitionModel
    subjective : SubjectiveEpisode
    metrics : dict
    """

    method: str
    recognition: Recognition
    model: RecognitionModel
    subjective: SubjectiveEpisode
    metrics: dict = field(default_factory=dict)


def _transform(cfg: PaperConfig):
    wcfg = WorldConfig.in_arena(cfg.arena)
    motion = MotionModel(cfg.motion_xy, cfg.motion_yaw, cfg.motion_ball)
    return lambda ep, rng=None: perspective_transform(
        ep, wcfg, max_gap=cfg.max_gap, smooth=cfg.smooth, floor_tolerance=cfg.floor_tolerance,
        smoother=cfg.smoother, motion=motion, max_std=cfg.max_track_std, rng=rng)


def _field_column(name: str):
    """The perception field ``name`` of (T, 6) subjective observations, as an error function."""
    k = OBS_FIELDS.index(name)
    return lambda obs: np.asarray(obs, dtype=np.float64)[:, k]


def prepare_model(
    imitator: TrainedImitator, demo: Demonstration, cfg: PaperConfig | None = None
) -> tuple[RecognitionModel, SubjectiveEpisode]:
    """Perspective transform, noise bootstrap and the RECOGNIZE input for one demonstration."""
    cfg = cfg or PaperConfig()
    transform = _transform(cfg)
    sub = transform(demo.observed)
    k = imitator.knowledge
    noise = change_noise(demo.observed, transform, k.error_fns, window=cfg.vote_window,
                         n_draws=cfg.noise_draws, rng=stream(demo.seed, "paper.vote_noise"),
                         posterior=cfg.smoother == "rts" and cfg.vote_posterior)
    step_noise = field_noise = None
    if cfg.link_evidence:
        step_noise = change_noise(demo.observed, transform, k.error_fns,
                                  window=cfg.vote_window, n_draws=cfg.noise_draws,
                                  rng=stream(demo.seed, "paper.evidence_noise"),
                                  span=cfg.vote_window,
                                  posterior=cfg.smoother == "rts" and cfg.evidence_posterior)
        if cfg.field_evidence and k.novelty_fields:
            field_noise = value_noise(demo.observed, transform,
                                      [_field_column(f) for f in k.novelty_fields],
                                      window=cfg.vote_window, n_draws=cfg.noise_draws,
                                      rng=stream(demo.seed, "paper.field_noise"),
                                      posterior=cfg.smoother == "rts" and cfg.evidence_posterior)
    model = build_recognition_model(k, sub, noise=noise, theta=cfg.theta,
                                    novelty_noise=step_noise,
                                    novelty_tolerance=cfg.evidence_tolerance,
                                    novelty_span=cfg.vote_window, field_noise=field_noise,
                                    field_votes=cfg.field_votes and field_noise is not None,
                                    field_margin=cfg.floor_tolerance)
    return model, sub


def recognize_episode(
    imitator: TrainedImitator,
    demo: Demonstration,
    methods: Sequence[str] = METHODS,
    cfg: PaperConfig | None = None,
) -> dict[str, EpisodeRecognition]:
    """Recognise one demonstration with each method and score it.

    Parameters
    ----------
    imitator : TrainedImitator
        Its knowledge builds the RECOGNIZE input.
    demo : Demonstration
        Only ``demo.observed`` is used for recognition; ``demo.labels`` for scoring.
    methods : sequence of str
        From :data:`METHODS`.
    cfg : PaperConfig, optional
        Perspective, vote and decoder settings.

    Returns
    -------
    dict
        Method name -> :class:`EpisodeRecognition`.
    """
    cfg = cfg or PaperConfig()
    bad = [m for m in methods if m not in METHODS]
    if bad:
        raise ValueError(f"unknown methods {bad}; choose from {METHODS}")
    model, sub = prepare_model(imitator, demo, cfg)
    out = {}
    for m in methods:
        if m in DECODERS:
            rec = recognize(model, decoding=m, min_gap=cfg.min_gap,
                            min_explained=cfg.min_explained,
                            evidence_reach=cfg.vote_window // 2,
                            online_evidence=cfg.link_evidence)
        elif m == "argmax":
            rec = recognize_argmax(model)
        else:
            rec = recognize_greedy(model, greedy_policy(imitator.knowledge.layer, (1.0, 0.0)))
        out[m] = EpisodeRecognition(m, rec, model, sub, episode_metrics(rec, demo.labels))
    return out


# --------------------------------------------------------------------------- the demo


def run_paper_demo(out_dir: str | Path, cfg: PaperConfig | None = None, *, log=None,
                   cache_dir: str | Path | None = None) -> dict[str, Any]:
    """Run the whole experiment on a small budget.

    Train (or load) the imitator, observe one episode of each variant, recognise them with
    every method, draw Fig. 5 of the lift episode, write ``paper_demo.json``.

    Parameters
    ----------
    out_dir : path
        Directory for the files (created): ``imitator-*/`` (the trained imitator, unless
        ``cache_dir`` is given), ``<variant>.npz`` (the recorded episodes),
        ``<variant>_recognised.json`` (each decoder's class of every step), ``fig5.png``,
        ``paper_demo.json``.
    cfg : PaperConfig, optional
        The budget (default ``PaperConfig()``).
    log : logging.Logger, optional
        Progress messages.
    cache_dir : path, optional
        Where trained imitators are kept (default ``out_dir``).

    Returns
    -------
    dict
        Metrics per method and variant, and the imitator's training stats.
    """
    from sporadic.report.fig5 import plot_fig5

    cfg = cfg or PaperConfig()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    imitator = train_imitator(cfg, cache_dir=cache_dir or out, log=log)
    results: dict[str, Any] = {"imitator": imitator.stats}
    recs = {}
    for variant in VARIANTS:
        demo = observe_demonstration(imitator, cfg.seed, variant, cfg)
        demo.episode.save(out / f"{variant}.npz")
        r = recognize_episode(imitator, demo, METHODS, cfg)
        recs[variant] = (demo, r)
        # what each decoder understood at every step, for the captions of the video
        atomic_write_json(out / f"{variant}_recognised.json",
                          {m: predicted_classes(r[m].recognition).tolist() for m in DECODERS})
        results[variant] = {
            "steps": len(demo.episode), "delivered": demo.delivered,
            "visible_fraction": round(demo.observed.visible_fraction, 3),
            **{m: r[m].metrics for m in METHODS},
        }
        if log:
            m = r["viterbi"].metrics
            log.info("%s episode: %d steps, viterbi %s", variant, len(demo.episode),
                     {k: m[k] for k in m if k in ("agreement", "link_iou", "n_links",
                                                   "false_link")})
    demo, r = recs["lift"]
    plot_fig5(demo.labels, {m: r[m].recognition for m in DECODERS}, out / "fig5.png",
              dt=imitator.knowledge.control_dt)
    results["wall_s"] = round(time.perf_counter() - t0, 1)
    atomic_write_json(out / "paper_demo.json", results)
    return results


# --------------------------------------------------------------------------- CLI stages


@register("observe", config=PaperConfig)
def observe_stage(config: PaperConfig, run: RunDir) -> dict[str, Any]:
    """Observe one lift demonstration and one push control (training the imitator if needed)."""
    imitator = train_imitator(config, cache_dir=run.models_dir, log=run.logger)
    metrics: dict[str, Any] = {}
    for variant in VARIANTS:
        demo = observe_demonstration(imitator, config.seed, variant, config)
        demo.episode.save(run.path / f"{variant}.npz")
        metrics[f"{variant}_steps"] = len(demo.episode)
        metrics[f"{variant}_visible_fraction"] = round(demo.observed.visible_fraction, 3)
        if variant == "lift":
            metrics["lift_delivered"] = demo.delivered
    return metrics


@register("recognize", config=PaperConfig)
def recognize_stage(config: PaperConfig, run: RunDir) -> dict[str, Any]:
    """The paper's experiment: train, observe, RECOGNIZE (both decoders, two baselines), Fig. 5."""
    res = run_paper_demo(run.path / "paper", config, log=run.logger, cache_dir=run.models_dir)
    fig = run.path / "paper" / "fig5.png"
    target = run.figure_path("fig5")
    target.write_bytes(fig.read_bytes())
    run.set_caption(target, "Fig. 5: the demonstrator's true skills against what the imitator "
                    "understood (B, G, missing link), for both decoders.")
    flat: dict[str, Any] = {}
    for variant in VARIANTS:
        for m in METHODS:
            for k, v in res[variant][m].items():
                if isinstance(v, bool | int | float):
                    flat[f"{variant}_{m}_{k}"] = v
    flat["wall_s"] = res["wall_s"]
    return flat
