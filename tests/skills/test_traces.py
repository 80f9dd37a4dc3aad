import numpy as np
import pytest

from sporadic.skills.traces import Traces, make_traces


def _small():
    A = np.array([[0.1, 0.0], [0.0, -0.2], [1.0, 1.0]])
    lengths = np.array([2, 3, 1])
    I = np.arange(12.0).reshape(6, 2)  # noqa: E741
    O = np.arange(18.0).reshape(6, 3) * 0.5  # noqa: E741
    return Traces(A, I, O, lengths, act_names=("v", "omega"), obs_names=("x", "y", "w"))


def test_per_trace_views_match_the_flat_arrays():
    tr = _small()
    assert len(tr) == 3 and tr.n_act == 2 and tr.n_obs == 3
    t1 = tr[1]
    np.testing.assert_array_equal(t1.A, [0.0, -0.2])
    np.testing.assert_array_equal(t1.I, tr.I[2:5])
    np.testing.assert_array_equal(t1.O, tr.O[2:5])
    assert len(t1) == 3
    np.testing.assert_array_equal(tr[-1].O, tr.O[5:6])
    I0, O0 = tr.starts()
    np.testing.assert_array_equal(I0, tr.I[[0, 2, 5]])
    np.testing.assert_array_equal(O0, tr.O[[0, 2, 5]])
    np.testing.assert_array_equal(tr.ends(), tr.O[[1, 4, 5]])
    np.testing.assert_array_equal(tr.trace_ids(), [0, 0, 1, 1, 1, 2])
    assert [len(t) for t in tr] == [2, 3, 1]


def test_slicing_and_index_arrays_give_consistent_subsets():
    tr = _small()
    sub = tr[[2, 0]]
    assert isinstance(sub, Traces)
    np.testing.assert_array_equal(sub.lengths, [1, 2])
    np.testing.assert_array_equal(sub.O, np.vstack([tr.O[5:6], tr.O[0:2]]))
    np.testing.assert_array_equal(sub.A, tr.A[[2, 0]])
    assert sub.act_names == ("v", "omega")
    np.testing.assert_array_equal(tr[1:].lengths, [3, 1])
    np.testing.assert_array_equal(tr[np.array([True, False, True])].lengths, [2, 1])
    with pytest.raises(IndexError):
        tr[3]


def test_truncate_keeps_leading_steps():
    tr = _small()
    cut = tr.truncate([1, 2, 1])
    np.testing.assert_array_equal(cut.O, tr.O[[0, 2, 3, 5]])
    with pytest.raises(ValueError, match=r"\[1, lengths\]"):
        tr.truncate([3, 1, 1])


def test_commands_follow_the_action_kind():
    tr = _small()
    np.testing.assert_allclose(tr.commands(), tr.starts()[0] + tr.A)
    sp = Traces(tr.A, tr.I, tr.O, tr.lengths, action_kind="setpoint")
    np.testing.assert_array_equal(sp.commands(), tr.A)


def test_save_load_round_trip_is_exact(tmp_path):
    tr, _ = make_traces(50, law=lambda S: S[:, :4] * 0.1, rng=3)
    tr = Traces(tr.A, tr.I, tr.O, tr.lengths, act_names=("v", "omega", "paddle", "lift"))
    p = tmp_path / "traces.npz"
    tr.save(p)
    back = Traces.load(p)
    assert back == tr
    assert back.act_names == ("v", "omega", "paddle", "lift")
    # the file holds no pickled objects
    with np.load(p, allow_pickle=False) as f:
        assert set(f.files) == {"A", "I", "O", "lengths", "meta"}


def test_load_rejects_foreign_files(tmp_path):
    p = tmp_path / "x.npz"
    np.savez(p, A=np.zeros((1, 1)))
    with pytest.raises(ValueError, match="missing"):
        Traces.load(p)


def test_concatenate_and_from_list_agree():
    tr = _small()
    both = Traces.concatenate([tr, tr[[1]]])
    np.testing.assert_array_equal(both.lengths, [2, 3, 1, 3])
    rebuilt = Traces.from_list(
        [(t.A, t.I, t.O) for t in tr], act_names=tr.act_names, obs_names=tr.obs_names
    )
    assert rebuilt == tr


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(A=np.zeros((0, 2)), I=np.zeros((0, 2)), O=np.zeros((0, 3)), lengths=[]),
         "no traces"),
        (dict(A=np.zeros((2, 2)), I=np.zeros((5, 2)), O=np.zeros((5, 3)), lengths=[2, 2]),
         "sum\\(lengths\\) = 4"),
        (dict(A=np.zeros((3, 2)), I=np.zeros((4, 2)), O=np.zeros((4, 3)), lengths=[2, 2]),
         "A has 3 rows"),
        (dict(A=np.zeros((2, 2)), I=np.zeros((4, 3)), O=np.zeros((4, 3)), lengths=[2, 2]),
         "actuator columns"),
        (dict(A=np.zeros((2, 2)), I=np.zeros((4, 2)), O=np.zeros((4, 3)), lengths=[4, 0]),
         "at least 1 step"),
        (dict(A=np.zeros((2, 2)), I=np.zeros((4, 2)),
              O=np.where(np.arange(12).reshape(4, 3) == 7, np.nan, 0.0), lengths=[2, 2]),
         "O contains NaN or inf \\(first in row 2\\)"),
        (dict(A=[[np.inf, 0], [0, 0]], I=np.zeros((4, 2)), O=np.zeros((4, 3)), lengths=[2, 2]),
         "A contains NaN"),
        (dict(A=np.zeros(2), I=np.zeros((4, 2)), O=np.zeros((4, 3)), lengths=[2, 2]),
         "A must be 2-dimensional"),
        (dict(A=np.zeros((2, 2)), I=np.zeros((4, 2)), O=np.zeros((4, 3)), lengths=[2, 2],
              action_kind="absolute"), "action_kind"),
        (dict(A=np.zeros((2, 2)), I=np.zeros((4, 2)), O=np.zeros((4, 3)), lengths=[1.5, 2.5]),
         "whole numbers"),
    ],
)
def test_bad_inputs_give_clear_errors(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Traces(**kwargs)


def test_make_traces_is_seeded_and_shaped():
    law = lambda S: 0.3 * S[:, :4]  # noqa: E731
    a, ea = make_traces(30, law=law, rng=7)
    b, eb = make_traces(30, law=law, rng=7)
    assert a == b and np.array_equal(ea, eb)
    assert a.n_act == 4 and a.n_obs == 6
    assert ea.shape == (a.I.shape[0],)
    assert np.all((a.lengths >= 5) & (a.lengths <= 40))
