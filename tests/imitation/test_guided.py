"""Guided exploration: exploration goals, start conditions, sub-gaps, exploring, crediting."""

import copy

import numpy as np
import pytest

from sporadic.imitation import MissingLink, Recognition, Transition
from sporadic.imitation.guided import (
    FIELD_RESOLUTION,
    ExplorationGoal,
    GapExplorationConfig,
    GapExplorer,
    exploration_goal,
    gap_hints,
    learn_gap_skill,
    moved_dimensions,
    noise_scale,
    reach_start,
    start_condition,
    subgap_links,
)
from sporadic.strategy.credit import credit_rewards, integrate_skill
from sporadic.world import OBS_FIELDS, Observation

X, Y, W, H, DZ, TZ = range(6)


def lift_episode(noise=0.0, seed=0):
    """Approach (ball grows and centres), lift (h_b rises, ball leaves the view), carry."""
    rng = np.random.default_rng(seed)
    o = np.zeros((90, 6))
    o[:30, X] = np.linspace(0.4, 0.0, 30)
    o[:30, Y] = np.linspace(-0.1, -0.35, 30)
    o[:30, W] = np.linspace(0.1, 0.5, 30)
    o[30:35, Y], o[30:35, W] = -0.35, 0.5  # closing the paddles: nothing to see
    o[35:55, H] = np.linspace(0.0, 0.38, 20)
    o[55:, H] = 0.38
    o[:, DZ] = np.r_[np.linspace(6.0, 5.0, 30), np.full(25, 5.0), np.linspace(5.0, 0.8, 35)]
    o[:, TZ] = np.r_[np.linspace(0.6, 0.3, 30), np.full(25, 0.3), np.linspace(0.3, 0.0, 35)]
    o[:, [X, Y, W, H, DZ, TZ]] += noise * rng.standard_normal((90, 6)) * [1, 1, 1, 0.2, 1, 1]
    return o, MissingLink(34, 56, 3, 5, "votes")


def drive_episode():
    """An unexplained drive: the platform's range and bearing change, nothing is lifted."""
    o = np.zeros((80, 6))
    o[:, W] = 0.2
    o[:, X] = 0.1
    o[:, DZ] = np.r_[np.full(20, 6.0), np.linspace(6.0, 3.0, 30), np.full(30, 3.0)]
    o[:, TZ] = np.r_[np.full(20, 1.0), np.linspace(1.0, -0.5, 30), np.full(30, -0.5)]
    return o, MissingLink(20, 50, 0, 1, "votes")


def recognition(o, transitions, links):
    T = o.shape[0]
    labels = np.full(T, -1)
    for t in transitions:
        labels[t.t_start : t.t_end] = t.skill
    return Recognition(
        transitions=tuple(transitions), missing_links=tuple(links), labels=labels,
        regions=np.zeros(T, dtype=int), segments=(), log_likelihood=None, decoding="viterbi",
        theta=0.5, skill_names=("approach_ball", "approach_goal"), worth_imitating=True,
    )


# ------------------------------------------------------------------------ the goal


@pytest.mark.parametrize("noise", [0.0, 0.01])
def test_goal_of_a_lift_gap_is_h_b(noise):
    o, link = lift_episode(noise)
    goal = exploration_goal(link, o)
    assert goal.dims == ("h_b",)
    assert goal.novel
    assert {"x_b", "y_b", "w_b", "d_z", "theta_z"} >= set(goal.moved)
    assert goal.target[0] == pytest.approx(0.38, abs=0.02)
    assert goal.error(o[link.t_start]) == pytest.approx(1.0, abs=0.06)
    assert goal.error(o[link.t_end + 2]) == pytest.approx(0.0, abs=0.06)


def test_goal_of_a_drive_gap_is_not_h_b():
    o, link = drive_episode()
    goal = exploration_goal(link, o, moved=("x_b", "y_b", "w_b", "d_z", "theta_z"))
    assert "h_b" not in goal.dims
    assert set(goal.dims) == {"d_z", "theta_z"}
    assert not goal.novel  # a new way to make a kind of change own skills make too
    assert goal.target.tolist() == pytest.approx([3.0, -0.5])


