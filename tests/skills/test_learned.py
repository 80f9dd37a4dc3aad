"""LearnedSkill: the learned action law applied, its stopping rule, its file format."""

import json

import numpy as np
import pytest

from sporadic.skills import LearnedSkill, SkillLearner, make_traces


def linear_law(S):
    return np.column_stack(
        [0.5 * S[:, 4] - 0.3 * S[:, 5], 0.2 * S[:, 0] + 0.1, np.full(len(S), 0.3), 0 * S[:, 0]]
    )


def mixed_law(S):
    """Actuator 0 quadratic, 1 linear, 2 constant, 3 zero -- in the situation."""
    return np.column_stack(
        [0.3 * S[:, 4] ** 2 - 0.2 * S[:, 4] * S[:, 5] + 0.1, 0.4 * S[:, 6] - 0.1 * S[:, 1],
         np.full(len(S), -0.25), 0 * S[:, 0]]
    )


def _fresh_situations(law, latent_dim, n=300, seed=99):
    tr, _ = make_traces(n, law=law, latent_dim=latent_dim, rng=seed)
    I0, O0 = tr.starts()
    return I0, O0, np.hstack([I0, O0])


def hand_skill(**kw):
    """Two actuators, three observations; the situation is (o_0, o_1) itself (identity PCA):
    A_0 = 0.5 + 2 z_0, A_1 = -z_1."""
    args = dict(
        error=lambda obs: float(abs(np.asarray(obs)[0])),
        situation_index=np.array([2, 3]),
        scaler_mean=np.zeros(2), scaler_scale=np.ones(2), pca_mean=np.zeros(2),
        components=np.eye(2),
        powers=[np.array([[0, 0], [1, 0]]), np.array([[0, 1]])],
        coefs=[np.array([0.5, 2.0]), np.array([-1.0])],
        act_names=("v", "w"), obs_names=("a", "b", "c"),
    )
    args.update(kw)
    return LearnedSkill("hand", **args)


def _obs_error(obs):
    v = obs.vector() if hasattr(obs, "vector") else np.asarray(obs)
    return float(np.abs(v[0]))


def test_learned_skill_acts_like_the_learner_and_survives_save_load(tmp_path):
    tr, e = make_traces(800, law=mixed_law, latent_dim=2, rng=15, action_noise=0.01)
    sl = SkillLearner(error_threshold=0.03, cluster_threshold=0.3, random_state=0).fit(tr, e)
    sk = sl.to_skill("toy", _obs_error, goal_error=0.01, patience=3, error_name="abs_o0")
    I0, O0, _ = _fresh_situations(mixed_law, 2, n=200)
    Z = sl.transform(I0, O0)
    inside = np.all((Z >= sl.z_range_[0]) & (Z <= sl.z_range_[1]), axis=1)
    A = sk.action(I0, O0)
    np.testing.assert_allclose(A[inside], sl.predict(I0, O0)[inside], atol=1e-12)
    cmd = np.array([sk.act(o, i) for i, o in zip(I0, O0, strict=True)])
    np.testing.assert_allclose(cmd, I0 + A, atol=1e-12)  # delta actions
    assert cmd.shape == (200, 4)

    p = tmp_path / "skill.npz"
    sk.save(p)
    back = LearnedSkill.load(p, error=_obs_error)
    np.testing.assert_array_equal(back.action(I0, O0), A)
    np.testing.assert_array_equal(
        np.array([back.act(o, i) for i, o in zip(I0, O0, strict=True)]), cmd
    )
    assert back.name == "toy" and back.degrees == sk.degrees == tuple(sl.degrees_)
    assert back.error_name == "abs_o0" and back.goal_error == 0.01 and back.patience == 3
    with np.load(p, allow_pickle=False) as f:  # nothing pickled
        assert "meta" in f.files


def test_learned_skill_clips_instead_of_extrapolating():
    tr, e = make_traces(400, law=mixed_law, latent_dim=2, rng=16)
    sl = SkillLearner(cluster_threshold=0.0, random_state=0).fit(tr, e)
    sk = sl.to_skill("toy", _obs_error)
    far = sk.action(np.full((1, 4), 1e3), np.full((1, 6), -1e3))
    assert np.all(far >= sl.action_range_[0] - 1e-12) and np.all(far <= sl.action_range_[1] + 1e-12)


