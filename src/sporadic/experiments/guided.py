r"""Beyond the paper: close the loop with guided exploration and measure the saving (issue 6).

One trial, for one seed and one condition:

1. **The imitator** is the paper experiment's (:func:`sporadic.experiments.paper.train_imitator`:
   learned approach ball, approach goal, no lift; its strategy from its own life; its votes),
   trained once per budget and cached (``cache_dir``); every trial starts from the same
   trained robot. Its approach goal is :class:`HoldingApproach`: the paper's
   :class:`~sporadic.experiments.paper.PlatformApproach` when nothing is held (it ends at the
   platform's edge with the gripper at rest), and the demonstrator's
   :class:`~sporadic.skills.ApproachGoal` -- carry the held ball onto the platform and
   release it -- when a ball is held up (DESIGN.md Sec. 3: the imitator *has* approach
   goal; it never held a ball before, so the difference never showed).
2. **The demonstration** (:func:`sporadic.experiments.paper.observe_demonstration`, the
   ``lift`` variant; :class:`TwoGapDemonstrator` for ``two_gaps``) is observed and
   recognised (RECOGNIZE, the ``viterbi`` decoder). :math:`\Psi` gives the hints
   (:func:`sporadic.imitation.guided.gap_hints`); the gaps whose goal involves a perception
   field the imitator's own skills never move are explored first (for the lift: ``h_b``).
3. **The loop** (:func:`learning_loop`): explore a batch of ``tries_per_batch`` tries,
   learn, and -- whenever the skill set changed -- practise for ``practice_time`` simulated
   seconds (the agent's own exploration rule, learning) and test the task success over
   ``n_test`` episodes (ball onto the platform from the imitator's usual starts, full skill
   set and strategy, no exploration, no learning); repeat until the success reaches
   ``success_goal`` or ``budget`` simulated seconds of exploration are spent. Exploration
   spent counts every simulated second of exploring (reaching starts, resting, acting) and
   of practice, and every recorded trace. While the skill set has not changed the success
   is not re-measured (nothing that decides it changed).

Conditions (:data:`CONDITIONS`): ``guided`` (hints, :math:`\Gamma` credited),
``guided_no_credit`` (the ablation), ``unguided`` (no hints: tries start along its own
strategy's trajectories and only a delivery tells good from bad), ``two_gaps`` (the
demonstrator also turns in place with the ball held up; both sub-gaps are looked for and
explored, and each learned skill is checked at its own goal).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from sporadic.experiments.paper import PlatformApproach
from sporadic.imitation.guided import GapExplorationConfig
from sporadic.skills.handcrafted import IDLE, LIFT_COMMAND, ApproachGoal, ScriptedDemonstrator
from sporadic.world import CONTROL_DT, Observation
from sporadic.world._mjcf import PLATFORM_HEIGHT

__all__ = [
    "CONDITIONS",
    "HoldingApproach",
    "TurnHeld",
    "TwoGapDemonstrator",
]

CONDITIONS = ("guided", "guided_no_credit", "unguided", "two_gaps")
"""The experiment's conditions (arms of the sweep)."""


class HoldingApproach(PlatformApproach):
    """The imitator's approach goal: carry a held ball onto the platform, else go to its edge.

    At :meth:`start`, with a ball held up (``h_b`` at least half the platform's height) it
    runs as the demonstrator's :class:`~sporadic.skills.ApproachGoal` (stage, align, creep
    in, release over the platform, back off, lower); otherwise as the paper experiment's
    :class:`~sporadic.experiments.paper.PlatformApproach` (the same approach with the
    gripper at rest, ending at the platform's edge). Same name and error function
    (approach goal) in both cases.
    """

    name = "approach_goal"

    def start(self, obs: Observation | None) -> None:
        """Choose the mode from the gripper's load, then start."""
        super().start(obs)
        self.holding = obs is not None and obs.h_b >= 0.5 * PLATFORM_HEIGHT

    def act(self, obs: Observation, actuators: np.ndarray) -> np.ndarray:
        """Command (4,) of the current phase."""
        if self.holding:
            return ApproachGoal.act(self, obs, actuators)
        return super().act(obs, actuators)

    def done(self, obs: Observation) -> bool:
        """Released and backed off, the ball lost, at the edge (empty), or timed out."""
        if self.holding:
            return ApproachGoal.done(self, obs)
        return super().done(obs)


class TurnHeld:
    """Turn in place with the ball held up, away from the platform (the second unknown skill).

    Turns at ``rate`` rad/s in the direction that increases ``|theta_z|`` (the platform's
    bearing) by ``angle`` rad, paddles closed and the lift at
    :data:`~sporadic.skills.handcrafted.LIFT_COMMAND`. Its error is the bearing still to
    turn.
    """

    name = "turn_held"

    def __init__(self, angle: float = 1.5, rate: float = 1.0, speed: float = 0.0) -> None:
        if not (0 < angle < math.pi and rate > 0):
            raise ValueError(f"angle must be in (0, pi) and rate > 0; got {angle}, {rate}")
        self.angle = angle
        self.rate = rate
        self.speed = speed
        self.start(None)

    def start(self, obs: Observation | None) -> None:
        """Fix the direction and the target bearing."""
        self.steps = 0
        self.succeeded = False
        theta = 0.0 if obs is None else float(obs.theta_z)
        self.direction = -1.0 if theta >= 0 else 1.0
        self.target = theta - self.direction * self.angle
        self.n_steps = int(round(self.angle / self.rate / CONTROL_DT))

    def error(self, obs: Observation) -> float:
        """Bearing (rad) still to turn."""
        return abs(math.remainder(float(obs.theta_z) - self.target, 2 * math.pi))

    def act(self, obs: Observation, actuators: np.ndarray) -> np.ndarray:
        """Turn on the spot, holding the ball up."""
        self.steps += 1
        return np.array([self.speed, self.direction * self.rate, 0.0, LIFT_COMMAND])

    def done(self, obs: Observation) -> bool:
        """After the planned number of steps (``succeeded``)."""
        if self.steps >= self.n_steps:
            self.succeeded = True
        return self.succeeded


