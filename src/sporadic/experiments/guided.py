r"""Beyond the paper: close the loop with guided exploration and measure the saving (issue 6).

One trial, for one seed and one condition:

1. **The imitator** is the paper experiment's (:func:`sporadic.experiments.paper.train_imitator`:
   learned approach ball, approach goal, no lift; its strategy from its own life; its votes),
   trained once per budget and cached (``cache_dir``); every trial starts from the same
   trained robot. Its approach goal is :class:`HoldingApproach`: the paper's
   :class:`~sporadic.skills.PlatformApproach` when nothing is held (it ends at the
   platform's edge with the gripper at rest), and the demonstrator's
   :class:`~sporadic.skills.ApproachGoal` -- carry the held ball onto the platform and
   release it -- when a ball is held up (DESIGN.md Sec. 3: the imitator *has* approach
   goal; it never held a ball before, so the difference never showed).
2. **The demonstration** (:func:`sporadic.experiments.paper.observe_demonstration`, the
   ``lift`` variant; :class:`TwoGapDemonstrator` for ``two_gaps``) is observed and
   recognised (RECOGNIZE, the ``viterbi`` decoder). :math:`\Psi` gives the hints
   (:func:`sporadic.imitation.guided.gap_hints`); the gaps whose goal involves a perception
   field the imitator's own skills never move are explored first (for the lift: ``h_b``).
3. **The loop** (:func:`learning_loop`): explore a batch of ``tries_per_batch`` tries and
   learn; when new evidence gave a new skill, try it ``precheck_runs`` times at its own goal
   from its start condition (guided conditions), and if most reach it, add it to the SMDP
   (the first time; later it replaces its earlier version), practise for
   ``practice_time`` simulated seconds (the agent's own exploration rule, learning) and
   test the task success over ``n_test`` episodes (ball onto the platform from the
   imitator's usual starts, full skill set and strategy, no exploration, no learning; the
   test stops early once its failures rule out ``success_goal``, e.g. at the 5th failure
   of 20, and the success is then that of the episodes run);
   repeat until the success reaches ``success_goal`` or ``budget`` simulated seconds of
   exploration are spent. Exploration spent counts every simulated second of exploring
   (reaching starts, resting, acting), of trying the new skill and of practice, and every
   recorded trace. While the skill set has not changed the success is not re-measured
   (nothing that decides it changed); before any exploration it is 0 by construction (no
   initial skill raises the ball, which a delivery needs; ``test_initial`` measures it).

Conditions (:data:`CONDITIONS`): ``guided`` (hints, :math:`\Gamma` credited),
``guided_no_credit`` (the ablation), ``unguided`` (no hints: tries start along its own
strategy's trajectories and only a delivery tells good from bad), ``two_gaps`` (the
demonstrator also turns in place with the ball held up; both sub-gaps are looked for and
explored, and each learned skill is checked at its own goal).
"""

from __future__ import annotations

import copy
import dataclasses
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, Literal

import numpy as np

from sporadic.experiments import limits as lim
from sporadic.experiments.registry import register
from sporadic.imitation.guided import GapExplorationConfig
from sporadic.rng import check_random_state, stream
from sporadic.skills.demonstrators import TwoGapDemonstrator
from sporadic.skills.handcrafted import IDLE, HoldingApproach
from sporadic.strategy.agent import Agent
from sporadic.world import Arena, WorldConfig

if TYPE_CHECKING:
    from sporadic.experiments.paper import Demonstration, PaperConfig, TrainedImitator

__all__ = [
    "CONDITIONS",
    "GuidedConfig",
    "Point",
    "check_skill",
    "guided_trial",
    "learning_loop",
    "observe_two_gap_demonstration",
    "recognize_demonstration",
    "task_test",
    "with_held_ball_field",
]

CONDITIONS = ("guided", "guided_no_credit", "unguided", "two_gaps")
"""The experiment's conditions (arms of the sweep)."""

# ----------------------------------------------------------------------------- the imitator
HELD_FIELD = "h_b"
"""The field added to the imitator's region vector (see :func:`with_held_ball_field`)."""


