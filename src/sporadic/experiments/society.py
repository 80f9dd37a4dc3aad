"""A society of robots: many learners in one arena, imitating each other sporadically (issue 14).

One run is one society for one seed and one arm (:data:`ARMS`):

* ``society`` -- the learners watch the others; hints from what they see are explored;
* ``alone`` -- observation off: the same robots live on their own task reward only, and
  explore in bouts without hints (the guided experiment's unguided learner in life:
  random held actions from wherever they are, learned from their own deliveries);
* ``teacher_leaves`` -- as ``society``, but the teachers leave the arena after
  ``leave_after`` of their deliveries were seen by someone.

Robots: ``n_teachers`` teachers (:class:`~sporadic.society.Teacher`) and the others
learners (:class:`~sporadic.society.Learner`), each a copy of the guided experiment's
trained imitator (:func:`sporadic.experiments.paper.train_imitator` with the held-ball
field, :func:`sporadic.experiments.guided.with_held_ball_field`; approach goal
:class:`~sporadic.skills.HoldingApproach`), trained once per budget and cached
(``cache_dir``), its approach ball searching while no ball is in view. Start poses are
random over the field.

The diffusion curve f(t): every ``test_every`` simulated s (outside the society's time),
each learner that has acquired a skill is tested alone (:func:`standalone_test`: a copy of
its skills and strategy in a fresh one-robot world, ``test_starts`` starts with a ball in
view, ``test_time`` s each, no exploration, no learning); it passes with at least
``test_pass`` deliveries. A learner without an acquired skill fails by construction (none
of its initial skills raises a ball, which a delivery needs) and is not run.

Run directory: ``models/checkpoint.pkl`` (the whole society and the curve so far) every
``checkpoint_every`` simulated s; a run started again in the same directory with the same
config resumes from it. ``metrics.json``, ``provenance.json``, ``sightings.json``,
``diffusion.json``, the figure ``figures/diffusion.png`` and, with ``video``, the overview
video of the first ``video_seconds`` with lift-capable robots tinted.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, Literal

import numpy as np

from sporadic.experiments.limits import Limits, at_least, check_limits, greater_than, in_range
from sporadic.experiments.registry import register

__all__ = ["ARMS", "SocietyConfig", "build_society", "society_run", "standalone_test",
           "summarize_society"]

ARMS = ("society", "alone", "teacher_leaves")
"""The experiment's arms."""