class TwoGapDemonstrator(ScriptedDemonstrator):
    """Approach ball -> lift ball -> turn held -> approach goal: two things the imitator cannot.

    :class:`~sporadic.skills.ScriptedDemonstrator` with :class:`TurnHeld` between the lift
    and the approach goal (a manoeuvre the imitator never uses: it turns *away* from the
    platform with the ball up, which none of its skills' errors explains). Built from the
    handcrafted skills; :attr:`current_skill` labels every step.
    """

    labels = ("approach_ball", "lift_ball", "turn_held", "approach_goal", IDLE)
    """Skill labels, in task order."""

    def __init__(self, *args: Any, angle: float = 1.5, rate: float = 1.0, speed: float = 0.0,
                 **kwargs: Any) -> None:
        self._turn = TurnHeld(angle=angle, rate=rate, speed=speed)
        super().__init__(*args, **kwargs)
        self.skills["turn_held"] = self._turn

    @classmethod
    def from_world(cls, world: Any, **kwargs: Any) -> TwoGapDemonstrator:
        """A demonstrator with ``world``'s map (platform, charger)."""
        cfg = world.config
        return cls(cfg.platform_center, cfg.charger_center, cfg.platform_size, **kwargs)

    def _transition(self, obs: Observation) -> None:
        name = self.current_skill
        if name not in ("lift_ball", "turn_held"):
            super()._transition(obs)
            return
        skill = self.skills[name]
        if not skill.done(obs):
            return
        if name == "lift_ball":
            self._switch("turn_held" if skill.succeeded else "approach_ball", obs)
        else:
            self._switch("approach_goal", obs)


# ----------------------------------------------------------------------------- the imitator
HELD_FIELD = "h_b"
"""The field added to the imitator's region vector (see :func:`with_held_ball_field`)."""


def with_held_ball_field(imitator: Any, *, name: str = HELD_FIELD, value: float = 0.0) -> Any:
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
    delta_low: tuple[float, float, float, float] = (-0.04, -0.12, -0.5, -0.04)
    """Lowest per-step change of (v, omega, paddle, lift) of a random action."""
    delta_high: tuple[float, float, float, float] = (0.04, 0.12, 0.5, 0.04)
    """Highest per-step change of (v, omega, paddle, lift) of a random action."""
    hold: tuple[float, float] = (1.0, 4.0)
    """Range (s) an action is held."""
    actions_per_try: int = 3
    """Random actions chained in one try."""
    tries_per_episode: int = 8
    """Tries before the world is reset."""
    rest_time: float = 0.5
    """Seconds with the gripper at rest between tries."""
    reach_time: float = 20.0
    """Simulated seconds a skill may run to reach the start condition."""
    follow_time: tuple[float, float] = (0.0, 30.0)
    """Unguided: range (s) the own strategy is followed before a try."""
    min_improvement: float = 0.1
    """Goal-error decrease a trace must reach to be kept (a tenth of the gap)."""
    goal_error: float = 0.1
    """Goal error at which a learned skill is done."""
    subgap_epsilon: float = 0.1
    """Two gaps: allowed fraction of off-type steps in a homogeneous run."""
    subgap_min_len: int = 3
    """Two gaps: shortest homogeneous run (steps)."""
    skill_checks: int = 5
    """Two gaps: runs of each learned sub-gap skill from its start condition."""
    video: bool = False
    """Write a video of one test episode after learning (guided conditions)."""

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
                           life_seconds=self.life_seconds)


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
    from sporadic.experiments.paper import Demonstration, _scenario
    from sporadic.world import EpisodeRecorder, Observer, ObserverConfig, World, WorldConfig

    wcfg = WorldConfig(n_robots=2, n_balls=1)
    world = World(wcfg)
    rng = np.random.default_rng([int(seed), 2])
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
        if last_seen is None:
            omega = 1.0
        else:
            b = math.remainder(
                math.atan2(last_seen[1] - me[1], last_seen[0] - me[0]) - me[2], 2 * math.pi)
            omega = float(np.clip(3.0 * b, -2.0, 2.0))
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


def recognize_demonstration(imitator: Any, demo: Any, paper_cfg: Any) -> tuple[Any, Any]:
    """RECOGNIZE (viterbi) of a demonstration by the imitator: (Recognition, SubjectiveEpisode)."""
    from sporadic.experiments.paper import prepare_model
    from sporadic.imitation import recognize

    model, sub = prepare_model(imitator, demo, paper_cfg)
    rec = recognize(model, decoding="viterbi", min_gap=paper_cfg.min_gap,
                    min_explained=paper_cfg.min_explained)
    return rec, sub
