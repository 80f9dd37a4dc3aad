import math

import mujoco
import numpy as np
import pytest

from sporadic.world import (
    ACTUATOR_HIGH,
    ACTUATOR_LOW,
    CONTROL_DT,
    SimulationDiverged,
    World,
    WorldConfig,
)
from sporadic.world._mjcf import (
    BALL_RADIUS,
    LIFT_TRAVEL,
    TRACK,
    V_MAX,
    WHEEL_RADIUS,
    WHEEL_SPEED_MAX,
    build_mjcf,
)


@pytest.fixture(scope="module")
def world():
    return World()


@pytest.fixture(scope="module")
def world3():
    return World(WorldConfig(n_robots=3, n_balls=3))


def _open(n=1):
    c = np.zeros((n, 4))
    c[:, 2] = 1.0
    return c


def test_model_names_and_solver_settings_follow_the_contract():
    m = mujoco.MjModel.from_xml_string(build_mjcf(2, 2))
    for i in range(2):
        m.body(f"robot{i}")
        m.camera(f"robot{i}_cam")
        for a in ("wheel_l", "wheel_r", "paddle", "lift"):
            m.actuator(f"robot{i}_{a}")
    for j in range(2):
        m.body(f"ball{j}")
        g = m.geom(f"ball{j}_geom")
        assert g.rgba.tolist() == pytest.approx([1.0, 0.45, 0.0, 1.0])
        assert g.condim[0] == 6 and g.size[0] == pytest.approx(BALL_RADIUS)
        assert m.body_mass[m.body(f"ball{j}").id] == pytest.approx(0.43)
    m.body("platform")
    m.site("charger")
    m.camera("overview")
    assert m.opt.timestep == 0.002
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    assert m.opt.impratio == 10 and m.opt.ls_iterations >= 20
    assert m.opt.solver == mujoco.mjtSolver.mjSOL_NEWTON
    # nothing but the balls is saturated orange (the vision engineer relies on it)
    orange = np.all(np.isclose(m.geom_rgba, [1.0, 0.45, 0.0, 1.0]), axis=1)
    assert orange.sum() == 2


def test_robot_mass_and_centre_of_mass_behind_the_axle(world):
    m, d = world.model, world.data
    rid = m.body("robot0").id
    assert 8.0 <= m.body_subtreemass[rid] <= 10.0
    world.reset(robot_poses=[[0.0, 0.0, 0.0]], ball_positions=[[3.0, -3.0]])
    com_x = d.subtree_com[rid][0] - world.robot_pose(0)[0]
    assert -0.15 < com_x < -0.01


def test_control_dt_must_be_integer_multiple_of_timestep():
    with pytest.raises(ValueError, match="integer multiple"):
        WorldConfig(control_dt=0.105)
    assert WorldConfig(control_dt=0.1).n_substeps == 50


def test_bad_config_values_raise_named_errors():
    with pytest.raises(ValueError, match="n_robots"):
        WorldConfig(n_robots=0)
    with pytest.raises(ValueError, match="platform_height"):
        WorldConfig(platform_height=0.45)
    with pytest.raises(TypeError, match="WorldConfig"):
        World(config={"n_robots": 1})


def test_reset_with_given_poses_places_robot_and_ball(world):
    world.reset(robot_poses=[[1.0, -2.0, 0.5]], ball_positions=[[2.0, 2.0]])
    assert world.robot_pose(0) == pytest.approx([1.0, -2.0, 0.5], abs=1e-9)
    assert world.ball_position(0) == pytest.approx([2.0, 2.0, BALL_RADIUS])
    assert world.time == 0.0


def test_random_starts_are_apart_and_off_the_platform(world3):
    for seed in range(20):
        world3.reset(seed=seed)
        poses = world3.robot_poses()
        balls = world3.ball_positions()
        for a in range(3):
            for b in range(a + 1, 3):
                assert np.hypot(*(poses[a, :2] - poses[b, :2])) >= 1.0
                assert np.hypot(*(balls[a, :2] - balls[b, :2])) >= 3 * BALL_RADIUS
            assert np.min(np.hypot(*(poses[:, :2] - balls[a, :2]).T)) >= 0.7
            assert world3.arena.platform_gap(balls[a, :2]) >= 0.35
            assert world3.arena.platform_gap(poses[a, :2]) >= 0.7
        assert np.all(np.abs(poses[:, :2]) <= 4.5)


