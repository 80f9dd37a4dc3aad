import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import norm

from sporadic.skills.votes import VoteModel, delta_errors, step_votes


def test_cdf_votes_are_calibrated_on_the_skills_own_steps():
    rng = np.random.default_rng(0)
    own = rng.gamma(3.0, 0.02, size=5000) * -1.0  # skewed progress per step
    vm = VoteModel().fit(own)
    fresh = rng.gamma(3.0, 0.02, size=20000) * -1.0
    v = vm.vote_deltas(fresh)
    for p in (0.05, 0.1, 0.25, 0.5, 0.75, 0.9, 0.95):
        assert abs(np.mean(v <= p) - p) < 0.02, p


def test_cdf_vote_matches_the_closed_form_tail_probability():
    rng = np.random.default_rng(1)
    vm = VoteModel().fit(rng.normal(-0.1, 0.03, size=20000))
    x = np.linspace(-0.2, 0.0, 21)
    np.testing.assert_allclose(vm.vote_deltas(x), norm.sf(x, -0.1, 0.03), atol=0.01)


def test_better_steps_vote_higher_and_no_progress_or_wrong_way_votes_low():
    rng = np.random.default_rng(2)
    for method in ("cdf", "ratio"):
        vm = VoteModel(method).fit(rng.normal(-0.05, 0.01, 3000), rng.normal(0.0, 0.02, 3000))
        x = np.linspace(-0.2, 0.1, 301)
        v = vm.vote_deltas(x)
        assert np.all(np.diff(v) <= 1e-12), method  # monotone: more progress, higher vote
        assert vm.vote_deltas(np.array([-0.08]))[0] > 0.95, method
        assert vm.vote_deltas(np.array([0.0]))[0] < 0.05, method
        assert vm.vote_deltas(np.array([0.05]))[0] < 0.01, method


def test_ratio_votes_are_reliable_on_a_held_out_mixture():
    rng = np.random.default_rng(3)
    mk_own = lambda n: rng.normal(-0.04, 0.02, n)  # noqa: E731
    mk_null = lambda n: rng.normal(0.0, 0.03, n)  # noqa: E731
    vm = VoteModel("ratio", prior=0.5).fit(mk_own(5000), mk_null(5000))
    own, null = mk_own(20000), mk_null(20000)
    v = vm.vote_deltas(np.concatenate([own, null]))
    truth = np.concatenate([np.ones(20000), np.zeros(20000)])
    bins = np.linspace(0, 1, 11)
    which = np.clip(np.digitize(v, bins) - 1, 0, 9)
    for b in range(10):
        m = which == b
        if m.sum() > 500:
            assert abs(truth[m].mean() - v[m].mean()) < 0.05, b


def test_noise_widens_the_kernel():
    rng = np.random.default_rng(4)
    own = rng.normal(-0.05, 0.005, 4000)
    vm0, vm1 = VoteModel().fit(own), VoteModel(noise_std=0.02).fit(own)
    # with observation noise 0.02, a noisy step of the skill is calibrated again
    noisy = rng.normal(-0.05, 0.005, 20000) + rng.normal(0, 0.02, 20000)
    assert abs(np.mean(vm1.vote_deltas(noisy) <= 0.2) - 0.2) < 0.03
    assert abs(np.mean(vm0.vote_deltas(noisy) <= 0.2) - 0.2) > 0.1


def test_vote_and_step_votes_are_vectorised_and_consistent():
    rng = np.random.default_rng(5)
    vm_a = VoteModel().fit(rng.normal(-0.1, 0.02, 1000))
    vm_b = VoteModel().fit(rng.normal(-0.05, 0.02, 1000))
    O = np.cumsum(rng.normal(size=(50, 6)) * 0.05, axis=0)  # noqa: E741
    fa = lambda obs: np.linalg.norm(obs[:, :3], axis=1)  # noqa: E731
    fb = lambda obs: np.abs(obs[:, 4])  # noqa: E731
    V = step_votes([(vm_a, fa), (vm_b, fb)], O)
    assert V.shape == (49, 2)
    ea = fa(O)
    np.testing.assert_array_equal(V[:, 0], vm_a.vote(ea[:-1], ea[1:]))
    np.testing.assert_array_equal(V[:, 1], vm_b.vote_episode(fb(O)))
    assert np.all((V > 0) & (V < 1))
    with pytest.raises(ValueError, match="returned shape"):
        step_votes([(vm_a, lambda obs: np.zeros(3))], O)
    with pytest.raises(ValueError, match="at least 2 observations"):
        step_votes([(vm_a, fa)], O[:1])
    with pytest.raises(TypeError, match="VoteModel"):
        step_votes([(object(), fa)], O)