@dataclass(frozen=True)
class SocietyConfig:
    """One society (small defaults; the issue's measurement is 10 robots for 4 hours).

    The arena's options (``back_off``, ``learner_unstick``, ``teacher_yield``,
    ``charger_radius``, ``charger_unstick``, ``forget``) and the bout cadence
    ``bout_every`` are on by default since session 9, and the paddles pass through other
    robots (``paddles_hit_robots``). They were chosen on development seed 0
    only (docs/results.md, "A society", sessions 6-8): without them the teacher delivered one
    ball in half an hour, pressed into a crowd of learners at the platform, and by 7,200 s
    seven of ten robots had run their batteries empty queueing at the one-robot charging
    spot. Set each to its "off" value (0, False; forget 10, bout_every 20) for the society
    of sessions 5-6.
    """

    seed: int = 0
    """Seed of the society: start poses, every robot's randomness, observation noise."""
    arm: Literal["society", "alone", "teacher_leaves"] = "society"
    """Which arm (see :data:`ARMS`)."""
    n_robots: int = 10
    """Robots in the arena."""
    n_balls: int = 0
    """Balls (0: half the robots, rounded up)."""
    n_teachers: int = 1
    """Robots that start with a lift."""
    horizon: float = 3600.0
    """Simulated seconds to live."""
    checkpoint_every: float = 900.0
    """Simulated seconds between checkpoints."""
    test_every: float = 900.0
    """Simulated seconds between the standalone tests of the diffusion curve."""
    test_starts: int = 10
    """Starts (a ball in view) of one standalone test."""
    test_time: float = 60.0
    """Simulated seconds of one start of the standalone test."""
    test_pass: int = 8
    """Deliveries of ``test_starts`` that pass the test."""
    leave_after: int = 5
    """``teacher_leaves``: seen teacher deliveries after which the teachers leave."""
    imitator_seed: int = 0
    """Seed of the learners' training (one trained imitator serves every learner)."""
    approach_ball_traces: int = 1000
    """Exploration traces of the learners' approach ball (their training)."""
    life_seconds: float = 1500.0
    """Simulated seconds the learners' kind lived alone to learn its strategy."""
    cache_dir: str = ""
    """Directory of trained imitators ("" = the run directory's ``models/``)."""
    own_time: float = 120.0
    """Simulated seconds of a learner's own runs watched to find the fields its skills move."""
    tries_per_bout: int = 8
    """Tries per bout of guided exploration."""
    bout_every: float = 2.0
    """Simulated seconds of ordinary living between two bouts."""
    explore_budget: float = 3600.0
    """Simulated seconds of exploration after which a learner gives a gap up."""
    give_up_after: int = 3
    """Bouts in a row without reaching a hint's start after which a learner gives that
    gap's hints up (:attr:`~sporadic.society.LearnerSettings.give_up_after`; 0: never)."""
    min_rise: float = 0.1
    """Rise of a seen robot's well-being that makes a window worth imitating."""
    back_off: float = 3.0
    """Seconds a learner reverses after its approach goal ended at the platform's edge
    (0: it stays there; :attr:`~sporadic.society.LearnerSettings.back_off`)."""
    learner_unstick: bool = True
    """Wrap the learners' skills in the stall reflex of robots living alone
    (:class:`~sporadic.skills.Unstick`: back off when driving without moving) in the
    society (False: their trained skills as they are)."""
    teacher_free_face: bool = False
    """The teacher delivers at the platform's free face nearest to it
    (:class:`~sporadic.society.FreeFaceGoal`; False: the face it is on the side of)."""
    teacher_yield: float = 3.0
    """Seconds a teacher pushes without moving before it yields (backs off and waits; 0:
    it pushes on; :class:`~sporadic.society.Teacher`'s ``yield_after``)."""
    charger_radius: float = 1.0
    """Radius (m) of the charging spot, a pad several robots charge on at once; the chargers
    of teachers and learners stop 0.15 m inside its rim (0: the world's 0.4 m spot, one
    robot at a time, whose crowd let batteries run empty within two hours at N = 10)."""
    charger_unstick: bool = True
    """Wrap the teachers' and learners' charger approach in the stall reflex
    (:class:`~sporadic.skills.Unstick`; a jammed robot backs off and tries again)."""
    wall_delay: float = 60.0
    """Seconds a ball stays at a wall before the arena puts it back on free floor
    (:attr:`~sporadic.society.ArenaConfig.wall_delay`; 0: never; since session 10)."""
    rescue_after: float = 120.0
    """Seconds a robot tries to move without moving before the arena sets it down nearby
    (:attr:`~sporadic.society.ArenaConfig.rescue_after`, counted in ``rescued``; 0: never;
    since session 10)."""
    unstick_peel: bool = True
    """The stall reflexes (``learner_unstick``, ``charger_unstick``) back off forwards too,
    every third and fourth time (:class:`~sporadic.skills.Unstick`'s ``peel``; since session
    10: a robot along a wall reversed into it again and again; False: reversing only)."""
    paddles_hit_robots: bool = False
    """Whether the gripper paddles collide with other robots
    (:attr:`~sporadic.world.WorldConfig.paddles_hit_robots`). Off by default since session 9:
    on seed 100 robots hooked their open paddles into each other and stayed locked for
    over an hour (the teacher and a learner on the way to the pad; two learners through
    their whole exploration budget)."""
    forget: float = 30.0
    """Seconds out of sight after which a sighting window ends
    (:attr:`~sporadic.society.SightConfig.forget`)."""
    new_skill_clock: bool = True
    """The learners' optimism for an untried skill decays with the time since that skill
    was added, not with their age (:attr:`~sporadic.strategy.ExplorationRule.new_skill_clock`;
    on since session 10: on development seed 100 a lift learned after hours of life was
    never chosen after approach ball, the habit's values deciding; False: the agent's clock)."""
    new_skill_reopens: bool = True
    """With ``new_skill_clock``, the skills they began with take their optimism from the
    newest skill's clock too (:attr:`~sporadic.strategy.ExplorationRule.new_skill_reopens`;
    since session 11: on reported seed 105 learner 4's lift raised the ball in its mouth out
    of view, and in that state its approach goal, which carries a held ball onto the
    platform, had never been tried in life: 0/10 standalone; False: their own clocks)."""
    video: bool = False
    """Write the overview video of the first ``video_seconds``."""
    video_seconds: float = 60.0
    """Length (simulated s) of the video."""

    LIMITS: ClassVar[Limits] = {
        "seed": at_least(0), "n_robots": at_least(2), "n_balls": at_least(0),
        "n_teachers": at_least(1), "horizon": greater_than(0),
        "checkpoint_every": greater_than(0), "test_every": greater_than(0),
        "test_starts": at_least(1), "test_time": greater_than(0), "test_pass": at_least(0),
        "leave_after": at_least(1), "imitator_seed": at_least(0),
        "approach_ball_traces": at_least(1), "life_seconds": greater_than(0),
        "own_time": greater_than(0), "tries_per_bout": at_least(1),
        "bout_every": greater_than(0), "explore_budget": greater_than(0),
        "min_rise": in_range(0, 1, low_open=True), "video_seconds": greater_than(0),
        "back_off": at_least(0), "give_up_after": at_least(0),
        "teacher_yield": at_least(0),
        "charger_radius": at_least(0), "forget": greater_than(0),
        "wall_delay": at_least(0), "rescue_after": at_least(0),
    }

    def __post_init__(self) -> None:
        check_limits(self)
        if self.arm not in ARMS:
            raise ValueError(f"arm must be one of {ARMS}; got {self.arm!r}")
        if not 2 <= self.n_robots or not 1 <= self.n_teachers < self.n_robots:
            raise ValueError(f"need n_robots >= 2 and 1 <= n_teachers < n_robots; got "
                             f"{self.n_robots}, {self.n_teachers}")
        if self.horizon <= 0 or self.checkpoint_every <= 0 or self.test_every <= 0:
            raise ValueError("horizon, checkpoint_every and test_every must be > 0 s")
        if not 0 <= self.test_pass <= self.test_starts:
            raise ValueError(f"test_pass must be in [0, test_starts]; got {self.test_pass}")

    @property
    def balls(self) -> int:
        """The number of balls."""
        return self.n_balls or -(-self.n_robots // 2)

    def paper(self) -> Any:
        """The paper experiment's config of the learners' training."""
        from sporadic.experiments.paper import PaperConfig

        return PaperConfig(imitator_seed=self.imitator_seed,
                           approach_ball_traces=self.approach_ball_traces,
                           life_seconds=self.life_seconds)


# ------------------------------------------------------------------------------ building
@dataclass
class _Kind:
    imitator: Any
    skills: list
    moved: tuple[str, ...]


def _kind(config: SocietyConfig, cache: Path, log: Any = None) -> _Kind:
    from sporadic.experiments.guided import with_held_ball_field
    from sporadic.experiments.paper import train_imitator
    from sporadic.imitation.guided import own_moved_dimensions
    from sporadic.skills import SearchFirst
    from sporadic.skills.explore import place_ball_in_view
    from sporadic.skills.handcrafted import HoldingApproach
    from sporadic.strategy import Agent
    from sporadic.world import World

    imi = with_held_ball_field(train_imitator(config.paper(), cache_dir=cache, log=log))
    skills = [SearchFirst(imi.approach_ball), HoldingApproach()]
    k = imi.knowledge
    alone = Agent(World(), copy.deepcopy(skills), layer=copy.deepcopy(k.layer), fields=k.fields,
                  skill_timeout=config.paper().skill_timeout,
                  novelty_radius=config.paper().region_radius, novel_regions=True, seed=0)
    moved = own_moved_dimensions(alone, config.own_time,
                                 seed=np.random.default_rng([config.imitator_seed, 11]),
                                 reset=place_ball_in_view)
    return _Kind(imi, skills, tuple(moved))


def build_society(config: SocietyConfig, kind: _Kind) -> Any:
    """The arena with its robots at random start poses, ready to live."""
    from sporadic.society import (
        LIFE_TASK,
        ArenaConfig,
        Learner,
        LearnerSettings,
        LifeConfig,
        SightConfig,
        Society,
        Teacher,
        life_rewards,
    )
    from sporadic.strategy import Agent, ExplorationRule
    from sporadic.world import World, WorldConfig

    wc = WorldConfig(n_robots=config.n_robots, n_balls=config.balls,
                     paddles_hit_robots=config.paddles_hit_robots)
    if config.charger_radius > 0:
        wc = dataclasses.replace(wc, charger_radius=config.charger_radius)
    world = World(wc)
    ss = np.random.SeedSequence([config.seed, 1400])
    s_start, s_robots = ss.spawn(2)
    world.reset(seed=np.random.default_rng(s_start))
    k = kind.imitator.knowledge
    pc = config.paper()
    settings = LearnerSettings(tries_per_bout=config.tries_per_bout,
                               bout_every=config.bout_every,
                               explore_budget=config.explore_budget,
                               unguided=config.arm == "alone", back_off=config.back_off,
                               give_up_after=config.give_up_after)
    from sporadic.skills import Unstick
    from sporadic.skills.charger import ApproachCharger

    peel = config.unstick_peel
    skills = ([Unstick(sk, peel=peel) for sk in kind.skills] if config.learner_unstick
              else kind.skills)
    a = world.config.arena
    dock = max(0.15, config.charger_radius - 0.15)  # the spot's own 0.15 without a pad

    def charger() -> Any:
        """Every robot's charger approach, on the pad and with the stall reflex as asked.

        None: the robots' own default (the one-robot spot).
        """
        if not (config.charger_radius > 0 or config.charger_unstick):
            return None
        c = ApproachCharger(dock_radius=dock, platform_center=a.platform_center,
                            charger_center=a.charger_center, platform_size=a.platform_size)
        return Unstick(c, peel=peel) if config.charger_unstick else c

    robots: list = []
    for i, s in enumerate(s_robots.spawn(config.n_robots)):
        if i < config.n_teachers:
            rng = (np.random.default_rng(s.spawn(1)[0]) if config.teacher_yield > 0
                   else None)
            robots.append(Teacher(world, i, yield_after=config.teacher_yield, rng=rng,
                                  free_face=config.teacher_free_face, charger=charger()))
            continue
        a_seed, l_seed = s.spawn(2)
        agent = Agent(world, copy.deepcopy(skills), robot=i, layer=copy.deepcopy(k.layer),
                      fields=k.fields, skill_timeout=pc.skill_timeout,
                      novelty_radius=pc.region_radius, novel_regions=True,
                      seed=np.random.default_rng(a_seed), task=LIFE_TASK,
                      rewards=life_rewards(settings), record_steps=False,
                      exploration=ExplorationRule(new_skill_clock=config.new_skill_clock,
                                                  new_skill_reopens=config.new_skill_reopens))
        agent.age = float(kind.imitator.stats.get("life_sim_s", 0.0))  # it lives on
        robots.append(Learner(agent, k, settings, np.random.default_rng(l_seed),
                              seed=config.seed * 1000 + i, charger=charger()))
    life = LifeConfig(observe=config.arm != "alone",
                      leave_after=config.leave_after if config.arm == "teacher_leaves" else 0,
                      sight=SightConfig(min_rise=config.min_rise, forget=config.forget),
                      arena=ArenaConfig(wall_delay=config.wall_delay,
                                        rescue_after=config.rescue_after))
    return Society(world, robots, life, seed=config.seed, moved=kind.moved)


# ------------------------------------------------------------------------- the standalone test
def standalone_test(learner: Any, config: SocietyConfig, t: float) -> dict[str, Any]:
    """A copy of ``learner``'s knowledge alone in a fresh world: deliveries of the test starts."""
    from sporadic.skills.explore import place_ball_in_view
    from sporadic.strategy import Agent, delivery_trials
    from sporadic.world import World

    a = learner.agent
    if learner.skill_id is None:
        return {"robot": learner.robot, "time": t, "tested": False, "deliveries": 0,
                "passed": False}
    copy_ = Agent(World(), copy.deepcopy(a.skills), layer=copy.deepcopy(a.layer),
                  fields=a.fields, skill_timeout=a.skill_timeout, novel_regions=True,
                  seed=np.random.default_rng([config.seed, 77, learner.robot, int(t)]))
    res = delivery_trials(copy_, config.test_starts,
                          seed=np.random.default_rng([config.seed, 78, learner.robot, int(t)]),
                          time_limit=config.test_time, reset=place_ball_in_view)
    n = int(res.success.sum())
    return {"robot": learner.robot, "time": t, "tested": True, "deliveries": n,
            "passed": n >= config.test_pass, "depth": learner.depth}


def _diffusion_point(soc: Any, config: SocietyConfig) -> dict[str, Any]:
    t = round(soc.time, 6)
    rows = [standalone_test(r, config, t) for r in soc.learners()]
    n = len(rows)
    return {"time": t, "f": sum(r["passed"] for r in rows) / max(1, n),
            "passed": [r["robot"] for r in rows if r["passed"]], "rows": rows}


# ------------------------------------------------------------------------------ the run
def _first_time(curve: list[dict], need: float) -> float | None:
    for p in curve:
        if p["f"] >= need - 1e-9:
            return p["time"]
    return None


SEEN_BINS = ((0.0, 0.5), (0.5, 0.8), (0.8, 1.0))
"""Bins of a recognised window's seen fraction (the last one includes 1)."""


def _by_seen_fraction(sights: list) -> list[dict[str, Any]]:
    """Per bin of seen fraction: windows, their median score, those with links, lifts seen."""
    rows = []
    for lo, hi in SEEN_BINS:
        inb = [s for s in sights
               if lo <= s.seen_fraction < hi or (hi == 1.0 and s.seen_fraction == 1.0)]
        scores = [s.score for s in inb if s.score is not None and np.isfinite(s.score)]
        rows.append({"seen": [lo, hi], "windows": len(inb),
                     "score_median": float(np.median(scores)) if scores else None,
                     "with_links": sum(1 for s in inb if s.n_links),
                     "lift_seen": sum(1 for s in inb if s.target_lifted),
                     "lift_seen_with_links": sum(1 for s in inb
                                                 if s.target_lifted and s.n_links)})
    return rows


def summarize_society(soc: Any, curve: list[dict], config: SocietyConfig) -> dict[str, Any]:
    """The run's numbers (see docs/results.md for their meaning)."""
    c = soc.c
    n_naive = len(soc.learners())
    hours = c.robot_seconds / 3600.0
    learners = [r.robot for r in soc.learners()]
    lh = float(hours[learners].sum()) or float("nan")
    steps_seen = c.steps_seen
    dur = np.maximum(c.robot_seconds / soc.world.config.control_dt, 1)
    frac = (steps_seen / dur[:, None])[~np.eye(len(dur), dtype=bool)]
    acq = soc.acquisitions
    last = curve[-1] if curve else {"rows": []}
    passed = {r["robot"]: r["passed"] for r in last["rows"]}
    d1 = [passed.get(a.learner, False) for a in acq if a.depth == 1]
    d2 = [passed.get(a.learner, False) for a in acq if a.depth >= 2]
    depth_hist: dict[str, int] = {}
    for a in acq:
        depth_hist[str(a.depth)] = depth_hist.get(str(a.depth), 0) + 1
    sights = soc.sightings
    with_links = [s for s in sights if s.n_links]
    attributed = [a for a in acq if any(sights[k].n_links for k in a.sightings)]
    need8 = (n_naive - 1) / n_naive if n_naive > 1 else 1.0
    return {
        "arm": config.arm,
        "n_robots": config.n_robots,
        "n_naive": n_naive,
        "sim_seconds": round(soc.time, 3),
        "f_end": last.get("f", 0.0),
        "f_t": [[p["time"], p["f"]] for p in curve],
        "t50": _first_time(curve, 0.5),
        "t8of9": _first_time(curve, need8),
        "acquisitions": len(acq),
        "attribution": (len(attributed) / len(acq)) if acq else None,
        "depth_histogram": depth_hist,
        "depth2_success_ratio": ((np.mean(d2) / np.mean(d1)) if d1 and d2 and np.mean(d1) > 0
                                 else None),
        "per_learner_hour": {
            "steps_seen": float(steps_seen[learners].sum() / lh),
            "deliveries_seen": float(c.deliveries_seen[learners].sum() / lh),
            "recognize_calls": float(c.recognize_calls[learners].sum() / lh),
            "missing_links": float(c.missing_links[learners].sum() / lh),
            "false_links": float(c.false_links[learners].sum() / lh),
        },
        "in_view_fraction_mean": float(frac.mean()) if frac.size else 0.0,
        "in_view_fraction_median": float(np.median(frac)) if frac.size else 0.0,
        "recognized_windows": len(sights),
        "windows_with_links": len(with_links),
        "seen_fraction_median": (float(np.median([s.seen_fraction for s in sights]))
                                 if sights else None),
        "recognition_by_seen_fraction": _by_seen_fraction(sights),
        "deliveries": c.deliveries.tolist(),
        "teacher_deliveries_seen": soc.seen_teacher_deliveries,
        "teachers_left_at": soc.left_at,
        "balls_returned": soc.ball_return.n_returned,
        "balls_returned_from_walls": getattr(soc.ball_return, "n_wall_returned", 0),
        "rescued": soc.rescue.n_rescued.tolist(),
        "tipped": c.tipped.tolist(),
        "battery_empty_seconds": (c.battery_empty_steps * soc.world.config.control_dt).tolist(),
        "bouts": [getattr(r, "n_bouts", 0) for r in soc.robots],
        "explore_seconds": [round(getattr(r, "explore_seconds", 0.0), 1) for r in soc.robots],
        "hints_given_up": [len(getattr(r, "given_up", [])) for r in soc.robots],
    }


def _plot(curve: list[dict], config: SocietyConfig, run: Any) -> None:
    from sporadic.report.fig_diffusion import plot_diffusion

    fig = plot_diffusion({config.arm: [curve]}, n_robots=config.n_robots,
                         test_pass=config.test_pass, test_starts=config.test_starts)
    run.save_figure(fig, "diffusion", dpi=120, caption=(
        f"Diffusion f(t), arm {config.arm}, seed {config.seed}, N={config.n_robots}: fraction "
        f"of the initially naive robots whose own skill passes the standalone test "
        f"(>= {config.test_pass} of {config.test_starts} deliveries)."))


def _tint(world: Any, soc: Any) -> None:
    """Colour the chassis of robots that can lift (video only; rgba is not physics)."""
    m = world.model
    for i, r in enumerate(soc.robots):
        if not getattr(r, "can_lift", False):
            continue
        body = m.body(f"robot{i}").id
        for g in np.flatnonzero(m.geom_bodyid == body):
            m.geom_rgba[g, :3] = (0.85, 0.2, 0.85)


def society_run(config: SocietyConfig, run: Any) -> dict[str, Any]:
    """A society of robots imitating each other sporadically while they live (issue 14).

    Resumes from ``models/checkpoint.pkl`` if the directory holds one of the same config
    (the horizon may differ: a resumed run can be extended).
    """
    from sporadic.society import dump_checkpoint, load_checkpoint

    log = run.logger
    ckpt = run.model_path("checkpoint.pkl")
    # the horizon and the video may change between a run and its resumption (to extend it)
    key = {k: v for k, v in dataclasses.asdict(config).items()
           if k not in ("horizon", "video", "video_seconds")}
    cfg_json = json.dumps(key, sort_keys=True, default=str)
    state = None
    if ckpt.is_file():
        try:
            state = load_checkpoint(ckpt.read_bytes())
        except Exception as exc:  # a torn or foreign file: start afresh, say so
            log.warning("checkpoint %s not usable (%s); starting afresh", ckpt, exc)
            state = None
        if state is not None and (not isinstance(state, dict)
                                  or state.get("config") != cfg_json):
            log.warning("checkpoint %s is of another config; starting afresh", ckpt)
            state = None
    if state is None:
        cache = Path(config.cache_dir) if config.cache_dir else run.models_dir
        kind = _kind(config, cache, log)
        soc = build_society(config, kind)
        state = {"config": cfg_json, "society": soc, "curve": [], "wall": 0.0, "resumed": 0}
        log.info("society: %d robots (%d teachers), %d balls, arm %s; own skills move %s",
                 config.n_robots, config.n_teachers, config.balls, config.arm,
                 ",".join(kind.moved))
    else:
        state["resumed"] += 1
        log.info("society: resumed at t=%.0f s from %s", state["society"].time, ckpt)
    soc = state["society"]

    def save() -> None:
        run.write_bytes(ckpt, dump_checkpoint(state))

    video = None
    if config.video and soc.time == 0.0:
        from sporadic.world import VideoRecorder

        video = VideoRecorder(soc.world, run.video_path("overview"))
    dt = soc.world.config.control_dt
    k_ck, k_test = round(config.checkpoint_every / dt), round(config.test_every / dt)
    k_log = round(300.0 / dt)
    t_wall = time.perf_counter()
    # counted in control steps: MuJoCo's time drifts by rounding (1799.9999... s)
    k_end = round(config.horizon / dt)
    while round(soc.time / dt) < k_end:
        soc.step()
        k = round(soc.time / dt)
        if video is not None:
            if soc.time <= config.video_seconds + 1e-9:
                _tint(soc.world, soc)
                video.capture()
            else:
                video.close()
                video = None
        if k % k_test == 0 or k >= k_end:
            if not state["curve"] or state["curve"][-1]["time"] < round(soc.time, 6):
                state["curve"].append(_diffusion_point(soc, config))
                p = state["curve"][-1]
                log.info("t=%.0f s: f=%.2f (%d acquisitions, %d windows recognised)",
                         soc.time, p["f"], len(soc.acquisitions), len(soc.sightings))
        if k % k_log == 0:
            log.info("t=%.0f s: %d windows recognised (%d with missing links), %d bouts, "
                     "%d acquisitions, %d deliveries; wall %s", soc.time, len(soc.sightings),
                     sum(1 for s in soc.sightings if s.n_links),
                     sum(getattr(r, "n_bouts", 0) for r in soc.robots), len(soc.acquisitions),
                     int(soc.c.deliveries.sum()),
                     " ".join(f"{n}={v:.0f}s" for n, v in soc.wall.items()))
        if k % k_ck == 0:
            state["wall"] += time.perf_counter() - t_wall
            t_wall = time.perf_counter()
            save()
    if video is not None:
        video.close()
    state["wall"] += time.perf_counter() - t_wall
    save()
    out = summarize_society(soc, state["curve"], config)
    out["wall_s"] = round(state["wall"], 1)
    out["resumed"] = state["resumed"]
    run.write_json("provenance.json", soc.provenance())
    run.write_json("sightings.json", soc.sighting_rows())
    run.write_json("diffusion.json", state["curve"])
    _plot(state["curve"], config, run)
    if config.video and run.video_path("overview").is_file():
        run.set_caption(run.video_path("overview"), (
            f"The arena from above, first {config.video_seconds:.0f} s of arm {config.arm}, "
            f"seed {config.seed}: {config.n_robots} robots, {config.balls} balls; robots "
            f"that can lift are tinted magenta."))
    return out


register("society", config=SocietyConfig, conditions={a: {"arm": a} for a in ARMS})(society_run)