def _rollout(world, seed, n=30):
    world.reset(seed=seed)
    rng = np.random.default_rng(123)
    out = []
    for _ in range(n):
        c = rng.uniform(ACTUATOR_LOW, ACTUATOR_HIGH, size=(world.n_robots, 4))
        world.step(c)
        out.append(world.data.qpos.copy())
    return np.array(out)


def test_same_seed_gives_bit_identical_trajectory(world3):
    a = _rollout(world3, 7)
    b = _rollout(world3, 7)
    assert np.array_equal(a, b)
    c = _rollout(world3, 8)
    assert not np.array_equal(a, c)


def test_step_advances_control_dt(world):
    world.reset(seed=0)
    world.step(_open())
    assert world.time == pytest.approx(CONTROL_DT)


@pytest.mark.parametrize(
    "bad, match",
    [
        (np.zeros((2, 4)), "shape"),
        (np.zeros((1, 3)), "shape"),
        (np.array([[np.nan, 0, 1, 0]]), r"commands\[0, 0\] \(v\)"),
        (np.array([[0, np.inf, 1, 0]]), "omega"),
    ],
)
def test_bad_commands_raise_value_error_naming_the_argument(world, bad, match):
    world.reset(seed=0)
    with pytest.raises(ValueError, match=match):
        world.step(bad)
    assert world.time == 0.0


def test_out_of_range_commands_are_clipped_and_reported(world):
    world.reset(seed=0)
    r = world.step(np.array([[5.0, 0.0, 2.0, -1.0]]))
    assert r.clipped.tolist() == [[True, False, True, True]]
    assert world.last_commands[0].tolist() == [V_MAX, 0.0, 1.0, 0.0]
    r = world.step(np.array([[0.5, 0.1, 0.5, 0.2]]))
    assert not r.any_clipped


def test_wheel_saturation_scales_v_and_omega_together_and_reports_both(world):
    world.reset(seed=0)
    r = world.step(np.array([[1.2, 5.0, 1.0, 0.0]]))
    assert r.clipped[0, :2].tolist() == [True, True]
    v, w = world.last_commands[0, :2]
    assert w / v == pytest.approx(5.0 / 1.2)
    wheel = (abs(v) + abs(w) * TRACK / 2) / WHEEL_RADIUS
    assert wheel == pytest.approx(WHEEL_SPEED_MAX)


def test_differential_drive_reaches_commanded_speeds(world):
    world.reset(robot_poses=[[-3.0, -1.0, 0.0]], ball_positions=[[-3.0, 3.0]])
    for _ in range(20):
        world.step(np.array([[0.5, 0.0, 1.0, 0.0]]))
    assert world.actuator_values(0)[0] == pytest.approx(0.5, abs=0.02)
    x0 = world.robot_pose(0)[0]
    for _ in range(10):
        world.step(np.array([[0.5, 0.0, 1.0, 0.0]]))
    assert world.robot_pose(0)[0] - x0 == pytest.approx(0.5, abs=0.03)
    world.reset(robot_poses=[[-3.0, -1.0, 0.0]], ball_positions=[[-3.0, 3.0]])
    for _ in range(20):
        world.step(np.array([[0.0, 1.0, 1.0, 0.0]]))
    assert world.actuator_values(0)[1] == pytest.approx(1.0, abs=0.05)


def test_acceleration_is_limited(world):
    world.reset(robot_poses=[[-3.0, -1.0, 0.0]], ball_positions=[[-3.0, 3.0]])
    world.step(np.array([[V_MAX, 0.0, 1.0, 0.0]]))
    # 1 m/s^2 wheel acceleration: at most ~0.1 m/s after 0.1 s
    assert world.actuator_values(0)[0] <= 0.12


def test_lift_and_paddles_follow_commands(world):
    world.reset(robot_poses=[[0.0, 0.0, 0.0]], ball_positions=[[3.0, 3.8]])
    for _ in range(25):
        world.step(np.array([[0.0, 0.0, 0.0, 0.45]]))
    v, w, paddle, lift = world.actuator_values(0)
    assert lift == pytest.approx(0.45, abs=0.01)
    assert paddle == pytest.approx(0.0, abs=0.02)
    assert LIFT_TRAVEL == 0.5