def test_save_load_round_trip(tmp_path):
    rng = np.random.default_rng(6)
    x = np.linspace(-0.3, 0.2, 50)
    for method in ("cdf", "ratio"):
        vm = VoteModel(method, noise_std=0.01, max_points=300).fit(
            rng.normal(-0.1, 0.05, 5000), rng.normal(0, 0.05, 5000)
        )
        p = tmp_path / f"{method}.npz"
        vm.save(p)
        back = VoteModel.load(p)
        np.testing.assert_array_equal(back.vote_deltas(x), vm.vote_deltas(x))


def test_delta_errors_respects_sequence_boundaries():
    np.testing.assert_array_equal(
        delta_errors([3.0, 2.0, 1.5, 9.0, 8.0, 5.0], lengths=[1, 3, 2]), [-0.5, 7.5, -3.0]
    )
    with pytest.raises(ValueError, match="lengths sum to"):
        delta_errors([1.0, 2.0], lengths=[3])


def test_clear_errors():
    with pytest.raises(RuntimeError, match="not fitted"):
        VoteModel().vote_deltas([0.0])
    with pytest.raises(ValueError, match="needs null_delta_errors"):
        VoteModel("ratio").fit([-0.1, -0.2, -0.3])
    with pytest.raises(ValueError, match="method must be one of"):
        VoteModel("magic").fit([-0.1, -0.2])
    with pytest.raises(ValueError, match="at least 2"):
        VoteModel().fit([-0.1])
    with pytest.raises(ValueError, match="NaN"):
        VoteModel().fit([-0.1, np.nan, -0.2])
    vm = VoteModel().fit([-0.1, -0.2, -0.15])
    with pytest.raises(ValueError, match="NaN"):
        vm.vote_deltas([np.inf])
    with pytest.raises(ValueError, match="shape"):
        vm.vote([1.0, 2.0], [1.0])


@settings(max_examples=60, deadline=None)
@given(
    own=st.lists(st.floats(-10, 10), min_size=2, max_size=50),
    x=st.lists(st.floats(-1e6, 1e6), min_size=1, max_size=20),
    method=st.sampled_from(["cdf", "ratio"]),
)
def test_votes_are_always_probabilities(own, x, method):
    vm = VoteModel(method).fit(own, [o + 1.0 for o in own])
    v = vm.vote_deltas(np.array(x))
    assert np.all((v > 0) & (v < 1))


def test_state_factor_keeps_votes_calibrated_and_rejects_unused_states():
    rng = np.random.default_rng(7)
    n = 4000
    own = rng.normal(-0.05, 0.01, n)
    ctx = rng.normal(0.0, 1.0, (n, 3))
    vm = VoteModel(k_neighbors=5).fit(own, contexts=ctx)
    fresh_d = rng.normal(-0.05, 0.01, 20000)
    fresh_c = rng.normal(0.0, 1.0, (20000, 3))
    v = vm.vote_deltas(fresh_d, fresh_c)
    for p in (0.05, 0.2, 0.5, 0.8):
        assert abs(np.mean(v <= p) - p) < 0.03, p
    # applicability alone is a calibrated p-value on the skill's own states
    a = vm.applicability(fresh_c)
    assert abs(np.mean(a <= 0.1) - 0.1) < 0.02
    # a perfect step in a state the skill never visited gets a low vote
    far = np.full((1, 3), 8.0)
    assert vm.vote_deltas(np.array([-0.1]), far)[0] < 0.01
    assert vm.vote_deltas(np.array([-0.1]), np.zeros((1, 3)))[0] > 0.5


def test_state_factor_in_step_votes_and_save_load(tmp_path):
    rng = np.random.default_rng(8)
    obs = np.cumsum(rng.normal(size=(40, 10)) * 0.05, axis=0)
    err = lambda o: np.linalg.norm(o[:, :2], axis=1)  # noqa: E731
    e = err(obs)
    vm = VoteModel(context_scale=np.ones(6)).fit(np.diff(e), contexts=obs[:-1, :6])
    V = step_votes([(vm, err)], obs)
    np.testing.assert_array_equal(V[:, 0], vm.vote(e[:-1], e[1:], obs[:-1, :6]))
    p = tmp_path / "ctx.npz"
    vm.save(p)
    back = VoteModel.load(p)
    np.testing.assert_array_equal(back.vote(e[:-1], e[1:], obs[:-1, :6]), V[:, 0])
    with pytest.raises(ValueError, match="fitted with contexts"):
        vm.vote(e[:-1], e[1:])
    with pytest.raises(ValueError, match="fitted without contexts"):
        VoteModel().fit(np.diff(e)).vote(e[:-1], e[1:], obs[:-1, :6])
    with pytest.raises(ValueError, match="method='cdf' only"):
        VoteModel("ratio").fit(np.diff(e), np.diff(e) + 1, contexts=obs[:-1, :6])
    with pytest.raises(ValueError, match="contexts must have shape"):
        VoteModel().fit(np.diff(e), contexts=obs[:5, :6])
