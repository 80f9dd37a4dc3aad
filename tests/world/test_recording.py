"""Episode recording: round trip, versioning, atomic writes, validation, live recording."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from sporadic.world.recording import (
    FORMAT_NAME,
    FORMAT_VERSION,
    Episode,
    EpisodeFormatError,
    EpisodeRecorder,
)


def _synthetic_episode(t: int = 7, r: int = 2, b: int = 3, d: int = 2, nq: int = 5,
                       nv: int = 4, seed: int = 0) -> Episode:
    rng = np.random.default_rng(seed)
    labels = np.array([["approach_ball", ""], ["lift_ball", "approach_goal"]] * t)[:t, :r]
    return Episode(
        times=0.1 * np.arange(1, t + 1),
        robot_pose=rng.normal(size=(t, r, 3)),
        actuators=rng.normal(size=(t, r, 4)),
        commands=rng.normal(size=(t, r, 4)),
        clipped=rng.random((t, r)) < 0.3,
        obs=rng.normal(size=(t, r, 6)),
        ball_in_view=rng.random((t, r)) < 0.5,
        charger=rng.normal(size=(t, r, 2)),
        battery=rng.random((t, r)),
        drives=rng.random((t, r, d)),
        wellbeing=rng.random((t, r)),
        balls=rng.normal(size=(t, b, 3)),
        labels=labels,
        qpos=rng.normal(size=(t, nq)),
        qvel=rng.normal(size=(t, nv)),
        header={"drive_names": ["task", "energy"][:d], "control_dt": 0.1,
                "meta": {"seed": 3, "note": "ünïcode"}},
    )


def _assert_same(a: Episode, b: Episode) -> None:
    for name in ("times", "robot_pose", "actuators", "commands", "clipped", "obs",
                 "ball_in_view", "charger", "battery", "drives", "wellbeing", "balls",
                 "labels", "qpos", "qvel"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype.kind == y.dtype.kind, name
        assert np.array_equal(x, y), name


def test_save_load_round_trip_is_exact(tmp_path):
    ep = _synthetic_episode()
    path = ep.save(tmp_path / "sub" / "ep")
    assert path.name == "ep.npz" and path.is_file()
    back = Episode.load(path)
    _assert_same(ep, back)
    assert back.header["format"] == FORMAT_NAME
    assert back.header["version"] == FORMAT_VERSION
    assert back.header["meta"] == {"seed": 3, "note": "ünïcode"}
    assert back.drive_names == ("task", "energy")
    assert back.labels[1, 1] == "approach_goal"


def test_save_is_atomic_and_leaves_no_temp_files(tmp_path):
    path = tmp_path / "ep.npz"
    path.write_bytes(b"old contents")
    _synthetic_episode(seed=1).save(path)
    assert sorted(os.listdir(tmp_path)) == ["ep.npz"]
    _assert_same(Episode.load(path), _synthetic_episode(seed=1))


def test_failed_save_keeps_the_old_file(tmp_path, monkeypatch):
    path = _synthetic_episode(seed=1).save(tmp_path / "ep.npz")
    before = path.read_bytes()

    def boom(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez_compressed", boom)
    with pytest.raises(OSError, match="disk full"):
        _synthetic_episode(seed=2).save(path)
    assert path.read_bytes() == before
    assert sorted(os.listdir(tmp_path)) == ["ep.npz"]


def _rewrite_header(path, mutate):
    with np.load(path, allow_pickle=False) as npz:
        arrays = {k: npz[k] for k in npz.files}
    header = json.loads(bytes(arrays["header"]).decode())
    mutate(header)
    arrays["header"] = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)
    np.savez(path, **arrays)


def test_newer_version_raises_clear_error(tmp_path):
    path = _synthetic_episode().save(tmp_path / "ep.npz")
    _rewrite_header(path, lambda h: h.update(version=FORMAT_VERSION + 1))
    with pytest.raises(EpisodeFormatError, match=rf"version {FORMAT_VERSION + 1}.*upgrade"):
        Episode.load(path)


def test_foreign_files_raise_clear_errors(tmp_path):
    other = tmp_path / "other.npz"
    np.savez(other, x=np.zeros(3))
    with pytest.raises(EpisodeFormatError, match="no header"):
        Episode.load(other)
    path = _synthetic_episode().save(tmp_path / "ep.npz")
    _rewrite_header(path, lambda h: h.update(format="something-else"))
    with pytest.raises(EpisodeFormatError, match="not a sporadic-episode"):
        Episode.load(path)
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip")
    with pytest.raises(EpisodeFormatError, match="cannot read"):
        Episode.load(junk)


def test_inconsistent_shapes_are_rejected_with_the_field_name():
    ep = _synthetic_episode()
    fields = {n: getattr(ep, n) for n in ("times", "robot_pose", "actuators", "commands",
                                          "clipped", "obs", "ball_in_view", "charger",
                                          "battery", "drives", "wellbeing", "balls", "labels",
                                          "qpos", "qvel")}
    bad = dict(fields, obs=fields["obs"][:, :, :5])
    with pytest.raises(ValueError, match="Episode.obs must have shape"):
        Episode(**bad, header=ep.header)
    bad = dict(fields, balls=fields["balls"][:-1])
    with pytest.raises(ValueError, match="Episode.balls has T=6"):
        Episode(**bad, header=ep.header)
    nan = fields["qpos"].copy()
    nan[2, 1] = np.nan
    with pytest.raises(ValueError, match="qpos must be finite"):
        Episode(**dict(fields, qpos=nan), header=ep.header)
    with pytest.raises(TypeError, match="clipped must be a bool"):
        Episode(**dict(fields, clipped=fields["clipped"].astype(int)), header=ep.header)
    with pytest.raises(ValueError, match="strictly increasing"):
        Episode(**dict(fields, times=fields["times"][::-1]), header=ep.header)


def test_step_slice_keeps_header_and_steps():
    ep = _synthetic_episode()
    part = ep.step_slice(2, 5)
    assert len(part) == 3
    assert np.array_equal(part.qpos, ep.qpos[2:5])
    assert part.header == ep.header


def test_recorder_without_steps_raises():
    with pytest.raises(ValueError, match="no step recorded"):
        EpisodeRecorder().episode()


# --------------------------------------------------------------------------- live world
def _run(world, steps, seed):
    from sporadic.world import World  # noqa: F401  (import check)

    world.reset(seed=seed)
    rec = EpisodeRecorder(meta={"seed": seed})
    rng = np.random.default_rng(seed)
    for k in range(steps):
        cmd = np.column_stack([
            rng.uniform(-0.3, 1.5, world.n_robots),  # v above 1.2 m/s gets clipped
            rng.uniform(-1.0, 1.0, world.n_robots),
            np.ones(world.n_robots),
            np.zeros(world.n_robots),
        ])
        report = world.step(cmd)
        labels = ["approach_ball" if k < steps // 2 else "approach_goal"] + [None] * (
            world.n_robots - 1
        )
        rec.record(world, cmd, labels, report=report)
    return rec.episode()


def test_recording_a_world_run_logs_every_field_consistently(tmp_path):
    from sporadic.world import OBS_FIELDS, World, WorldConfig

    world = World(WorldConfig(n_robots=2, n_balls=2))
    ep = _run(world, 12, seed=4)
    assert len(ep) == 12 and ep.n_robots == 2 and ep.n_balls == 2
    assert np.allclose(ep.times, 0.1 * np.arange(1, 13))
    assert ep.header["obs_fields"] == list(OBS_FIELDS)
    assert ep.header["world_config"]["n_robots"] == 2
    assert ep.drive_names == ("task", "energy")
    # the last row is the world's state now
    for i in range(2):
        assert np.array_equal(ep.robot_pose[-1, i], world.robot_pose(i))
        assert np.array_equal(ep.obs[-1, i], world.perceive(i).vector())
        assert ep.wellbeing[-1, i] == world.wellbeing(i).value
    assert np.array_equal(ep.balls[-1], world.ball_positions())
    assert ep.clipped[:, 0].any()  # v > 1.2 was clipped and that was logged
    assert set(ep.labels[:, 0]) == {"approach_ball", "approach_goal"}
    assert set(ep.labels[:, 1]) == {""}
    back = Episode.load(ep.save(tmp_path / "run.npz"))
    _assert_same(ep, back)
    assert back.world_config() == world.config


def test_recorded_qpos_replays_the_exact_poses():
    import mujoco

    from sporadic.world import World

    world = World()
    ep = _run(world, 8, seed=2)
    data = mujoco.MjData(world.model)
    for k in (0, 3, 7):
        data.qpos[:] = ep.qpos[k]
        mujoco.mj_forward(world.model, data)
        world_pose = ep.robot_pose[k, 0]
        body = world.model.body("robot0").id
        assert np.allclose(data.xpos[body][:2], world_pose[:2], atol=1e-12)


def test_same_seed_records_identical_episodes():
    from sporadic.world import World

    a = _run(World(), 10, seed=7)
    b = _run(World(), 10, seed=7)
    _assert_same(a, b)


def test_record_rejects_bad_commands_and_labels():
    from sporadic.world import World

    world = World()
    rec = EpisodeRecorder()
    world.step(np.zeros((1, 4)))
    with pytest.raises(ValueError, match=r"commands must have shape \(1, 4\)"):
        rec.record(world, np.zeros((2, 4)))
    with pytest.raises(ValueError, match="one entry per robot"):
        rec.record(world, np.zeros((1, 4)), labels=["a", "b"])
    rec.record(world, np.zeros((1, 4)), labels="lift_ball")
    assert rec.episode().labels.tolist() == [["lift_ball"]]
