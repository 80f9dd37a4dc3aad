r"""What a user would pick instead: deep RL and learning from demonstration on our task (issue 15).

An adapter, not copies of the peers: it runs them on ``sporadic/BallToPlatform-v0`` from
the imitator's situation and tests them with the guided experiment's own test
(:func:`sporadic.experiments.guided.task_test`: 20 fresh starts with a ball in view, 60 s,
ball onto the platform), on the same axis -- simulated seconds of the learner's own
experience.

* **Deep RL** (Stable-Baselines3, the optional ``peers`` extra): PPO with the sparse reward
  and with the env's potential-based shaping, SAC with shaping, default hyperparameters.
  Episodes start as the imitator's do (:class:`ImitatorStart`: a ball in view,
  :func:`~sporadic.skills.explore.place_ball_in_view`) and last 60 s. Evaluated every
  ``eval_every`` steps; the model (and SAC's replay buffer) is saved in the trial's run
  directory after each evaluation, so a stopped trial resumes where it was.
* **BC**: behavioural cloning of the scripted demonstrator, given what our imitator never
  gets -- the demonstrator's own perception and commands (privileged), from ``n_demos``
  delivering episodes; an :class:`~sklearn.neural_network.MLPRegressor` from the env's
  observation vector to the command. Its own experience is 0.
* **BCO(0)** (Torabi et al. 2018, behavioural cloning from observation): an inverse-dynamics
  model :math:`a_t = f(s_t, s_{t+1})` fit on the learner's own exploration (random
  commands held 1-3 s, ``bco_seconds`` simulated s; the action a step shows is the
  actuators' next set point, see :func:`fit_inverse_dynamics`), used to label the one observed
  demonstration our imitator sees (after the perspective transform: the state is the
  paper's o and the ball-in-view flag, all that the demonstration shows), then cloned,
  :math:`\pi(s) \to a`.

A policy enters the test as the agent's only skill (:class:`PolicySkill`): the same
agent loop, episode ends and delivery rule as the guided learner's test.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, Literal

import gymnasium as gym
import numpy as np

from sporadic.experiments import limits as lim
from sporadic.experiments.registry import register
from sporadic.rng import stream
from sporadic.world import ACTUATOR_HIGH, ACTUATOR_LOW, ENV_ID, OBS_FIELDS, Observation
from sporadic.world.envs import OBSERVATION_NAMES

__all__ = [
    "CONDITIONS",
    "DEMO_STATE",
    "GUIDED_SECONDS",
    "PEERS",
    "ImitatorStart",
    "PeersConfig",
    "PolicySkill",
    "clone",
    "demonstrations",
    "env_observation",
    "evaluate",
    "explore_random",
    "fit_inverse_dynamics",
    "idm_features",
    "make_env",
    "peer_trial",
    "load_curves",
    "sb3_policy",
    "seconds_to_goal",
    "state_bounds",
]

GUIDED_SECONDS = 2000.0
"""The guided learner's exploration to 80 % (simulated s; 1,973 s mean of the 17 of 20
seeds that reached it in ``docs/results.md``): BCO's smaller budget."""

CONDITIONS = {
    "ppo_sparse": {"peer": "ppo_sparse"},
    "ppo_shaped": {"peer": "ppo_shaped"},
    "sac_shaped": {"peer": "sac_shaped"},
    "bc1": {"peer": "bc", "n_demos": 1},
    "bc10": {"peer": "bc", "n_demos": 10},
    "bc100": {"peer": "bc", "n_demos": 100},
    "bco1x": {"peer": "bco", "bco_seconds": GUIDED_SECONDS},
    "bco10x": {"peer": "bco", "bco_seconds": 10 * GUIDED_SECONDS},
}
"""The arms of the sweep: condition name -> config overrides."""

PEERS = ("ppo_sparse", "ppo_shaped", "sac_shaped", "bc", "bco")
"""The peers (:attr:`PeersConfig.peer`)."""

DEMO_STATE = (*OBS_FIELDS, "ball_in_view")
"""What an observed demonstration shows, after the perspective transform: BCO's state."""

SB3_HINT = ("Stable-Baselines3 is not installed; install the optional extra: "
            "pip install 'sporadic[peers]' (torch==2.13.0 and stable-baselines3)")


