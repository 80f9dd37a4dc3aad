"""The society's parts on their own: sight, sighting windows, the ball return, hint pooling."""

from __future__ import annotations

import numpy as np
import pytest

from sporadic.society import (
    ArenaConfig,
    BallReturn,
    HintPool,
    SightBuffers,
    SightConfig,
    free_floor_spot,
    gap_kind,
    park_robot,
    right_robot,
    sight_matrix,
)
from sporadic.world import BALL_RADIUS, ObserverConfig, World, WorldConfig, target_visible


def test_sight_matrix_equals_target_visible_for_every_pair():
    w = World(WorldConfig(n_robots=8, n_balls=4))
    seen_any = 0
    for seed in range(6):
        w.reset(seed=seed)
        S = sight_matrix(w)
        for i in range(8):
            assert not S[i, i]
            for j in range(8):
                if i != j:
                    assert S[i, j] == target_visible(w, i, j)
        seen_any += int(S.sum())
    assert seen_any > 0  # the oracle is not trivially all-False
    active = np.ones(8, dtype=bool)
    active[3] = False
    S = sight_matrix(w, active=active)
    assert not S[3].any() and not S[:, 3].any()


def test_a_parked_robot_is_seen_by_nobody_and_a_righted_robot_stands():
    w = World(WorldConfig(n_robots=3, n_balls=1))
    w.reset(seed=0, robot_poses=[[-2.0, 0.0, 0.0], [0.0, 0.0, 0.0], [-2.0, 2.0, 0.0]],
            ball_positions=[[3.0, -3.0]])  # (3, 3) is inside the platform, which reset refuses
    assert sight_matrix(w)[0, 1]
    park_robot(w, 1)
    assert not sight_matrix(w, ObserverConfig(fov=2 * np.pi, max_range=50.0))[:, 1].any()
    x, y, yaw = w.robot_pose(2)
    j = w.model.joint("robot2_root")
    w.data.qpos[j.qposadr[0] + 3 : j.qposadr[0] + 7] = (0.7071, 0.7071, 0.0, 0.0)  # on its side
    right_robot(w, 2)
    assert not w.is_tipped(2)
    np.testing.assert_allclose(w.robot_pose(2), [x, y, yaw], atol=1e-9)


def test_ball_return_puts_a_resting_ball_back_on_free_floor_after_the_delay():
    w = World(WorldConfig(n_robots=2, n_balls=2))
    top = w.config.platform_height + BALL_RADIUS
    cx, cy = w.config.platform_center
    w.reset(seed=1, ball_positions=[[cx, cy, top], [-2.5, 2.5, BALL_RADIUS]])
    ret = BallReturn(ArenaConfig(return_delay=1.0, clearance=1.0), 2)
    rng = np.random.default_rng(0)
    cmd = np.tile([0.0, 0.0, 1.0, 0.0], (2, 1))
    returned_at = None
    for _ in range(30):
        w.step(cmd)
        if ret.update(w, rng):
            returned_at = w.time
            break
    assert returned_at is not None and 1.0 <= returned_at <= 1.5  # settles, then 1 s
    p = w.ball_positions()
    assert not w.ball_on_platform(0) and abs(p[0, 2] - BALL_RADIUS) < 1e-9
    assert np.min(np.hypot(*(w.robot_poses()[:, :2] - p[0, :2]).T)) >= 1.0
    assert np.hypot(*(p[0, :2] - p[1, :2])) >= 3 * BALL_RADIUS
    np.testing.assert_allclose(p[1], [-2.5, 2.5, BALL_RADIUS], atol=0.02)  # the other stays
    assert ret.n_returned == 1
    for _ in range(5):  # it rests on the floor afterwards (no launch)
        w.step(cmd)
    assert abs(w.ball_positions()[0, 2] - BALL_RADIUS) < 0.01
    xy = free_floor_spot(w, np.random.default_rng(3), clearance=1.0)
    assert np.min(np.hypot(*(w.robot_poses()[:, :2] - xy).T)) >= 1.0