def test_goal_error_agrees_on_observation_and_arrays():
    o, link = lift_episode()
    goal = exploration_goal(link, o)
    full = np.zeros((o.shape[0], 10))
    full[:, :6] = o
    vec = goal.error(o)
    assert vec.shape == (o.shape[0],)
    np.testing.assert_allclose(goal.error(full), vec)
    t = 45
    ob = Observation(*o[t].tolist(), ball_in_view=False, d_c=1.0, theta_c=0.0, battery=1.0)
    assert goal.error(ob) == pytest.approx(vec[t])
    assert goal(o[t]) == pytest.approx(vec[t])


def test_goal_wraps_angles():
    goal = ExplorationGoal(dims=("theta_z",), target=np.array([3.1]), origin=np.array([1.0]),
                           span=np.array([2.1]), change=np.zeros(6), scale=np.ones(6))
    o = np.zeros((2, 6))
    o[:, TZ] = [-3.1, 3.1]  # -3.1 is 0.083 rad from 3.1 the short way round
    np.testing.assert_allclose(goal.error(o), [(2 * np.pi - 6.2) / 2.1, 0.0], atol=1e-12)


def test_noise_scale_floors_and_measures_jitter():
    o = np.zeros((400, 6))
    assert noise_scale(o).tolist() == [FIELD_RESOLUTION[n] for n in OBS_FIELDS]
    o[:, DZ] = np.linspace(0, 4, 400) + 0.05 * np.random.default_rng(1).standard_normal(400)
    assert noise_scale(o)[DZ] == pytest.approx(0.05, rel=0.2)


def test_moved_dimensions_from_explained_spans():
    o, link = lift_episode()
    assert moved_dimensions(o, [(0, 30)]) == ("x_b", "y_b", "w_b", "d_z", "theta_z")
    assert moved_dimensions(o, [(35, 55)]) == ("h_b",)


@pytest.mark.parametrize(
    "link, match",
    [
        (MissingLink(30, 30, 0, 0, "votes"), "zero-length"),
        (MissingLink(40, 30, 0, 0, "votes"), "t_end > t_start"),
        (MissingLink(30, 200, 0, 0, "votes"), "90 observations"),
    ],
)
def test_bad_links_are_refused(link, match):
    o, _ = lift_episode()
    with pytest.raises(ValueError, match=match):
        exploration_goal(link, o)
    with pytest.raises(ValueError, match=match):
        start_condition(link, o)


def test_bad_observations_are_refused():
    o, link = lift_episode()
    o[40, H] = np.nan
    with pytest.raises(ValueError, match=r"subjective_obs\[40, 3\] \(h_b\) is nan"):
        exploration_goal(link, o)
    with pytest.raises(ValueError, match="shape"):
        exploration_goal(link, o[:, :4])
    with pytest.raises(TypeError, match="MissingLink"):
        exploration_goal((34, 56), lift_episode()[0])
    with pytest.raises(ValueError, match="nothing changed significantly"):
        exploration_goal(MissingLink(60, 70, 0, 0, "votes"), np.zeros((90, 6)))


def test_start_condition_is_o_a_on_the_ball_fields():
    o, link = lift_episode()
    start = start_condition(link, o)
    assert start.region == 3
    assert start.dims == ("x_b", "y_b", "w_b", "h_b")
    assert start.matches(o[link.t_start])
    assert not start.matches(o[5])  # ball far away and small
    assert not start.matches(o[link.t_end])  # ball up


# ------------------------------------------------------------------------ sub-gaps


def lift_turn_episode():
    """A lift (h_b rises) followed by a turn in place (theta_z rises), then a carry."""
    o, _ = lift_episode()
    o[55:75, TZ] = np.linspace(0.3, 1.8, 20)
    o[75:, TZ] = np.linspace(1.8, 0.0, 15)
    o[55:75, DZ] = 5.0
    o[75:, DZ] = np.linspace(5.0, 0.8, 15)
    return o, MissingLink(34, 75, 3, 5, "votes")