# ----------------------------------------------------------------------------- the env
class ImitatorStart(gym.Wrapper):
    """Start every episode in the imitator's situation: a ball in the robot's view.

    ``reset(seed=...)`` seeds the env, draws the start with
    :func:`~sporadic.skills.explore.place_ball_in_view` from the env's ``np_random``, and
    resets the env there (its ``robot_pose`` / ``ball_position`` options), so that the
    reward's potential starts from the drawn state.
    """

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset to a fresh start with a ball in view."""
        from sporadic.skills.explore import place_ball_in_view

        self.env.reset(seed=seed)
        base = self.env.unwrapped
        place_ball_in_view(base.world, base.np_random)
        pose = base.world.robot_pose(0)
        ball = base.world.ball_position(0)[:2]
        return self.env.reset(options={"robot_pose": tuple(pose), "ball_position": tuple(ball)})


def make_env(shaping: float = 0.0, episode_time: float = 60.0) -> gym.Env:
    """``sporadic/BallToPlatform-v0`` from the imitator's starts, ``episode_time`` s episodes."""
    from sporadic.world import CONTROL_DT

    steps = int(round(episode_time / CONTROL_DT))
    return ImitatorStart(gym.make(ENV_ID, shaping=shaping, max_episode_steps=steps))


def env_observation(obs: Observation, actuators: np.ndarray, space: gym.spaces.Box) -> np.ndarray:
    """The env's observation vector (:data:`~sporadic.world.OBSERVATION_NAMES`) of ``obs``.

    Built by name from the robot's perception and its measured actuators, clipped to
    ``space`` as the env clips it (tests hold it to the env's own vector).
    """
    own = [float(getattr(obs, n)) for n in OBSERVATION_NAMES[: -len(actuators)]]
    vec = np.asarray([*own, *np.asarray(actuators, dtype=float)], dtype=np.float32)
    return np.clip(vec, space.low, space.high)


def demo_state(obs: Observation) -> np.ndarray:
    """BCO's state of one observation: the paper's o and the ball-in-view flag."""
    return np.asarray([float(getattr(obs, n)) for n in DEMO_STATE])


def state_bounds(space: gym.spaces.Box, names: Sequence[str] = OBSERVATION_NAMES
                 ) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) of the env's observation entries ``names``."""
    idx = [OBSERVATION_NAMES.index(n) for n in names]
    return space.low[idx].astype(float), space.high[idx].astype(float)


# ------------------------------------------------------------------------- the policy
Policy = Callable[[Observation, np.ndarray], np.ndarray]
"""``policy(obs, actuators) -> command (4,)``."""


class PolicySkill:
    """A policy as the agent's skill: it acts until the episode ends (never ``done``).

    Parameters
    ----------
    policy : callable or object with ``act``
        ``policy(obs, actuators) -> command (4,)`` (or ``policy.act(obs, actuators)``,
        e.g. a :class:`~sporadic.skills.ScriptedDemonstrator`, with ``reset(obs)`` called
        at each episode's start); the command is clipped to the actuators' range.
    name : str
    """

    def __init__(self, policy: Any, name: str = "peer_policy") -> None:
        self.policy = policy
        self.name = name

    def error(self, obs: Observation) -> float:
        """No goal of its own: 1 (the task reward is all it knows)."""
        return 1.0

    def start(self, obs: Observation) -> None:
        """``policy.reset(obs)`` if the policy has one (e.g. a scripted demonstrator)."""
        reset = getattr(self.policy, "reset", None)
        if callable(reset):
            reset(obs)

    def act(self, obs: Observation, actuators: np.ndarray) -> np.ndarray:
        """The policy's command, clipped to the actuator range."""
        act = self.policy.act if hasattr(self.policy, "act") else self.policy
        cmd = np.asarray(act(obs, actuators), dtype=float).reshape(4)
        return np.clip(cmd, ACTUATOR_LOW, ACTUATOR_HIGH)

    def done(self, obs: Observation) -> bool:
        """Never: the episode's time limit or a delivery ends it."""
        return False