def with_held_ball_field(imitator: TrainedImitator, *, name: str = HELD_FIELD,
                         value: float = 0.0) -> TrainedImitator:
    """The trained imitator with ``name`` (``h_b``) added to its region vector.

    The paper experiment's imitator tells its situations apart by ``ball_in_view, w_b, d_z,
    d_c, battery``: a ball held up (out of the camera's view) and a ball lost are then one
    region, and no strategy can tell carrying from searching. It never held a ball up, so
    ``h_b`` was ``value`` = 0 at every observation of its life: every prototype and every
    logged experience get ``h_b = 0`` -- exactly what it would have recorded with ``h_b``
    in its region vector -- normalised by the field's range
    (:data:`~sporadic.strategy.agent.REGION_RANGES`). The regions, the SMDP and the values
    are unchanged (the new field is constant over the old data), and so is recognition (a
    factor common to every region in the emissions); a ball held up is now novel.

    Returns
    -------
    sporadic.experiments.paper.TrainedImitator
        A new imitator (the input is not changed).
    """
    import dataclasses

    from sporadic.experiments.paper import TrainedImitator
    from sporadic.strategy import ExperienceLog, NearestNeighbourAbstraction, StrategyLayer
    from sporadic.strategy.agent import REGION_RANGES

    k = imitator.knowledge
    if name in k.fields:
        return imitator
    lo, hi = REGION_RANGES[name]
    layer = k.layer
    meta, arr = layer.abstraction.get_state()
    protos = arr["prototypes"]
    ab = NearestNeighbourAbstraction.from_state(meta, {
        "scale": np.r_[arr["scale"], hi - lo],
        "offset": np.r_[arr["offset"], lo],
        "prototypes": np.column_stack([protos, np.full(protos.shape[0], value)]),
        "labels": arr["labels"],
    })
    st = layer.strategies
    n_skills = getattr(layer.model, "n_actions_", layer.model.n_actions)
    new = StrategyLayer(ab, n_skills, st.drive_names, gamma=st.gamma, tol=st.tol,
                        stopping=st.stopping, choice=st.choice, rules=layer.rules,
                        extend_on_record=layer.extend_on_record)
    old = layer.log.get_state()
    n = old["obs_from"].shape[0]
    if n:
        old["obs_from"] = np.column_stack([old["obs_from"], np.full(n, value)])
        old["obs_to"] = np.column_stack([old["obs_to"], np.full(n, value)])
        new.log = ExperienceLog.from_state(old)
    else:
        new.log = ExperienceLog(obs_dim=ab.dim, n_drives=layer.log.n_drives)
    new.replan()
    knowledge = dataclasses.replace(k, layer=new, fields=(*k.fields, name))
    stats = {**imitator.stats, "fields": list(knowledge.fields)}
    return TrainedImitator(knowledge, imitator.approach_ball, stats, imitator.path)