def test_subgaps_split_lift_and_turn():
    o, link = lift_turn_episode()
    runs = subgap_links(link, o, moved=("x_b", "y_b", "w_b", "d_z", "theta_z"))
    kinds = [dims for _, dims in runs]
    assert ("h_b",) in kinds and ("theta_z",) in kinds
    assert kinds.index(("h_b",)) < kinds.index(("theta_z",))


def test_gap_hints_find_both_subgaps_and_the_path():
    o, link = lift_turn_episode()
    rec = recognition(o, [Transition(0, 0, 3, 0, 34, 0.9), Transition(5, 1, 6, 75, 89, 0.9)],
                      [link])
    whole = gap_hints(rec, o)
    assert [h.goal.dims for h in whole] == [("h_b",)]
    hints = gap_hints(rec, o, subgaps=True, epsilon=0.25)
    dims = [h.goal.dims for h in hints]
    assert dims[:2] == [("h_b",), ("theta_z",)]
    lift, turn = hints[:2]
    assert lift.link.t_end <= turn.link.t_start
    assert lift.goal.target[0] == pytest.approx(0.38, abs=0.01)
    assert turn.goal.target[0] == pytest.approx(1.8, abs=0.2)  # the window blurs the end
    assert lift.path == (0,) and turn.path == (0,)


# ------------------------------------------------------------------------ crediting


def test_credit_rewards_from_the_wellbeing_rise():
    e = np.r_[np.full(50, 0.5), np.full(10, 0.9)]  # one delivery: +0.8 / 2 drives
    rows = [(0, 0, 1, 0, 20), (1, 2, 2, 20, 30), (2, 1, 3, 30, 45)]
    R = credit_rewards(rows, e, 60)
    assert R.tolist() == [[0.0, 0.0], [0.0, 0.0], [1.0, 0.0]]
    assert credit_rewards(rows, None, 60).sum() == 0.0
    with pytest.raises(ValueError, match="wellbeing has shape"):
        credit_rewards(rows, e[:10], 60)


def test_credit_rewards_do_not_count_the_observers_noise():
    # a seen well-being carries noise (0.01 a step, the observer's): one delivery in 900
    # steps is one delivery credited, where it happened, and not the noise's positive steps
    rng = np.random.default_rng(0)
    e = np.r_[np.full(600, 0.5), np.full(300, 0.9)] + rng.normal(0.0, 0.01, 900)
    rows = [(0, 0, 1, 0, 200), (1, 0, 1, 200, 400), (1, 2, 2, 400, 650), (2, 1, 3, 650, 899)]
    R = credit_rewards(rows, e, 900)
    assert R[2, 0] == pytest.approx(1.0, abs=0.1)
    assert R[[0, 1, 3], 0].max() < 0.1 and R[:, 1].sum() == 0.0
    assert R[:, 0].sum() == pytest.approx(1.0, abs=0.15)
    # a sum of the positive steps would have credited about 10 deliveries
    assert np.maximum(np.diff(e), 0.0).sum() / 0.4 > 8


@pytest.fixture
def small_agent():
    from sporadic.skills.handcrafted import ApproachBall, ApproachGoal
    from sporadic.strategy.agent import Agent
    from sporadic.world import World

    agent = Agent(World(), [ApproachBall(), ApproachGoal()], fields=("ball_in_view", "w_b", "h_b"),
                  seed=0)
    far, near, gone = [1.0, 0.1, 0.0], [1.0, 0.5, 0.0], [0.0, 0.0, 0.0]
    for _ in range(3):
        agent.layer.record(far, 0, near, [0.0, 0.0], 5.0)
        agent.layer.record(near, 1, gone, [0.0, 0.0], 3.0)
        agent.layer.abstraction.extend(np.array([far, near, gone]))
    agent.layer.replan()
    return agent