def evaluate(policy: Policy, seed: int, *, n_test: int = 20,
             test_time: float = 60.0) -> Any:
    """The guided experiment's final task test of ``policy`` (same starts for ``seed``).

    The policy is an agent's only skill; :func:`sporadic.experiments.guided.task_test`
    with ``final=True`` runs it (``n_test`` fresh starts with a ball in view, ``test_time``
    s each, a delivery onto the platform succeeds). Returns its
    :class:`~sporadic.imitation.guided.DeliveryTrials`.
    """
    from sporadic.experiments.guided import GuidedConfig, task_test
    from sporadic.strategy.agent import Agent
    from sporadic.world import World

    agent = Agent(World(), [PolicySkill(policy)], skill_timeout=test_time,
                  seed=stream(seed, "peers.test"))
    return task_test(agent, GuidedConfig(seed=seed, n_final=n_test, test_time=test_time),
                     final=True)


def sb3_policy(model: Any, space: gym.spaces.Box) -> Policy:
    """A Stable-Baselines3 model as a policy (deterministic actions)."""

    def act(obs: Observation, actuators: np.ndarray) -> np.ndarray:
        action, _ = model.predict(env_observation(obs, actuators, space), deterministic=True)
        return np.asarray(action, dtype=float)

    return act


# ------------------------------------------------------------------------- the learners
def _mlp(hidden: Sequence[int], seed: int, bounds: tuple[np.ndarray, np.ndarray] | None) -> Any:
    from sklearn.neural_network import MLPRegressor
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import FunctionTransformer, StandardScaler

    if bounds is None:
        scale = StandardScaler()
    else:
        # the known ranges, not the data's: a feature that hardly varied in a few
        # demonstrations (the battery, the charger's bearing) must not blow up elsewhere
        lo, hi = (np.asarray(b, dtype=float) for b in bounds)
        scale = FunctionTransformer(lambda X: 2 * (X - lo) / (hi - lo) - 1)
    return make_pipeline(scale, MLPRegressor(
        hidden_layer_sizes=tuple(hidden), max_iter=2000, random_state=seed))


def clone(states: np.ndarray, commands: np.ndarray, *, hidden: Sequence[int] = (64, 64),
          bounds: tuple[np.ndarray, np.ndarray] | None = None, seed: int = 0) -> Any:
    """Behavioural cloning: an MLP regression ``state -> command`` (scaled to the range).

    ``bounds`` (low, high) of the states scale the input to [-1, 1] (default: standardised
    by the data). Returns a fitted estimator whose ``predict`` gives commands (rows of 4).
    """
    X = np.asarray(states, dtype=float)
    Y = np.asarray(commands, dtype=float)
    if X.ndim != 2 or Y.shape != (X.shape[0], 4) or X.shape[0] < 10:
        raise ValueError(f"clone needs states (n, d) and commands (n, 4) with n >= 10; got "
                         f"{X.shape} and {Y.shape}")
    span = ACTUATOR_HIGH - ACTUATOR_LOW
    return _Scaled(_mlp(hidden, seed, bounds).fit(X, (Y - ACTUATOR_LOW) / span), span)


@dataclass
class _Scaled:
    """An estimator of commands scaled to [0, 1] per actuator, predicting commands."""

    est: Any
    span: np.ndarray

    def predict(self, X: np.ndarray) -> np.ndarray:
        return ACTUATOR_LOW + self.span * self.est.predict(np.atleast_2d(X)).reshape(-1, 4)