def test_learned_skill_stops_at_goal_or_when_error_stalls():
    tr, e = make_traces(300, law=linear_law, rng=17)
    sk = SkillLearner(cluster_threshold=0.0).fit(tr, e).to_skill(
        "toy", _obs_error, goal_error=0.1, patience=2
    )
    sk.start(np.array([1.0, 0, 0, 0, 0, 0]))
    assert not sk.done(np.array([0.8, 0, 0, 0, 0, 0]))  # improving
    assert not sk.done(np.array([0.9, 0, 0, 0, 0, 0]))  # 1 step without improvement
    assert sk.done(np.array([0.85, 0, 0, 0, 0, 0]))  # 2 steps: patience exhausted
    sk.start(np.array([1.0, 0, 0, 0, 0, 0]))
    assert sk.done(np.array([0.05, 0, 0, 0, 0, 0]))  # goal reached
    with pytest.raises(ValueError, match="patience"):
        sk.__class__.from_learner(SkillLearner(cluster_threshold=0.0).fit(tr, e), name="x",
                                  error=_obs_error, patience=0)


def test_a_hand_built_law_gives_the_worked_action_and_command():
    sk = hand_skill()
    I = np.array([[0.1, 0.2], [0.0, 0.0]])  # noqa: E741
    O = np.array([[0.25, -0.5, 9.0], [1.0, 2.0, 0.0]])  # noqa: E741
    np.testing.assert_allclose(sk.action(I, O), [[1.0, 0.5], [2.5, -2.0]])
    np.testing.assert_allclose(sk.command(I, O), I + [[1.0, 0.5], [2.5, -2.0]])  # delta
    np.testing.assert_allclose(sk.act(O[0], I[0]), [1.1, 0.7])
    assert sk.degrees == (1, 1) and sk.n_act == 2
    setpoint = hand_skill(action_kind="setpoint")
    np.testing.assert_allclose(setpoint.command(I, O), [[1.0, 0.5], [2.5, -2.0]])


def test_clipping_keeps_the_situation_in_the_training_box_and_the_action_in_its_range():
    box = np.array([[-1.0, -1.0], [1.0, 1.0]])
    far = (np.zeros((1, 2)), np.array([[5.0, -3.0, 0.0]]))
    np.testing.assert_allclose(hand_skill(z_range=box).action(*far), [[2.5, 1.0]])
    np.testing.assert_allclose(hand_skill(z_range=box, clip=False).action(*far), [[10.5, 3.0]])
    limited = hand_skill(action_range=np.array([[0.0, 0.0], [2.0, 2.0]]))
    np.testing.assert_allclose(limited.action(*far), [[2.0, 2.0]])


def test_a_hand_built_skill_survives_save_and_load_bit_for_bit(tmp_path):
    sk = hand_skill(z_range=np.array([[-1.0, -1.0], [1.0, 1.0]]), goal_error=0.2,
                    error_name="abs_a")
    sk.save(tmp_path / "s.npz")
    back = LearnedSkill.load(tmp_path / "s.npz", error=sk._error)
    O = np.random.default_rng(0).normal(size=(50, 3))  # noqa: E741
    I = np.zeros((50, 2))  # noqa: E741
    np.testing.assert_array_equal(back.action(I, O), sk.action(I, O))
    with np.load(tmp_path / "s.npz", allow_pickle=False) as f:
        meta = json.loads(str(f["meta"]))
    assert meta["situation_columns"] == ["a", "b"] and meta["degrees"] == [1, 1]


def test_load_refuses_a_file_that_is_not_a_learned_skill(tmp_path):
    np.savez(tmp_path / "other.npz", x=np.zeros(2))
    with pytest.raises(ValueError, match="not a learned-skill file"):
        LearnedSkill.load(tmp_path / "other.npz", error=abs)
    old = json.dumps({"format": "sporadic.learned_skill/0"})
    np.savez(tmp_path / "old.npz", meta=np.array(old))
    with pytest.raises(ValueError, match="this version reads 'sporadic.learned_skill/1'"):
        LearnedSkill.load(tmp_path / "old.npz", error=abs)


@pytest.mark.parametrize("kw, error, match", [
    ({"error": 3.0}, TypeError, "error must be callable"),
    ({"action_kind": "absolute"}, ValueError, "action_kind must be one of"),
    ({"patience": 0}, ValueError, "patience must be a positive integer"),
    ({"coefs": [np.array([0.5, 2.0])]}, ValueError, "one polynomial per actuator"),
    ({"powers": [np.array([[0, 0, 0]]), np.array([[0, 1]])]}, ValueError, "polynomial 0"),
    ({"scaler_mean": np.zeros(3)}, ValueError, r"scaler_mean has shape \(3,\); expected \(2,\)"),
    ({"components": np.eye(2, 3)}, ValueError, "components has shape"),
])
def test_inconsistent_arrays_are_refused_naming_the_part(kw, error, match):
    with pytest.raises(error, match=match):
        hand_skill(**kw)


def test_a_situation_of_the_wrong_width_is_refused():
    with pytest.raises(ValueError, match="expected I with 2 and O with 3 columns"):
        hand_skill().action(np.zeros((1, 2)), np.zeros((1, 6)))