class _Lift:
    name = "learned_h_b"

    def error(self, obs):
        return 0.0

    def start(self, obs):
        pass

    def act(self, obs, actuators):
        return np.zeros(4)

    def done(self, obs):
        return True


def _understood(agent):
    """A demonstration the agent understood: approach, the gap (a lift), carry + delivery."""
    o = np.zeros((60, 3))
    o[:20] = [1.0, 0.1, 0.0]
    o[20:30] = [1.0, 0.5, 0.0]
    o[30:] = [0.0, 0.0, 0.38]  # a ball held up: never seen by the agent
    r = agent.layer.region_of
    far, near = int(r(o[0])), int(r(o[25]))
    rec = Recognition(
        transitions=(Transition(far, 0, near, 0, 25, 0.9), Transition(near, 1, near, 40, 59, 0.9)),
        missing_links=(MissingLink(25, 40, near, near, "votes"),),
        labels=np.zeros(60, dtype=int), regions=np.zeros(60, dtype=int), segments=(),
        log_likelihood=None, decoding="viterbi", theta=0.5,
        skill_names=("approach_ball", "approach_goal"), worth_imitating=True,
    )
    hint_obs = np.zeros((60, 6))
    hint_obs[25:40, H] = np.linspace(0, 0.38, 15)
    hint_obs[40:, H] = 0.38
    from sporadic.imitation.guided import GapHint

    link = rec.missing_links[0]
    hint = GapHint(link, exploration_goal(link, hint_obs), start_condition(link, hint_obs), (0,))
    e = np.r_[np.full(55, 0.5), np.full(5, 0.9)]
    return rec, hint, o, e


def test_crediting_adds_the_understood_demonstration_to_the_smdp(small_agent):
    agent = small_agent
    rec, hint, vectors, e = _understood(agent)
    n_regions = agent.layer.abstraction.n_regions_
    n_log = len(agent.layer.log)
    b = integrate_skill(agent, _Lift(), hint, rec, credit=True, wellbeing=e,
                        region_vectors=vectors, weight=0.5)
    assert b == 2 and agent.skill_names[-1] == "learned_h_b"
    log = agent.layer.log
    assert len(log) == n_log + 3  # approach ball, the gap as the new skill, approach goal
    imit = log.source_mask("imitation")
    assert imit.sum() == 3 and np.all(log.weight[imit] == 0.5)
    assert agent.layer.abstraction.n_regions_ == n_regions + 1  # the held ball is new
    held = int(agent.layer.region_of(np.array([0.0, 0.0, 0.38])))
    near = int(agent.layer.region_of(np.array([1.0, 0.5, 0.0])))
    visits = agent.layer.model.visits_
    assert visits[near, b] == 0.5 and visits[:, b].sum() == 0.5
    T = agent.layer.model.transition(b).toarray()
    assert T[near, held] == 1.0
    R = agent.layer.model.mean_reward_[:, :, 0]
    assert R[held, 1] == pytest.approx(1.0)  # the delivery, from the well-being's rise
    assert agent.layer.strategies.choose(near, [1.0, 0.0]) == b


def test_without_credit_the_new_skill_is_untried(small_agent):
    agent = small_agent
    rec, hint, vectors, e = _understood(agent)
    n_log = len(agent.layer.log)
    b = integrate_skill(agent, _Lift(), hint, rec, credit=False, wellbeing=e,
                        region_vectors=vectors)
    assert len(agent.layer.log) == n_log
    assert agent.layer.model.visits_[:, b].sum() == 0.0
    assert not np.isfinite(agent.layer.strategies.q_[0][:, b]).any()


# ------------------------------------------------------------------------ in the world