def test_a_ball_at_a_wall_is_put_back_after_the_wall_delay_and_only_then():
    """A ball lodged against the north wall for 2 s is put back on free floor; one at the
    wall for less than that and then rolled off is not (its clock starts again)."""
    w = World(WorldConfig(n_robots=2, n_balls=2))
    half = 0.5 * w.config.field_size
    w.reset(seed=1, robot_poses=[[0.0, 0.0, 0.0], [-2.0, -2.0, 0.0]],
            ball_positions=[[-4.0, half - BALL_RADIUS], [2.0, -2.0]])
    ret = BallReturn(ArenaConfig(wall_delay=2.0, wall_margin=0.2), 2)
    rng = np.random.default_rng(0)
    cmd = np.tile([0.0, 0.0, 1.0, 0.0], (2, 1))
    back = []
    for k in range(40):
        w.step(cmd)
        if k == 10:  # ball 1 reaches the east wall for a second, then is taken off it
            from sporadic.society.arena import _set_free_body
            _set_free_body(w, "ball1_root", (half - BALL_RADIUS, -2.0, BALL_RADIUS),
                           (1.0, 0.0, 0.0, 0.0))
        if k == 20:
            _set_free_body(w, "ball1_root", (2.0, -2.0, BALL_RADIUS), (1.0, 0.0, 0.0, 0.0))
        back += [(j, round(w.time, 1)) for j in ret.update(w, rng)]
    assert back == [(0, 2.1)]  # at the wall from the first step (0.1 s), back 2 s later
    x, y, z = w.ball_position(0)
    assert half - max(abs(x), abs(y)) > 0.3 and abs(z - BALL_RADIUS) < 0.02
    assert ret.n_wall_returned == 1 and ret.n_returned == 1
    assert np.isnan(ret.wall_since[1])  # off the wall again: its clock was reset
    with pytest.raises(ValueError, match="wall_delay"):
        ArenaConfig(wall_delay=-1.0)


def test_a_robot_wedged_in_a_corner_is_set_down_nearby_and_only_one_that_tries_to_move():
    """Robot 0 wedged in the north-west corner (front at the west wall, side at the north
    wall), driving its charger approach's way (turning left), does not move: after 3 s it is
    set down 0.6 m towards the centre, facing it. Robot 1 standing still on open floor
    (commands 0) is left alone however long; so is robot 2 with an empty battery. Set down,
    robot 0 turns freely (in place: no rescue for that)."""
    from sporadic.society import StuckRescue

    w = World(WorldConfig(n_robots=3, n_balls=1))
    w.reset(seed=0, robot_poses=[[-4.52, 4.73, -2.86], [0.0, -2.0, 0.0], [2.0, -3.0, 0.0]],
            ball_positions=[[0.0, 0.0]])
    rescue = StuckRescue(ArenaConfig(rescue_after=3.0), 3)
    cmd = np.array([[0.0, 1.5, 1.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.5, 0.0, 1.0, 0.0]])
    before = w.robot_poses()
    out = []
    for _ in range(60):
        w.step(cmd)
        out += rescue.update(w, cmd, np.ones(3, bool), np.array([False, False, True]),
                             np.random.default_rng(0))
    assert out == [0] and rescue.n_rescued.tolist() == [1, 0, 0]
    p = w.robot_poses()
    assert np.hypot(*(p[0, :2] - before[0, :2])) == pytest.approx(0.6, abs=0.05)
    assert np.hypot(*p[0, :2]) < np.hypot(*before[0, :2])  # towards the centre
    np.testing.assert_allclose(p[1], before[1], atol=0.01)
    with pytest.raises(ValueError, match="rescue_after"):
        ArenaConfig(rescue_after=-1.0)


def _push(buf, t, seen_j, wb_j, n=3):
    seen = np.zeros(n, dtype=bool)
    seen[1] = seen_j
    poses = np.array([[0.0, 0.0, 0.0], [1.0, 0.5, 0.2], [3.0, 3.0, 0.0]])
    balls = np.array([[2.0, 0.0, BALL_RADIUS]])
    wb = np.array([0.5, wb_j, 0.5])
    return buf.push(t, seen, poses, balls, wb, ["a", "b", "c"])


def test_a_window_with_gaps_is_returned_once_the_seen_wellbeing_rose():
    cfg = SightConfig(length=60.0, forget=2.0, min_rise=0.1, ends=3, min_seen=10)
    buf = SightBuffers(0, 3, 1, cfg, 0.1, np.random.default_rng(0))
    out = []
    for k in range(60):
        seen = (k % 4) != 0  # every fourth step a gap
        wb = 0.3 if k < 50 else 0.7  # a delivery at step 50
        out += _push(buf, 0.1 * (k + 1), seen, wb)
    assert len(out) == 1
    j, ep, truth = out[0]
    assert j == 1 and ep.observer == 0 and ep.target == 1
    assert 0.7 < ep.visible_fraction < 0.8  # partial: the gaps are kept as gaps
    assert np.all(ep.pose[~ep.visible] == 0.0) and ep.visible[0] and ep.visible[-1]
    assert np.std(ep.pose[ep.visible, 0]) > 0  # noise was added to what was seen
    assert ep.wellbeing[ep.visible][-1] > 0.6 and set(truth) == {"b"}
    assert len(buf.windows[1]) < 10  # a new window began after the recognised one