# ----------------------------------------------------------------------------- the config
@dataclass(frozen=True)
class GuidedConfig:
    """Guided exploration against the unguided baseline (small-budget defaults)."""

    seed: int = 0
    """Seed of the trial: demonstration, exploration, practice and test starts."""
    condition: Literal["guided", "guided_no_credit", "unguided", "two_gaps"] = "guided"
    """Which arm to run (see :data:`CONDITIONS`)."""
    imitator_seed: int = 0
    """Seed of the imitator's training; one trained imitator serves every trial."""
    approach_ball_traces: int = 1000
    """Exploration traces the imitator learned approach ball from (its training)."""
    life_seconds: float = 1500.0
    """Simulated seconds the imitator lived to learn its strategy (its training)."""
    cache_dir: str = ""
    """Directory of trained imitators ("" = the run directory's ``models/``)."""
    budget: float = 3000.0
    """Cap on the exploration spent (simulated s); a learner that has not reached the goal
    by then is censored there."""
    tries_per_batch: int = 10
    """Tries explored between two learning steps."""
    practice_time: float = 60.0
    """Simulated seconds of practice (own exploration rule, learning) after each new fit;
    counted as exploration spent."""
    n_test: int = 20
    """Test episodes per measurement of the task success."""
    test_time: float = 60.0
    """Simulated seconds a test episode may take."""
    success_goal: float = 0.8
    """Task success at which the loop stops."""
    credit_weight: float = 0.5
    """Weight of a credited (understood) transition relative to one own run."""
    delta_low: tuple[float, float, float, float] = GapExplorationConfig.delta_low
    """Lowest per-step change of (v, omega, paddle, lift) of a random action."""
    delta_high: tuple[float, float, float, float] = GapExplorationConfig.delta_high
    """Highest per-step change of (v, omega, paddle, lift) of a random action."""
    hold: tuple[float, float] = GapExplorationConfig.hold
    """Range (s) an action is held."""
    actions_per_try: int = GapExplorationConfig.actions_per_try
    """Random actions chained in one try (1: every trace starts at the start condition)."""
    tries_per_episode: int = GapExplorationConfig.tries_per_episode
    """Tries before the world is reset."""
    rest_time: float = GapExplorationConfig.rest_time
    """Seconds with the gripper at rest between tries."""
    reach_time: float = GapExplorationConfig.reach_time
    """Simulated seconds a skill may run to reach the start condition."""
    follow_time: tuple[float, float] = (0.0, 30.0)
    """Unguided: range (s) the own strategy is followed before a try."""
    min_improvement: float = 0.5
    """Goal-error decrease a trace must reach to be kept (0.5: half of the gap)."""
    goal_error: float = 0.1
    """Goal error at which a learned skill is done."""
    subgap_epsilon: float = 0.25
    """Two gaps: allowed fraction of off-type steps in a homogeneous run (chosen on
    development seeds 100-111, not on the benchmark's)."""
    subgap_min_len: int = 3
    """Two gaps: shortest homogeneous run (steps)."""
    skill_checks: int = 5
    """Two gaps: runs of each learned sub-gap skill from its start condition."""
    test_initial: bool = False
    """Measure the task success before any exploration too (it is 0 by construction: no
    initial skill raises the ball, which a delivery needs)."""
    precheck_runs: int = 3
    """Runs of a newly learned skill at its own goal before it is practised and tested
    (a majority must reach it; 0 switches the check off)."""
    own_time: float = 120.0
    """Simulated seconds of the imitator's own life watched to find the fields its own
    skills move (not exploration: it knows itself)."""
    n_final: int = 20
    """Test episodes of the final task success, from fresh starts, after the loop ended
    (0: not measured)."""
    video: bool = False
    """Write a video of one test episode after learning (guided conditions)."""
    arena: Arena = field(default_factory=Arena)
    """Field, platform and charger of every world of the trial (the imitator's training,
    the demonstrations, exploration, the tests; as :attr:`PaperConfig.arena`)."""

    LIMITS: ClassVar[lim.Limits] = {
        **dict.fromkeys(("seed", "imitator_seed", "precheck_runs", "n_final"), lim.at_least(0)),
        **dict.fromkeys(("approach_ball_traces", "tries_per_batch", "n_test", "actions_per_try",
                         "tries_per_episode", "subgap_min_len", "skill_checks"),
                        lim.at_least(1)),
        **dict.fromkeys(("life_seconds", "budget", "test_time", "reach_time", "own_time"),
                        lim.greater_than(0)),
        **dict.fromkeys(("practice_time", "credit_weight", "rest_time", "goal_error"),
                        lim.at_least(0)),
        **dict.fromkeys(("success_goal", "min_improvement", "subgap_epsilon"), lim.PROBABILITY),
        "delta_low": lim.in_range(-2, 0), "delta_high": lim.in_range(0, 2),
        "hold": lim.in_range(0, 1e4, low_open=True, ordered=True),
        "follow_time": lim.in_range(0, 1e5, ordered=True),
    }

    def __post_init__(self) -> None:
        lim.check_limits(self)
        self.exploration()  # the exploration rules' own checks (delta_low <= delta_high...)

    def exploration(self) -> GapExplorationConfig:
        """The exploration rules of this config."""
        return GapExplorationConfig(
            delta_low=self.delta_low, delta_high=self.delta_high, hold=self.hold,
            actions_per_try=self.actions_per_try, tries_per_episode=self.tries_per_episode,
            rest_time=self.rest_time, reach_time=self.reach_time,
        )

    def paper(self) -> Any:
        """The paper experiment's config with this imitator and seed."""
        from sporadic.experiments.paper import PaperConfig

        return PaperConfig(seed=self.seed, imitator_seed=self.imitator_seed,
                           approach_ball_traces=self.approach_ball_traces,
                           life_seconds=self.life_seconds, arena=self.arena)


# ------------------------------------------------------------------------ demonstrations
def observe_two_gap_demonstration(seed: int, paper_cfg: Any, *, max_bearing: float = 1.2,
                                  **turn: float) -> Any:
    """One :class:`TwoGapDemonstrator` episode, observed as the paper experiment observes.

    The scenario (demonstrator, ball, the imitator's vantage point) is the paper
    experiment's, redrawn until the platform's bearing from the ball, seen in the direction
    the demonstrator comes from, is within ``max_bearing`` rad, so that turning away from
    the platform by :class:`TurnHeld`'s angle does not wrap round. Then the same loop as
    :func:`sporadic.experiments.paper.observe_demonstration` (the imitator turns to keep the
    demonstrator in view, observes with noise, stops at the delivery).

    Returns
    -------
    sporadic.experiments.paper.Demonstration
        With ``variant="two_gaps"``; the true labels include ``"turn_held"``.
    """
    from sporadic.experiments.paper import Demonstration, _scenario, turn_towards
    from sporadic.world import EpisodeRecorder, Observer, ObserverConfig, World

    wcfg = WorldConfig.in_arena(paper_cfg.arena, n_robots=2, n_balls=1)
    world = World(wcfg)
    rng = stream(int(seed), "guided.two_gap_demonstration")
    platform = np.asarray(wcfg.platform_center, dtype=float)
    for _ in range(1000):
        demo_pose, ball, imit_pose = _scenario(paper_cfg, wcfg, rng)
        heading = math.atan2(ball[1] - demo_pose[1], ball[0] - demo_pose[0])
        bearing = math.atan2(platform[1] - ball[1], platform[0] - ball[0]) - heading
        if abs(math.remainder(bearing, 2 * math.pi)) <= max_bearing:
            break
    else:
        raise RuntimeError("no two-gap scenario with the platform ahead; raise max_bearing")
    world.reset(seed=rng, robot_poses=[demo_pose, imit_pose], ball_positions=[ball])
    demo = TwoGapDemonstrator.from_world(world, **turn)
    observer = Observer(target=0, observer=1, config=ObserverConfig(), seed=rng)
    rec = EpisodeRecorder(meta={"seed": int(seed), "variant": "two_gaps"})
    obs = world.perceive(0)
    demo.reset(obs)
    last_seen = None
    delivered = False
    for _ in range(paper_cfg.max_steps):
        cmd = np.zeros((2, 4))
        cmd[:, 2] = 1.0
        cmd[0] = demo.act(obs, world.actuator_values(0))
        label = "" if demo.current_skill == IDLE else demo.current_skill
        me = world.robot_pose(1)
        omega = 1.0 if last_seen is None else turn_towards(me, last_seen)
        cmd[1] = [0.0, omega, 1.0, 0.0]
        report = world.step(cmd)
        rec.record(world, cmd, [label, ""], report=report)
        if observer.observe(world):
            last_seen = observer.episode().pose[-1, :2]
        if report.tipped.any():
            break
        if report.deliveries:
            delivered = True
            break
        obs = world.perceive(0)
    episode = rec.episode()
    return Demonstration("two_gaps", int(seed), episode, observer.episode(),
                         episode.labels[:, 0], delivered)