def _scripted_lift_link(seed=0):
    """Development aid (tests only): a MissingLink at a ScriptedDemonstrator's true lift span.

    The experiment takes Psi from RECOGNIZE; here the demonstrator's own perception and its
    ground-truth labels stand in, to test the exploration on its own.
    """
    from sporadic.skills.demonstrators import ScriptedDemonstrator
    from sporadic.world import World

    w = World()
    w.reset(seed=seed)
    demo = ScriptedDemonstrator.from_world(w)
    obs = w.perceive(0)
    demo.reset(obs)
    seen, L = [obs.vector()], []
    for _ in range(900):
        cmd = demo.act(obs, w.actuator_values(0))
        L.append(demo.current_skill)
        w.step(cmd[None])
        obs = w.perceive(0)
        seen.append(obs.vector())
        if demo.current_skill == "approach_goal":
            break
    L = np.array(L + [L[-1]])
    lift = np.flatnonzero(L == "lift_ball")
    link = MissingLink(int(lift[0]), int(lift[-1]) + 1, 0, 1, "votes")
    seen = np.array(seen)
    return np.vstack([seen, np.repeat(seen[-1:], 5, axis=0)]), link


def test_exploration_is_deterministic_and_counts_its_cost():
    from sporadic.skills.handcrafted import ApproachBall
    from sporadic.world import World

    obs, link = _scripted_lift_link()
    start = start_condition(link, obs)
    out = []
    for _ in range(2):
        ex = GapExplorer(World(), [ApproachBall()], start, rng=3,
                         config=GapExplorationConfig(tries_per_episode=2))
        out.append(ex.run(3))
    a, b = out
    assert a.traces == b.traces and a.seconds == b.seconds
    assert a.n_tries == 3 and a.n_traces == a.n_reached
    steps = int((a.traces.lengths - 1).sum())
    assert a.seconds >= steps * 0.1 + a.reach_seconds - 1e-9


def test_guided_lift_learned_on_a_tiny_budget_lifts_the_ball():
    from sporadic.skills.explore import execute
    from sporadic.skills.handcrafted import ApproachBall
    from sporadic.skills.traces import Traces
    from sporadic.world import PLATFORM_HEIGHT, World

    obs, link = _scripted_lift_link()
    goal = exploration_goal(link, obs, explained=[(0, link.t_start)])
    assert goal.dims == ("h_b",)
    start = start_condition(link, obs)
    ex = GapExplorer(World(), [ApproachBall()], start, rng=2)  # a seed that finds it fast
    parts, fit, spent = [], None, 0.0
    while fit is None and spent < 1500.0:
        batch = ex.run(10)
        spent += batch.seconds
        parts.append(batch.traces)
        fit = learn_gap_skill(Traces.concatenate(parts), goal, random_state=0)
    assert fit is not None, f"no lift learned in {spent:.0f} simulated s"
    w = World()
    rng = np.random.default_rng(11)
    lifted = tried = 0
    while tried < 5:
        w.reset(seed=rng)
        ok, _ = reach_start(w, [ApproachBall()], start, max_time=40.0)
        if not ok:
            continue
        tried += 1
        run = execute(w, fit.skill, max_time=10.0, stop_on_done=False)
        lifted += run.observations[:, 3].max() > PLATFORM_HEIGHT
    assert lifted >= 4, f"the learned lift raised the ball above the platform in {lifted}/5"


def test_the_start_is_reached_first_by_the_skill_whose_goal_it_is():
    """Gamma explained the last stretch before the gap by approach goal (path = [push]):
    the skill run first is the candidate with the lowest error at o_a, approach ball."""
    from sporadic.imitation.explorers import _closest_skill
    from sporadic.skills.handcrafted import ApproachBall, PushBall
    from sporadic.world import World

    obs, link = _scripted_lift_link()
    start = start_condition(link, obs)
    w = World()
    w.reset(seed=0)
    now = w.perceive(0)
    push, ball = PushBall(), ApproachBall()
    assert _closest_skill([push], start, now) is push
    assert _closest_skill([push, ball], start, now) is ball
    assert _closest_skill([ball, push], start, now) is ball