def test_no_window_without_a_rise_and_a_window_is_forgotten_out_of_sight():
    cfg = SightConfig(length=5.0, forget=1.0, min_rise=0.1, ends=3, min_seen=10)
    buf = SightBuffers(0, 3, 1, cfg, 0.1, np.random.default_rng(1))
    for k in range(100):
        assert _push(buf, 0.1 * (k + 1), True, 0.4 - 0.001 * k) == []  # falling: not worth it
    assert len(buf.windows[1]) == 50  # capped at length / dt
    for k in range(10):
        _push(buf, 10.0 + 0.1 * k, False, 0.9)
    assert 1 not in buf.windows  # 1 s out of sight: forgotten
    assert buf.steps_seen[1] == 100


def test_hints_of_one_gap_combine_to_their_medians(make_hint):
    _hint = make_hint
    pool = HintPool()
    for k, (a, b, xb) in enumerate([(0.0, 0.30, 0.1), (0.02, 0.36, -0.1), (0.01, 0.33, 0.0)]):
        kind = pool.add(_hint(a, b, xb), recognition=k, wellbeing=np.zeros(3),
                        region_vectors=np.zeros((3, 2)), sighting=10 + k)
    assert kind == (("h_b",), (1,)) == gap_kind(_hint(0.0, 0.3, 0.0))
    assert pool.best_kind() == kind and pool.sightings(kind) == [10, 11, 12]
    hint, entry = pool.combined(kind)
    assert hint.goal.target[0] == pytest.approx(0.33) and hint.goal.origin[0] == 0.01
    assert hint.goal.span[0] == pytest.approx(0.32)
    assert hint.start.obs[0] == 0.0 and entry.recognition == 2  # nearest to the median
    assert hint.goal.error(np.array([0.0, 0.0, 0.0, 0.33, 0.0, 0.0])) == pytest.approx(0.0)


def test_starts_without_the_ball_in_view_are_not_combined_nor_explored(make_hint):
    import dataclasses

    from sporadic.society import reachable_start

    def unseen(h, obs):  # o_a where the ball was out of view / at the image's rim
        return dataclasses.replace(h, start=dataclasses.replace(h.start, obs=np.array(obs)))

    pool = HintPool()
    blind = [unseen(make_hint(0.0, 0.3, 0.0), [0.0, 0.0, 0.0, 0.0, 1.4, 1.8]),
             unseen(make_hint(0.0, 0.3, 0.0), [0.49, 1.0, 0.5, 0.0, 1.5, -0.1])]
    assert not any(reachable_start(h) for h in blind)
    for k, h in enumerate(blind):
        kind = pool.add(h, k, np.zeros(3), np.zeros((3, 2)), k)
    assert pool.best_kind() is None  # nothing it could reach: wait for another sighting
    for k, xb in enumerate((0.1, -0.1), start=2):  # two with the ball in its mouth
        pool.add(make_hint(0.0, 0.3, xb), k, np.zeros(3), np.zeros((3, 2)), k)
    assert pool.best_kind() == kind and pool.sightings(kind) == [2, 3]
    hint, _ = pool.combined(kind)
    # the median of the reachable starts (with the blind ones it would be w_b 0.45 of 4
    # values 0, 0.45, 0.45, 0.5 -> 0.45 too, but x_b 0.05 and y_b -0.2)
    assert hint.start.obs[:3] == pytest.approx([0.0, -0.4, 0.45])
    with pytest.raises(KeyError, match="no hints"):
        pool.combined((("x_b",), (1,)))


def test_only_novel_gaps_are_explored(make_hint):
    _hint = make_hint
    pool = HintPool()
    for k in range(3):  # seen three times, but over a field the robot moves itself
        pool.add(_hint(0.0, 0.3, 0.0, moved=("h_b",)), k, np.zeros(3), np.zeros((3, 2)), k)
    assert pool.best_kind() is None
    assert pool.best_kind(novel_only=False) == (("h_b",), (1,))


def test_of_two_novel_gaps_seen_as_often_the_longer_is_explored(make_hint):
    import dataclasses

    from sporadic.imitation import MissingLink

    pool = HintPool()
    up = make_hint(0.0, 0.3, 0.0)
    down = make_hint(0.3, 0.0, 0.0)
    down = dataclasses.replace(down, link=MissingLink(30, 34, 1, 0, "votes"),  # a short one
                               goal=dataclasses.replace(down.goal, change=-down.goal.change))
    pool.add(down, 0, np.zeros(3), np.zeros((3, 2)), 0)
    pool.add(up, 1, np.zeros(3), np.zeros((3, 2)), 1)
    assert gap_kind(down) == (("h_b",), (-1,)) and pool.best_kind() == (("h_b",), (1,))