def demonstrations(n: int, seed: int, *, episode_time: float = 60.0,
                   space: gym.spaces.Box | None = None) -> tuple[np.ndarray, np.ndarray, int]:
    """``n`` delivering episodes of the scripted demonstrator, privileged: (X, commands, tried).

    From the imitator's starts (:func:`~sporadic.skills.explore.place_ball_in_view`), each
    step's env observation vector (its own perception and actuators) and its command;
    episodes that do not deliver within ``episode_time`` are drawn again (``tried`` counts
    all).
    """
    from sporadic.skills.demonstrators import ScriptedDemonstrator
    from sporadic.skills.explore import place_ball_in_view
    from sporadic.world import CONTROL_DT, World

    space = space if space is not None else make_env().observation_space
    world, rng = World(), stream(seed, "peers.expert_demonstrations")
    X, Y, got, tried = [], [], 0, 0
    while got < n:
        if tried >= 4 * n + 10:
            raise RuntimeError(f"the scripted demonstrator delivered {got} of {tried} episodes")
        tried += 1
        place_ball_in_view(world, rng)
        demo = ScriptedDemonstrator.from_world(world)
        obs = world.perceive(0)
        demo.reset(obs)
        xs, ys = [], []
        for _ in range(int(round(episode_time / CONTROL_DT))):
            act = world.actuator_values(0)
            cmd = demo.act(obs, act)
            xs.append(env_observation(obs, act, space))
            ys.append(cmd)
            rep = world.step(cmd[None])
            obs = world.perceive(0)
            if rep.deliveries or rep.tipped[0]:
                break
        if rep.deliveries:
            X.extend(xs)
            Y.extend(ys)
            got += 1
    return np.array(X), np.array(Y), tried


def explore_random(seconds: float, seed: int, *, hold: tuple[float, float] = (1.0, 3.0),
                   episode_time: float = 60.0) -> tuple[np.ndarray, ...]:
    """Own exploration for BCO: random commands held ``hold`` s, from the imitator's starts.

    Returns ``(states, commands, next_states, next_actuators)`` per control step, states as
    :data:`DEMO_STATE`, ``next_actuators`` the measured actuator values after the step;
    ``seconds`` of simulated experience in all.
    """
    from sporadic.skills.explore import place_ball_in_view
    from sporadic.world import CONTROL_DT, World

    world, rng = World(), stream(seed, "peers.random_exploration")
    n_total = int(round(seconds / CONTROL_DT))
    per_episode = int(round(episode_time / CONTROL_DT))
    S, A, S1, I1 = [], [], [], []
    k = per_episode
    cmd, left = np.zeros(4), 0
    obs = None
    while len(A) < n_total:
        if k >= per_episode or obs is None:
            place_ball_in_view(world, rng)
            obs, k, left = world.perceive(0), 0, 0
        if left <= 0:
            cmd = rng.uniform(ACTUATOR_LOW, ACTUATOR_HIGH)
            left = max(1, int(round(rng.uniform(*hold) / CONTROL_DT)))
        rep = world.step(cmd[None])
        nxt = world.perceive(0)
        S.append(demo_state(obs))
        A.append(cmd.copy())
        S1.append(demo_state(nxt))
        I1.append(world.actuator_values(0).copy())
        obs, k, left = nxt, k + 1, left - 1
        if rep.tipped[0]:
            k = per_episode
    return np.array(S), np.array(A), np.array(S1), np.array(I1)


def idm_features(states: np.ndarray, next_states: np.ndarray) -> np.ndarray:
    """The inverse-dynamics model's input: ``(s_t, s_{t+1} - s_t)``, bearings' change wrapped."""
    S, S1 = np.asarray(states, float), np.asarray(next_states, float)
    d = S1 - S
    k = DEMO_STATE.index("theta_z")
    d[:, k] = np.remainder(d[:, k] + math.pi, 2 * math.pi) - math.pi
    return np.column_stack([S, d])


def fit_inverse_dynamics(states: np.ndarray, actions: np.ndarray, next_states: np.ndarray,
                         *, seed: int = 0) -> Any:
    r"""BCO's inverse-dynamics model ``(s_t, s_{t+1} - s_t) -> a_t`` (an MLP).

    Our actions are actuator set points that the robot's drives reach with limited
    acceleration, so a random command is mostly not seen in the next observation; what a
    step shows is where the actuators went. The action BCO labels (and then commands) is
    therefore the measured actuator values after the step, :math:`I_{t+1}`: commanding it
    reproduces the step.
    """
    return clone(idm_features(states, next_states), actions, hidden=(64, 64), seed=seed)


def _observed_states(seed: int) -> np.ndarray:
    """The one lift demonstration our imitator observes, as :data:`DEMO_STATE` rows."""
    from sporadic.experiments.paper import PaperConfig, observe_demonstration
    from sporadic.imitation import perspective_transform
    from sporadic.world import WorldConfig

    cfg = PaperConfig(seed=seed)
    demo = observe_demonstration(None, seed, "lift", cfg)
    sub = perspective_transform(demo.observed, WorldConfig(), max_gap=cfg.max_gap,
                                smooth=cfg.smooth, floor_tolerance=cfg.floor_tolerance)
    return np.column_stack([sub.obs, sub.ball_in_view.astype(float)])[sub.valid]