def test_grip_lift_and_ball_in_gripper(world):
    world.reset(robot_poses=[[0.0, 0.0, 0.0]], ball_positions=[[0.33, 0.0]])
    assert world.ball_in_gripper(0) is None  # paddles open
    for _ in range(10):
        world.step(np.array([[0.0, 0.0, 0.0, 0.0]]))
    assert world.ball_in_gripper(0) == 0
    for _ in range(20):
        world.step(np.array([[0.0, 0.0, 0.0, 0.4]]))
    assert world.ball_position(0)[2] == pytest.approx(BALL_RADIUS + 0.4, abs=0.02)
    for _ in range(20):
        world.step(np.array([[0.4, 0.5, 0.0, 0.4]]))
    assert world.ball_in_gripper(0) == 0
    assert world.perceive(0).h_b == pytest.approx(0.39, abs=0.02)


def test_ball_on_platform_and_delivery_raise_task_satisfaction(world):
    cx, cy = world.platform_center
    world.reset(robot_poses=[[cx - 2.0, cy, 0.0]], ball_positions=[[cx - 1.67, cy]])
    for _ in range(10):
        world.step(np.array([[0.0, 0.0, 0.0, 0.0]]))
    for _ in range(20):
        world.step(np.array([[0.0, 0.0, 0.0, 0.4]]))
    while world.robot_pose(0)[0] < cx - 0.72:
        world.step(np.array([[0.3, 0.0, 0.0, 0.4]]))
    before = world.wellbeing(0).satisfaction[0]
    deliveries = []
    for _ in range(20):
        deliveries += world.step(np.array([[0.0, 0.0, 1.0, 0.4]])).deliveries
    assert world.ball_on_platform(0)
    assert world.balls_on_platform().tolist() == [True]
    assert world.ball_resting_on_platform(0)
    assert deliveries == [(0, 0)]
    assert world.wellbeing(0).satisfaction[0] > before + 0.7


def test_ball_cannot_be_pushed_onto_platform(world):
    cx, cy = world.platform_center
    world.reset(robot_poses=[[cx - 2.0, cy, 0.0]], ball_positions=[[cx - 1.67, cy]])
    for _ in range(80):
        world.step(np.array([[0.6, 0.0, 1.0, 0.0]]))
    assert not world.ball_on_platform(0)
    assert world.balls_on_platform().dtype == bool and not world.balls_on_platform().any()
    assert world.ball_position(0)[2] == pytest.approx(BALL_RADIUS, abs=0.01)


def test_divergence_raises_simulation_diverged(world):
    world.reset(seed=0)
    world.data.qvel[0] = 1e12  # far beyond mjMAXVAL: MuJoCo warns and resets
    with pytest.raises(SimulationDiverged, match="BADQVEL|BADQACC"):
        world.step(_open())
    world.reset(seed=0)
    world.step(_open())  # a reset world steps again


def test_tipped_robot_is_reported_every_step(world):
    world.reset(robot_poses=[[0.0, 0.0, 0.0]], ball_positions=[[3.0, -3.0]])
    r = world.step(_open())
    assert not r.any_tipped and not world.is_tipped(0)
    a = world._robot_qpos[0]
    q = (math.cos(math.pi / 4), math.sin(math.pi / 4), 0.0, 0.0)  # rolled 90 deg onto its side
    world.data.qpos[a + 2] = 0.25
    world.data.qpos[a + 3 : a + 7] = q
    mujoco.mj_forward(world.model, world.data)
    for _ in range(3):
        r = world.step(_open())
        assert r.tipped.tolist() == [True]


def test_queries_reject_bad_indices(world):
    with pytest.raises(ValueError, match="robot index"):
        world.robot_pose(1)
    with pytest.raises(ValueError, match="ball index"):
        world.ball_position(-1)


def test_battery_drains_with_motion_and_recharges_on_charger(world):
    cx, cy = world.charger_center
    world.reset(robot_poses=[[0.0, 0.0, 0.0]], ball_positions=[[3.0, -3.0]])
    for _ in range(50):
        world.step(np.array([[0.8, 0.0, 1.0, 0.0]]))
    moving = 1.0 - world.perceive(0).battery
    world.reset(robot_poses=[[0.0, 0.0, 0.0]], ball_positions=[[3.0, -3.0]])
    for _ in range(50):
        world.step(_open())
    idle = 1.0 - world.perceive(0).battery
    assert moving > 2 * idle > 0
    world.energy_drives[0].initial = 0.5
    world.reset(robot_poses=[[cx, cy, 0.0]], ball_positions=[[3.0, -3.0]])
    world.energy_drives[0].initial = 1.0
    for _ in range(10):
        world.step(_open())
    assert world.perceive(0).battery > 0.5 + 0.01