def test_own_moved_dimensions_come_from_every_own_skill(small_agent):
    """Even where the strategy would always choose approach goal, approach ball is watched:
    the ball's image fields count as moved by the agent's own skills, its height does not."""
    from sporadic.imitation.guided import own_moved_dimensions
    from sporadic.skills.explore import place_ball_in_view

    moved = own_moved_dimensions(small_agent, 60.0, seed=1, reset=place_ball_in_view)
    assert {"x_b", "w_b", "d_z"} <= set(moved)
    assert "h_b" not in moved
    again = own_moved_dimensions(small_agent, 60.0, seed=1, reset=place_ball_in_view)
    assert again == moved


def test_from_rest_opens_the_gripper_before_the_skill_runs():
    from sporadic.skills.handcrafted import ApproachBall
    from sporadic.skills.wrappers import REST_MAX, FromRest, gripper_at_rest
    from sporadic.world import World

    class Spy(ApproachBall):
        def start(self, obs):
            super().start(obs)
            self.first = None

        def act(self, obs, actuators):
            if self.first is None:
                self.first = np.array(actuators, dtype=float)
            return super().act(obs, actuators)

    w = World()
    w.reset(seed=4)
    cmd = np.zeros((w.n_robots, 4))
    cmd[:, 2] = 1.0
    cmd[0] = [0.0, 0.0, 0.0, 0.2]  # paddles shut, lift raised: a failed lift
    for _ in range(20):
        w.step(cmd)
    assert not gripper_at_rest(w.actuator_values(0))
    inner = Spy()
    sk = FromRest(inner)
    assert sk.name == inner.name
    obs = w.perceive(0)
    sk.start(obs)
    steps = 0
    while True:
        cmd[0] = sk.act(obs, w.actuator_values(0))
        if inner.first is not None:
            break
        w.step(cmd)
        obs = w.perceive(0)
        assert not sk.done(obs), "done while resting"
        steps += 1
    assert 0 < steps * w.config.control_dt <= REST_MAX
    assert gripper_at_rest(inner.first), f"the skill started with the gripper at {inner.first[2:]}"
    assert sk.error(obs) == inner.error(obs)
    # already at rest: the skill runs at once
    inner2 = Spy()
    sk2 = FromRest(inner2)
    sk2.start(obs)
    sk2.act(obs, w.actuator_values(0))
    assert inner2.first is not None


def test_forgetting_the_edge_task_leaves_the_task_values_to_the_deliveries(small_agent):
    # the habit: from "near" (a ball in the mouth) approach goal pushed the ball to the edge,
    # rewarded 0.5 each time; a lift learned from one demonstration leads to a delivery
    # (credited once, weight 0.5). As an agent of the delivery task its edge rewards are
    # forgotten (energy kept): approach goal from "near" is then worth nothing to the task,
    # and the credited lift is chosen there.
    from sporadic.strategy import forget_task_rewards

    near, gone = np.array([1.0, 0.5, 0.0]), [0.0, 0.0, 0.0]
    q_goal = {}
    for forget in (False, True):
        agent = copy.deepcopy(small_agent)
        for _ in range(20):
            agent.layer.record(near, 1, gone, [0.5, -0.01], 3.0)
        agent.layer.replan()
        if forget:
            assert forget_task_rewards(agent) == 20
            own = agent.layer.log.source_mask("own")
            assert np.all(agent.layer.log.rewards[own, 0] == 0.0)
            assert agent.layer.log.rewards[own, 1].sum() == pytest.approx(-0.2)  # energy kept
        rec, hint, vectors, e = _understood(agent)
        b = integrate_skill(agent, _Lift(), hint, rec, credit=True, wellbeing=e,
                            region_vectors=vectors, weight=0.5)
        log = agent.layer.log
        assert log.rewards[log.source_mask("imitation"), 0].sum() == pytest.approx(1.0)
        s = int(agent.layer.region_of(near))
        q = agent.layer.strategies.q_[0, s]
        q_goal[forget] = float(q[1])
        if forget:
            assert int(agent.layer.choose(near, [1.0, 0.0])) == b
            assert q[b] > q[1]
    assert q_goal[False] > q_goal[True] + 0.4