# ------------------------------------------------------------------------ the experiment
@dataclass(frozen=True)
class PeersConfig:
    """One peer on the delivery task, tested as the guided learner is."""

    seed: int = 0
    """Seed of the trial (learning, demonstrations; the test starts are the guided
    experiment's for this seed)."""
    peer: Literal["ppo_sparse", "ppo_shaped", "sac_shaped", "bc", "bco"] = "ppo_sparse"
    """Which peer (see :data:`PEERS`)."""
    steps: int = 10_000
    """Deep RL: control steps of own experience (0.1 s each)."""
    eval_every: int = 5_000
    """Deep RL: steps between two tests."""
    eval_at: tuple[int, ...] = ()
    """Deep RL: further tests at these step counts (e.g. the guided learner's budget, which
    the ``eval_every`` schedule may miss). A test runs at the first checkpoint at or past
    each: PPO learns in whole rollouts (2,048 steps), so its test can come up to a rollout
    late; the curve records the steps actually learned."""
    shaping: float = 1.0
    """Weight of the env's potential-based shaping (per m) in the shaped arms."""
    n_demos: int = 1
    """BC: scripted demonstrations cloned."""
    bco_seconds: float = GUIDED_SECONDS
    """BCO: simulated seconds of own exploration for the inverse-dynamics model."""
    n_test: int = 20
    """Test episodes per measurement."""
    test_time: float = 60.0
    """Simulated seconds a test (and a training) episode may take."""

    LIMITS: ClassVar[lim.Limits] = {
        "seed": lim.at_least(0),
        **dict.fromkeys(("steps", "eval_every", "eval_at", "n_demos", "n_test"),
                        lim.at_least(1)),
        "shaping": lim.at_least(0),
        **dict.fromkeys(("bco_seconds", "test_time"), lim.greater_than(0)),
    }

    def __post_init__(self) -> None:
        lim.check_limits(self)

    def next_test(self, done: int) -> int:
        """The step count of the next test after ``done`` steps (at most :attr:`steps`)."""
        every = (done // self.eval_every + 1) * self.eval_every
        return min([every, self.steps, *(int(k) for k in self.eval_at if k > done)])


def _curve_point(seconds: float, res: Any) -> dict[str, float]:
    return {"seconds": float(seconds), "success": float(res.rate)}


CHECKPOINT = {"model": "checkpoint_model.zip", "buffer": "checkpoint_replay_buffer.pkl",
              "curve": "checkpoint_curve.json", "meta": "checkpoint_meta.json"}
"""A deep-RL trial's checkpoint files in ``RUN/sb3/`` (names a rerun of the run directory
keeps: :attr:`~sporadic.experiments.rundir.RunDir.CHECKPOINTS`)."""


_SCHEDULE = ("steps", "eval_every", "eval_at", "n_test")
"""The fields a checkpoint need not match to be resumed: the budget and the tests (which
only read the policy: deterministic actions, no random numbers of the learner)."""


def _resumable(config: PeersConfig) -> dict[str, Any]:
    """What a checkpoint must match to be resumed: the config but the budget and the tests."""
    from sporadic.experiments.config import to_dict

    return {k: v for k, v in to_dict(config).items() if k not in _SCHEDULE}


def _checkpoint_steps(folder: Path, config: PeersConfig) -> int | None:
    """Steps learned by the checkpoint in ``folder`` if it fits ``config``, else None.

    It fits when it was written for the same config but the budget and the test schedule
    (:data:`_SCHEDULE`) and has learned no more than ``config.steps`` (a longer run is not
    cut back).
    """
    try:
        meta = json.loads((folder / CHECKPOINT["meta"]).read_text())
    except (OSError, ValueError):
        return None
    if not all((folder / CHECKPOINT[k]).exists() for k in ("model", "curve")):
        return None
    if meta.get("config") != json.loads(json.dumps(_resumable(config))):
        return None
    done = int(meta.get("num_timesteps", -1))
    return done if 0 <= done <= config.steps else None


def _find_checkpoint(config: PeersConfig, run: Any) -> Path | None:
    """The checkpoint to go on from: the run's own, else a sibling trial's of a smaller budget.

    A sweep names a trial's run directory by its whole config, so the same arm and seed
    with a larger ``steps`` is a new directory beside the old one (``runs/``); it goes on
    from the furthest sibling checkpoint that fits (copied, the sibling is left as it was).
    """
    own = run.path / "sb3"
    if _checkpoint_steps(own, config) is not None:
        return own
    siblings = [(n, d) for d in run.path.parent.glob("*/sb3") if d != own
                and (n := _checkpoint_steps(d, config)) is not None]
    return max(siblings, key=lambda x: x[0])[1] if siblings else None


def _sb3(config: PeersConfig, run: Any) -> dict[str, Any]:
    try:
        import stable_baselines3 as sb3
    except ImportError as err:  # pragma: no cover - depends on the extra
        raise ImportError(SB3_HINT) from err
    import shutil

    from sporadic.world import CONTROL_DT

    algo = sb3.SAC if config.peer.startswith("sac") else sb3.PPO
    shaping = config.shaping if config.peer.endswith("shaped") else 0.0
    env = make_env(shaping, config.test_time)
    files = {k: run.claim(Path("sb3") / name) for k, name in CHECKPOINT.items()}
    files["model"].parent.mkdir(parents=True, exist_ok=True)
    found = _find_checkpoint(config, run)
    if found is not None and found != files["model"].parent:
        for k, name in CHECKPOINT.items():
            if (found / name).exists():
                shutil.copy2(found / name, files[k])
        run.logger.info("continuing from the checkpoint of %s", found.parent.name)
    if found is not None:
        model = algo.load(files["model"], env=env, device="cpu")
        if algo is sb3.SAC and files["buffer"].exists():
            model.load_replay_buffer(files["buffer"])
        curve = json.loads(files["curve"].read_text())
        run.logger.info("resumed at %d steps", model.num_timesteps)
    else:
        env.reset(seed=config.seed)
        model = algo("MlpPolicy", env, seed=config.seed, device="cpu", verbose=0)
        curve = [_curve_point(0.0, evaluate(sb3_policy(model, env.observation_space),
                                            config.seed, n_test=config.n_test,
                                            test_time=config.test_time))]
    t0 = time.perf_counter()
    while model.num_timesteps < config.steps:
        model.learn(config.next_test(model.num_timesteps) - model.num_timesteps,
                    reset_num_timesteps=False)
        res = evaluate(sb3_policy(model, env.observation_space), config.seed,
                       n_test=config.n_test, test_time=config.test_time)
        curve.append(_curve_point(model.num_timesteps * CONTROL_DT, res))
        model.save(files["model"])
        if algo is sb3.SAC:
            model.save_replay_buffer(files["buffer"])
        run.write_json(files["curve"], curve)
        # the meta last: a checkpoint is resumed only once all of it is written
        run.write_json(files["meta"], {"config": _resumable(config),
                                       "num_timesteps": int(model.num_timesteps)})
        run.logger.info("%d steps: success %.2f", model.num_timesteps, res.rate)
    env.close()
    return {"curve": curve, "wall_train_s": round(time.perf_counter() - t0, 1)}


def _bc(config: PeersConfig, run: Any) -> dict[str, Any]:
    space = make_env().observation_space
    X, Y, tried = demonstrations(config.n_demos, config.seed, episode_time=config.test_time,
                                 space=space)
    est = clone(X, Y, bounds=state_bounds(space), seed=config.seed)
    res = evaluate(lambda o, a: est.predict(env_observation(o, a, space))[0], config.seed,
                   n_test=config.n_test, test_time=config.test_time)
    return {"curve": [_curve_point(0.0, res)], "n_samples": int(X.shape[0]),
            "demos_tried": tried}


def _bco(config: PeersConfig, run: Any) -> dict[str, Any]:
    S, _, S1, A = explore_random(config.bco_seconds, config.seed,
                                 episode_time=config.test_time)
    idm = fit_inverse_dynamics(S, A, S1, seed=config.seed)
    held = idm_features(S, S1)
    demo = _observed_states(config.seed)
    labels = idm.predict(idm_features(demo[:-1], demo[1:]))
    pi = clone(demo[:-1], labels, bounds=state_bounds(make_env().observation_space, DEMO_STATE),
               seed=config.seed)
    res = evaluate(lambda o, a: pi.predict(demo_state(o))[0], config.seed,
                   n_test=config.n_test, test_time=config.test_time)
    idm_err = np.abs(idm.predict(held[-2000:]) - A[-2000:]).mean(axis=0)
    return {"curve": [_curve_point(config.bco_seconds, res)], "n_demo_steps": int(len(demo)),
            "idm_train_mae": [round(float(x), 4) for x in idm_err]}


@register("peers", config=PeersConfig, conditions=CONDITIONS)
def peer_trial(config: PeersConfig, run: Any) -> dict[str, Any]:
    """A peer (PPO, SAC, BC, BCO) on the delivery task, tested as the guided learner is."""
    if config.peer not in PEERS:
        raise ValueError(f"peer must be one of {PEERS}; got {config.peer!r}")
    t0 = time.perf_counter()
    if config.peer == "bc":
        out = _bc(config, run)
    elif config.peer == "bco":
        out = _bco(config, run)
    else:
        out = _sb3(config, run)
    curve = out["curve"]
    out.update({
        "peer": config.peer,
        "final_success": curve[-1]["success"],
        "seconds": curve[-1]["seconds"],
        "wall_s": round(time.perf_counter() - t0, 1),
    })
    run.write_json("curve.json", curve)
    return out


def seconds_to_goal(curve: Sequence[dict[str, float]], goal: float = 0.8) -> float:
    """Simulated seconds at the first test at or above ``goal`` (``math.inf`` if none)."""
    return next((p["seconds"] for p in curve if p["success"] >= goal - 1e-12), math.inf)


def load_curves(sweep_dir: str | Path) -> dict[str, list[dict[str, Any]]]:
    """The curves of a peers sweep (finished trials and partial SB3 runs), by condition.

    The trials' run directories are ``runs/*`` of the sweep directory or of its
    subdirectories (``benchmarks/peers.py`` runs each trial as a sweep of its own, in
    ``<condition>-s<seed>/``). A trial still running (or stopped) contributes the points in
    its checkpoint's curve (``sb3/checkpoint_curve.json``), marked ``"partial": True``.
    Of trials of one learner that differ only in budget and tests (a larger budget goes on
    from a smaller one's checkpoint, beside it), the one with the most experience is read.
    ``sweep_dir`` may also be a JSON file holding what this function returned (a record
    kept after the run directories are gone).
    """
    out: dict[str, list[dict[str, Any]]] = {}
    root = Path(sweep_dir)
    if root.is_file():  # a record of what was read before (benchmarks/peers.py --record)
        return json.loads(root.read_text())
    dirs = sorted({*root.glob("runs/*"), *root.glob("*/runs/*")}) if root.is_dir() else []
    for d in dirs:
        cfg_path = d / "config.json"
        if not cfg_path.exists():
            continue
        cfg = json.loads(cfg_path.read_text())
        cfg = cfg.get("config", cfg)
        metrics = d / "metrics.json"
        partial = d / "sb3" / CHECKPOINT["curve"]
        if metrics.exists():
            curve, done = json.loads(metrics.read_text())["curve"], True
        elif partial.exists():
            curve, done = json.loads(partial.read_text()), False
        else:
            continue
        out.setdefault(cfg["peer"], []).append({"config": cfg, "curve": curve,
                                                "partial": not done})
    return {peer: _furthest(runs) for peer, runs in out.items()}


def _furthest(runs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One run per learner: the one with the most experience.

    Trials that differ only in budget and tests are one learner (a larger budget went on
    from a smaller one's checkpoint; its curve starts with that one's).
    """
    best: dict[str, dict[str, Any]] = {}
    for r in runs:
        key = json.dumps({k: v for k, v in r["config"].items() if k not in _SCHEDULE},
                         sort_keys=True)
        if key not in best or r["curve"][-1]["seconds"] > best[key]["curve"][-1]["seconds"]:
            best[key] = r
    return list(best.values())