def test_empty_battery_stops_the_wheels(world):
    world.reset(robot_poses=[[0.0, 0.0, 0.0]], ball_positions=[[3.0, -3.0]])
    world.energy_drives[0].battery = 0.0
    for _ in range(10):
        r = world.step(np.array([[1.0, 0.0, 1.0, 0.0]]))
    assert r.battery_empty.tolist() == [True]
    assert abs(world.robot_pose(0)[0]) < 0.01


def _paddle_robot_contacts(world):
    """(gripper geom's robot, other robot) pairs in contact now (paddles and plate)."""
    m, d = world.model, world.data
    root = m.body_rootid
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, int(b)) or "" for b in root]
    out = set()
    for c in d.contact[:d.ncon]:
        for g, h in ((c.geom1, c.geom2), (c.geom2, c.geom1)):
            gn = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or ""
            a, b = names[m.geom_bodyid[g]], names[m.geom_bodyid[h]]
            if ("_paddle_" in gn or gn.endswith("_plate")) and b.startswith("robot") and a != b:
                out.add((a, b))
    return out


@pytest.mark.parametrize("hit", [True, False])
def test_paddles_hit_other_robots_only_when_asked_and_balls_always(hit):
    """Two robots drive head-on into each other with open paddles, then one grips and lifts
    a ball: with ``paddles_hit_robots=False`` no paddle touches the other robot, their bodies
    still stop each other, and the grip is the same."""
    w = World(WorldConfig(n_robots=2, n_balls=1, paddles_hit_robots=hit))
    w.reset(robot_poses=[[-0.6, 0.0, 0.0], [0.6, 0.0, math.pi]], ball_positions=[[0.0, 3.0]])
    seen = set()
    for _ in range(30):
        w.step(np.array([[0.3, 0.0, 1.0, 0.0], [0.3, 0.0, 1.0, 0.0]]))
        seen |= _paddle_robot_contacts(w)
    gap = np.linalg.norm(w.robot_pose(0)[:2] - w.robot_pose(1)[:2])
    assert bool(seen) == hit
    assert 0.3 < gap < 1.2  # they met and did not pass through each other
    # the grip of the world's own test, with the same result either way
    w.reset(robot_poses=[[0.0, 0.0, 0.0], [-3.0, 3.0, 0.0]], ball_positions=[[0.33, 0.0]])
    for _ in range(10):
        w.step(np.array([[0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]]))
    assert w.ball_in_gripper(0) == 0
    for _ in range(20):
        w.step(np.array([[0.0, 0.0, 0.0, 0.4], [0.0, 0.0, 1.0, 0.0]]))
    assert w.ball_position(0)[2] == pytest.approx(BALL_RADIUS + 0.4, abs=0.02)


@pytest.mark.parametrize("hit", [True, False])
def test_robots_face_to_face_turn_free_only_without_gripper_contacts(hit):
    """Two robots face to face, gripper to gripper, both turning in place at full rate for
    4 s: with the gripper colliding (paddles and pusher plates) they stay locked (as two
    robots of the society's seed 102 did against a wall until their batteries ran empty);
    with ``paddles_hit_robots=False`` each turns away."""
    w = World(WorldConfig(n_robots=2, n_balls=1, paddles_hit_robots=hit))
    w.reset(robot_poses=[[0.0, -0.21, math.pi / 2], [0.0, 0.21, -math.pi / 2]],
            ball_positions=[[3.0, -3.0]])
    yaw0 = [w.robot_pose(i)[2] for i in range(2)]
    for _ in range(40):
        w.step(np.array([[0.0, 1.5, 1.0, 0.0], [0.0, -1.5, 1.0, 0.0]]))
    turned = [abs(float(np.angle(np.exp(1j * (w.robot_pose(i)[2] - yaw0[i]))))) for i in (0, 1)]
    if hit:
        assert max(turned) < 0.2
    else:
        assert min(turned) > 1.0


def test_the_default_arena_is_built_as_before_paddles_hit_robots():
    m = mujoco.MjModel.from_xml_string(build_mjcf(3, 2))  # MuJoCo's defaults: all 1/1
    bits = zip(m.geom_contype.tolist(), m.geom_conaffinity.tolist(), strict=True)
    assert set(bits) == {(0, 0), (1, 1)}
    assert 'contype="4" conaffinity="0"' in build_mjcf(3, 2, paddles_hit_robots=False)
    with pytest.raises(ValueError, match="paddles_hit_robots"):
        WorldConfig(paddles_hit_robots="no")