def recognize_demonstration(imitator: TrainedImitator, demo: Demonstration,
                            paper_cfg: PaperConfig) -> tuple[Any, Any]:
    """RECOGNIZE (viterbi) of a demonstration by the imitator: (Recognition, SubjectiveEpisode)."""
    from sporadic.experiments.paper import prepare_model
    from sporadic.imitation import recognize

    model, sub = prepare_model(imitator, demo, paper_cfg)
    rec = recognize(model, decoding="viterbi", min_gap=paper_cfg.min_gap,
                    min_explained=paper_cfg.min_explained,
                    evidence_reach=paper_cfg.vote_window // 2)  # as the paper experiment
    return rec, sub


# ----------------------------------------------------------------------------- the trial
@dataclass
class Point:
    """One point of a learning curve."""

    seconds: float
    """Exploration spent so far (simulated s)."""
    traces: int
    """Traces recorded so far."""
    success: float
    """Task success over the test episodes after it."""
    measured: bool
    """Whether the success was measured here (else carried over: nothing had changed)."""


def _hint_order(hints: Sequence[Any]) -> list[Any]:
    """Gaps whose goal is a new kind of change first, then the longer ones first."""
    return sorted(hints, key=lambda h: (not h.goal.novel, -(h.link.t_end - h.link.t_start)))


def task_test(agent: Agent, config: GuidedConfig, *, final: bool = False) -> Any:
    """Task-success test episodes: the loop's sequential test, or ``final`` the last one.

    The final test, after learning, runs on fresh starts (not those the loop stopped on)
    and to the end. The peers (:mod:`sporadic.experiments.peers`) are tested with it.
    """
    from sporadic.skills.explore import place_ball_in_view
    from sporadic.strategy.episodes import delivery_trials

    if final:
        n, name, stop = config.n_final, "guided.final_test", None
    else:
        # a sequential test: stop as soon as the failures rule out the success goal
        n, name = config.n_test, "guided.test"
        stop = config.n_test - math.ceil(config.success_goal * config.n_test - 1e-9) + 1
    return delivery_trials(agent, n, seed=stream(config.seed, name),
                           time_limit=config.test_time, reset=place_ball_in_view,
                           stop_after_failures=stop)


def learning_loop(agent: Agent, explorer: Any, learn: Any, integrate: Any,
                  config: GuidedConfig, *, precheck: Any = None,
                  log: Any = None) -> dict[str, Any]:
    """Explore, learn, practise, test -- until the task succeeds or the budget is spent.

    Parameters
    ----------
    agent : Agent
        The imitator (its skill set and strategy grow).
    explorer : GapExplorer or UnguidedExplorer
        ``explorer.run(n)`` explores ``n`` tries.
    learn : callable
        ``learn(traces, errors) -> GapSkillFit or None`` on everything recorded so far.
    integrate : callable
        ``integrate(skill) -> skill id``: the first fit joins the agent's SMDP.
    config : GuidedConfig
        Budget, batch size, practice, tests.
    precheck : callable, optional
        ``precheck(skill, k) -> (passed, seconds)``: the new skill tried at its own goal
        before it joins the SMDP (its time counts as exploration); a skill that fails it is
        not practised or tested (the success is carried over).
    log : logging.Logger, optional
        Progress messages.

    Returns
    -------
    dict
        ``curve`` (list of :class:`Point` as dicts), ``reached`` (bool), ``seconds`` and
        ``traces`` spent until the goal (or until the budget ran out), ``success`` (the
        last measured task success), ``skill`` (the learned skill or None), ``skill_id``
        (its action in the SMDP, or None if it never joined), ``n_fits``, ``n_improving``
        and ``n_events`` (recorded traces during which a ball was delivered: the unguided
        learner's only signal; 0 for the guided explorers, which record no reward).
    """
    from sporadic.skills.explore import place_ball_in_view
    from sporadic.skills.traces import Traces
    from sporadic.strategy.episodes import practice

    if config.test_initial:
        base = task_test(agent, config).rate
        measured = True
    else:
        # the initial skills cannot raise the ball above the platform, which a delivery
        # needs: the success is 0 by construction (tests/experiments/test_guided.py runs it)
        base, measured = 0.0, False
    curve = [Point(0.0, 0, base, measured)]
    seconds, n_traces, parts, errs, n_events = 0.0, 0, [], [], 0
    skill_id, fit, n_fits, reached = None, None, 0, base >= config.success_goal
    k = 0
    while not reached and seconds < config.budget:
        batch = explorer.run(config.tries_per_batch)
        seconds += batch.seconds
        n_traces += batch.n_traces
        if batch.traces is not None:
            parts.append(batch.traces)
            errs.append(batch.errors)
            if batch.errors is not None:
                # unguided: a trace during which a ball was delivered (its error fell to 0)
                off = batch.traces.offsets
                n_events += int(np.count_nonzero(np.minimum.reduceat(batch.errors, off[:-1])
                                                 <= 0.0))
        k += 1
        new = None
        if parts:
            traces = Traces.concatenate(parts)
            errors = None if errs[0] is None else np.concatenate(errs)
            new = learn(traces, errors)
        if new is None or (fit is not None and new.n_improving == fit.n_improving):
            # nothing new to learn from: the skill set and the strategy are as they were
            curve.append(Point(seconds, n_traces, curve[-1].success, False))
            if log:
                log.info("batch %d: %.0f s, %d traces, nothing new to learn", k, seconds,
                         n_traces)
            continue
        fit, n_fits = new, n_fits + 1
        if precheck is not None:
            passed, t = precheck(fit.skill, k)
            seconds += t
            if not passed:
                curve.append(Point(seconds, n_traces, curve[-1].success, False))
                if log:
                    log.info("batch %d: %.0f s, %d traces, %d improving, the skill missed its "
                             "goal", k, seconds, n_traces, fit.n_improving)
                continue
        if skill_id is None:
            skill_id = integrate(fit.skill)
        else:
            agent.skills[skill_id] = fit.skill
        seconds += practice(agent, config.practice_time,
                            seed=stream(config.seed, "guided.practice", k),
                            reset=place_ball_in_view)
        res = task_test(agent, config)
        curve.append(Point(seconds, n_traces, res.rate, True))
        reached = res.rate >= config.success_goal
        if log:
            log.info("batch %d: %.0f s, %d traces, %d improving, success %.2f", k, seconds,
                     n_traces, fit.n_improving, res.rate)
            for ok, t, names in zip(res.success, res.time, res.skills, strict=True):
                if not ok:
                    log.info("  failed test (%.0f s): %s", t, " > ".join(names) or "-")
    return {
        "curve": [dataclasses.asdict(p) for p in curve],
        "reached": bool(reached),
        "seconds": float(seconds),
        "traces": int(n_traces),
        "success": float(([p.success for p in curve if p.measured] or [base])[-1]),
        "skill": None if fit is None else fit.skill,
        "n_fits": n_fits,
        "n_improving": 0 if fit is None else fit.n_improving,
        "n_events": n_events,
        "skill_id": skill_id,
    }


def _imitator(config: GuidedConfig, run: Any) -> Any:
    from sporadic.experiments.paper import train_imitator

    cache = Path(config.cache_dir) if config.cache_dir else run.models_dir
    return with_held_ball_field(train_imitator(config.paper(), cache_dir=cache, log=run.logger))


def _agent(imitator: TrainedImitator, config: GuidedConfig) -> Agent:
    """The imitator as an agent of the delivery task.

    A ball at the edge is neither an end nor a reward in this task (a carried ball crosses
    the edge on its way up), neither in what it does from now on nor in what it did in
    training (every task reward of its training was an edge reward), and the regions learned
    in training stay as they are while it practises (:func:`~sporadic.strategy.to_delivery_task`).
    """
    from sporadic.strategy import to_delivery_task
    from sporadic.strategy.rules import DELIVERY_TASK
    from sporadic.world import World

    k = imitator.knowledge
    skills = [imitator.approach_ball, HoldingApproach.from_arena(config.arena)]
    agent = Agent(World(WorldConfig.in_arena(config.arena)), skills,
                  layer=copy.deepcopy(k.layer), fields=k.fields,
                  skill_timeout=config.paper().skill_timeout,
                  novelty_radius=config.paper().region_radius, novel_regions=True,
                  task=DELIVERY_TASK, seed=stream(config.seed, "guided.agent"))
    to_delivery_task(agent)
    return agent


def _region_vectors(sub: Any, fields: Sequence[str]) -> np.ndarray:
    """The agent's region vectors of a subjective episode (the battery, unseen, as full)."""
    cols = [np.ones(len(sub)) if f == "battery" else sub.field(f) for f in fields]
    return np.column_stack(cols)


def _truth_spans(labels: np.ndarray, name: str) -> tuple[int, int] | None:
    idx = np.flatnonzero(np.asarray(labels) == name)
    return None if idx.size == 0 else (int(idx[0]), int(idx[-1]) + 1)


def _overlap(link: Any, span: tuple[int, int] | None) -> float:
    """Fraction of the true span ``span`` (steps) inside the link's steps."""
    if span is None:
        return 0.0
    inter = max(0, min(link.t_end, span[1]) - max(link.t_start, span[0]))
    return inter / max(1, span[1] - span[0])


def _guided_arm(config: GuidedConfig, run: Any, imitator: TrainedImitator, agent: Agent,
                moved: tuple, log: Any) -> dict[str, Any]:
    from sporadic.experiments.paper import observe_demonstration
    from sporadic.imitation.guided import (
        GapExplorer,
        UnguidedExplorer,
        gap_hints,
        learn_gap_skill,
        learn_unguided_skill,
    )
    from sporadic.skills.explore import place_ball_in_view
    from sporadic.strategy.credit import integrate_skill

    cfg = config.exploration()
    out: dict[str, Any] = {}
    if config.condition == "unguided":
        explorer = UnguidedExplorer(agent, config=cfg, rng=stream(config.seed, "guided.unguided"),
                                    follow_time=config.follow_time, reset=place_ball_in_view)

        def learn(traces: Any, errors: Any) -> Any:
            return learn_unguided_skill(traces, errors, config=cfg, random_state=config.seed)

        def integrate(skill: Any) -> int:
            return agent.add_skill(skill)

        res = learning_loop(agent, explorer, learn, integrate, config, log=log)
        out["goal_dims"] = ""
    else:
        demo = observe_demonstration(imitator, config.seed, "lift", config.paper())
        rec, sub = recognize_demonstration(imitator, demo, config.paper())
        hints = _hint_order(gap_hints(rec, sub, moved=moved))
        if not hints:
            raise RuntimeError(f"seed {config.seed}: RECOGNIZE found no missing link to explore")
        hint = hints[0]
        lift = _truth_spans(demo.labels, "lift_ball")
        out.update({
            "n_links": len(rec.missing_links),
            "goal_dims": ",".join(hint.goal.dims),
            "goal_novel": bool(hint.goal.novel),
            "link_on_lift": _overlap(hint.link, lift),
        })
        path = [agent.skills[b] for b in hint.path] or [agent.skills[0]]
        own = list(agent.skills)  # its own skills, before anything is learned
        explorer = GapExplorer(_exploration_world(agent), path, hint.start, config=cfg,
                               rng=stream(config.seed, "guided.unguided"),
                               reset=place_ball_in_view, candidates=own)
        credit = config.condition == "guided"
        vectors = _region_vectors(sub, agent.fields)

        def learn(traces: Any, errors: Any) -> Any:
            return learn_gap_skill(traces, hint.goal, config=cfg,
                                   min_improvement=config.min_improvement,
                                   goal_error=config.goal_error, random_state=config.seed)

        def integrate(skill: Any) -> int:
            return integrate_skill(agent, skill, hint, rec, credit=credit,
                                   wellbeing=sub.wellbeing, region_vectors=vectors,
                                   weight=config.credit_weight)

        check_world = _exploration_world(agent)

        def precheck(skill: Any, k: int) -> tuple[bool, float]:
            rate, t = check_skill(check_world, path, hint.start, skill, hint.goal,
                                  config.precheck_runs, stream(config.seed, "guided.precheck", k),
                                  goal_error=2 * config.goal_error, reset=place_ball_in_view,
                                  candidates=own)
            return rate > 0.5, t

        res = learning_loop(agent, explorer, learn, integrate, config,
                            precheck=precheck if config.precheck_runs > 0 else None, log=log)
    out.update({
        "reached": res["reached"],
        "seconds_to_goal": res["seconds"] if res["reached"] else None,
        "traces_to_goal": res["traces"] if res["reached"] else None,
        "seconds_censored": min(res["seconds"], config.budget) if not res["reached"]
        else res["seconds"],
        "traces_spent": res["traces"],
        "success": res["success"],
        "n_fits": res["n_fits"],
        "n_improving": res["n_improving"],
        "curve": res["curve"],
    })
    if res["skill_id"] is not None and config.n_final > 0:
        # the loop stops on the first test that reaches the goal: re-measured on fresh
        # starts, so that the reported success is not the lucky draw that stopped it
        final = task_test(agent, config, final=True)
        out["final_success"] = final.rate
        out["final_measured"] = True
    else:
        # no new skill joined: no initial skill raises the ball, the success is 0
        out["final_success"] = 0.0
        out["final_measured"] = False
    out["n_events"] = res["n_events"]
    run.write_json("curve.json", res["curve"])
    if res["skill"] is not None:
        res["skill"].save(run.model_path("learned_skill"))
    if config.video and res["reached"]:
        out["video"] = _video(agent, config, run)
    return out


def _exploration_world(agent: Agent) -> Any:
    """A world like the agent's (exploration runs in its own world, tests in the agent's)."""
    from sporadic.world import World

    return World(agent.world.config)


def _video(agent: Agent, config: GuidedConfig, run: Any) -> str:
    """Film one test episode of the imitator alone after learning; returns the file name."""
    from sporadic.report.videos import running_skill_caption
    from sporadic.skills.explore import place_ball_in_view
    from sporadic.strategy.episodes import delivery_trials
    from sporadic.world import VideoRecorder

    path = run.video_path("delivery")
    with VideoRecorder(agent.world, path, caption=running_skill_caption(agent)) as video:
        res = delivery_trials(agent, 1, seed=stream(config.seed, "guided.video"),
                              time_limit=config.test_time, reset=place_ball_in_view,
                              on_step=lambda w: video.capture())
    run.set_caption(path, f"The imitator alone after guided learning (seed {config.seed}): "
                    f"{' -> '.join(res.skills[0])}; "
                    f"{'delivered' if res.success[0] else 'not delivered'} in "
                    f"{res.time[0]:.1f} s.")
    return path.name


def check_skill(world: Any, path: Sequence[Any], start: Any, skill: Any, goal: Any, n: int,
                seed: Any, *, goal_error: float, reset: Any,
                max_time: float = 15.0,
                candidates: Sequence[Any] | None = None) -> tuple[float, float]:
    """Runs of ``skill`` from its start condition: (fraction that reach its goal, seconds).

    Each run: ``reset(world, rng)``, reach the start condition with the ``path`` skills
    (:func:`~sporadic.imitation.guided.reach_start`, the first skill chosen from
    ``candidates``), run ``skill`` for at most
    ``max_time`` s; it reached its goal if the goal's error fell to ``goal_error`` or
    below. A run whose start was not reached counts as a failure. ``seconds`` is the
    simulated time all of it took.
    """
    from sporadic.imitation.guided import reach_start
    from sporadic.skills.explore import execute

    rng = check_random_state(seed)
    ok, seconds = 0, 0.0
    for _ in range(int(n)):
        reset(world, rng)
        reached, t = reach_start(world, path, start, candidates=candidates)
        seconds += t
        if not reached:
            continue
        ex = execute(world, skill, max_time=max_time, stop_on_done=False)
        seconds += ex.time
        ok += bool(np.min(goal.error(ex.observations)) <= goal_error)
    return ok / max(1, int(n)), seconds


def _explore_subgap(hint: Any, path: Sequence[Any], world: Any, budget: float,
                    config: GuidedConfig, name: str,
                    candidates: Sequence[Any] | None = None) -> dict[str, Any]:
    """Explore one sub-gap until its skill reaches its goal in most checks, or the budget."""
    from sporadic.imitation.guided import GapExplorer, learn_gap_skill
    from sporadic.skills.explore import place_ball_in_view
    from sporadic.skills.traces import Traces

    cfg = config.exploration()
    explorer = GapExplorer(world, path, hint.start, config=cfg,
                           rng=stream(config.seed, name),
                           reset=place_ball_in_view, candidates=candidates)
    parts, seconds, fit, rate, k = [], 0.0, None, 0.0, 0
    while seconds < budget:
        batch = explorer.run(config.tries_per_batch)
        seconds += batch.seconds
        k += 1
        if batch.traces is not None:
            parts.append(batch.traces)
        if not parts:
            continue
        new = learn_gap_skill(Traces.concatenate(parts), hint.goal, config=cfg,
                              name=f"learned_{'_'.join(hint.goal.dims)}",
                              min_improvement=config.min_improvement,
                              goal_error=config.goal_error, random_state=config.seed)
        if new is None:
            continue
        fit = new
        rate, _ = check_skill(world, path, hint.start, fit.skill, hint.goal,
                              config.skill_checks, stream(config.seed, name, k),
                              goal_error=2 * config.goal_error, reset=place_ball_in_view,
                              candidates=candidates)
        if rate >= 0.6:
            break
    return {"seconds": seconds, "traces": sum(p.n_traces for p in parts),
            "skill": None if fit is None else fit.skill, "check": rate}


def _two_gaps_arm(config: GuidedConfig, imitator: TrainedImitator, agent: Agent, moved: tuple,
                  log: Any) -> dict[str, Any]:
    from sporadic.imitation.guided import gap_hints

    demo = observe_two_gap_demonstration(config.seed, config.paper())
    rec, sub = recognize_demonstration(imitator, demo, config.paper())
    hints = gap_hints(rec, sub, subgaps=True, moved=moved, epsilon=config.subgap_epsilon,
                      min_len=config.subgap_min_len)
    lift_span = _truth_spans(demo.labels, "lift_ball")
    turn_span = _truth_spans(demo.labels, "turn_held")
    first = next((h for h in hints if h.goal.novel), None)
    second = None
    if first is not None:
        second = next((h for h in hints if h.parent == first.parent
                       and h.link.t_start >= first.link.t_end
                       and "theta_z" in h.goal.dims), None)
    out: dict[str, Any] = {
        "n_links": len(rec.missing_links),
        "n_subgaps": sum(1 for h in hints if first is not None and h.parent == first.parent),
        "lift_overlap": 0.0 if first is None else _overlap(first.link, lift_span),
        "turn_overlap": 0.0 if second is None else _overlap(second.link, turn_span),
    }
    out["two_gaps_found"] = bool(out["lift_overlap"] >= 0.5 and out["turn_overlap"] >= 0.5)
    out["subgap_goals"] = ";".join(",".join(h.goal.dims) for h in hints
                                   if first is not None and h.parent == first.parent)
    path = [agent.skills[b] for b in (first.path if first else ())] or [agent.skills[0]]
    own = list(agent.skills)
    world = _exploration_world(agent)
    budget = 0.5 * config.budget
    learned = []
    for name, hint, extra in (("gap1", first, []), ("gap2", second, None)):
        if hint is None or (extra is None and not learned):
            out.update({f"{name}_learned": False, f"{name}_check": 0.0,
                        f"{name}_seconds": None, f"{name}_traces": 0})
            continue
        p = path + (extra if extra is not None else [learned[-1]])
        # the first skill to reach the start is chosen from the own skills and those
        # learned so far (the second gap begins where the learned lift ends)
        res = _explore_subgap(hint, p, world, budget, config, name=f"guided.{name}",
                              candidates=[*own, *learned])
        ok = res["skill"] is not None and res["check"] >= 0.6
        out.update({f"{name}_learned": ok, f"{name}_check": res["check"],
                    f"{name}_seconds": res["seconds"], f"{name}_traces": res["traces"]})
        if log:
            log.info("%s (%s): %.0f s, %d traces, skill check %.2f", name,
                     ",".join(hint.goal.dims), res["seconds"], res["traces"], res["check"])
        if res["skill"] is None:
            break
        learned.append(res["skill"])
    out["both_explored"] = bool(out.get("gap1_learned") and out.get("gap2_learned"))
    return out


@register("guided", config=GuidedConfig,
          conditions={c: {"condition": c} for c in CONDITIONS})
def guided_trial(config: GuidedConfig, run: Any) -> dict[str, Any]:
    """Guided exploration of RECOGNIZE's missing links against unguided exploration.

    One condition for one seed: the imitator explores (guided by the hints of one observed
    demonstration, or not), learns the missing skill, practises and is tested until its
    task success reaches ``success_goal`` or ``budget`` simulated seconds of exploration are
    spent; ``two_gaps`` looks for and explores both sub-gaps of a lift-and-turn. Writes
    ``curve.json`` (the learning curve), the learned skill and, with ``video``, a video of
    one delivery.
    """
    from sporadic.imitation.guided import own_moved_dimensions
    from sporadic.skills.explore import place_ball_in_view

    if config.condition not in CONDITIONS:
        raise ValueError(f"condition must be one of {CONDITIONS}; got {config.condition!r}")
    t0 = time.perf_counter()
    imitator = _imitator(config, run)
    agent = _agent(imitator, config)
    moved = own_moved_dimensions(agent, config.own_time,
                                 seed=stream(config.imitator_seed, "imitator.own_moves"),
                                 reset=place_ball_in_view)
    run.logger.info("own skills move %s", ", ".join(moved))
    if config.condition == "two_gaps":
        out = _two_gaps_arm(config, imitator, agent, moved, run.logger)
    else:
        out = _guided_arm(config, run, imitator, agent, moved, run.logger)
    out["condition_name"] = config.condition
    out["own_moved"] = ",".join(moved)
    out["wall_s"] = round(time.perf_counter() - t0, 1)
    return out
