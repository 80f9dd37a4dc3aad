import numpy as np
import pytest
from scipy.cluster import hierarchy
from scipy.spatial.distance import pdist

from sporadic.skills import SkillLearner, Traces, make_traces
from sporadic.skills.pipeline import (
    SituationPCA,
    average_linkage,
    cluster_representatives,
    cluster_traces,
    cut_traces,
    polynomial_design,
    select_polynomial_degree,
    trace_features,
)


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


# ----------------------------------------------------------------------------- cutting
def test_cut_traces_cuts_at_the_first_minimum_and_drops_non_improvers():
    rng = np.random.default_rng(0)
    lengths = rng.integers(1, 8, size=40)
    L = int(lengths.sum())
    tr = Traces(rng.normal(size=(40, 2)), rng.normal(size=(L, 2)), rng.normal(size=(L, 3)),
                lengths)
    e = rng.integers(0, 4, size=L).astype(float)  # many ties
    kept, idx = cut_traces(tr, e)
    # brute force
    exp_idx, exp_len = [], []
    for k in range(40):
        seg = e[tr.offsets[k]:tr.offsets[k + 1]]
        i = int(np.argmin(seg))
        if seg[i] < seg[0]:
            exp_idx.append(k)
            exp_len.append(i + 1)
    np.testing.assert_array_equal(idx, exp_idx)
    np.testing.assert_array_equal(kept.lengths, exp_len)
    for j, k in enumerate(idx):
        np.testing.assert_array_equal(kept[j].O, tr[int(k)].O[: exp_len[j]])


def test_cut_traces_accepts_an_error_function():
    tr, _ = make_traces(30, law=linear_law, rng=1)
    fn = lambda obs: np.abs(obs[:, 0])  # noqa: E731
    a, ia = cut_traces(tr, fn)
    b, ib = cut_traces(tr, np.abs(tr.O[:, 0]))
    assert a == b and np.array_equal(ia, ib)


def test_no_improving_trace_says_what_to_change():
    tr, _ = make_traces(20, law=linear_law, rng=2)
    rising = np.concatenate([np.arange(n, dtype=float) for n in tr.lengths])
    with pytest.raises(ValueError, match="none of the 20 traces improves.*explore longer"):
        cut_traces(tr, rising)
    with pytest.raises(ValueError, match="none of the 20 traces"):
        SkillLearner().fit(tr, rising)


@pytest.mark.parametrize(
    "errors, match",
    [(np.zeros(3), "expected \\("), (None, "NaN or inf")],
)
def test_bad_error_arrays_are_rejected(errors, match):
    tr, e = make_traces(10, law=linear_law, rng=3)
    if errors is None:
        errors = e.copy()
        errors[4] = np.nan
    with pytest.raises(ValueError, match=match):
        cut_traces(tr, errors)


# -------------------------------------------------------------------------- clustering
def _brute_force_upgma_heights(X):
    """O(N^3) average linkage by definition: the sequence of merge distances."""
    clusters = [[i] for i in range(len(X))]
    D = np.linalg.norm(X[:, None] - X[None], axis=2)
    heights = []
    while len(clusters) > 1:
        best = (np.inf, None, None)
        for a in range(len(clusters)):
            for b in range(a + 1, len(clusters)):
                d = D[np.ix_(clusters[a], clusters[b])].mean()
                if d < best[0]:
                    best = (d, a, b)
        d, a, b = best
        heights.append(d)
        clusters[a] = clusters[a] + clusters[b]
        del clusters[b]
    return np.array(heights)


def test_average_linkage_matches_the_definition_on_a_small_case():
    X = np.random.default_rng(4).normal(size=(12, 3))
    for backend in ("scipy", "fastcluster"):
        Z = average_linkage(X, backend=backend)
        np.testing.assert_allclose(np.sort(Z[:, 2]), _brute_force_upgma_heights(X), rtol=1e-10)


@pytest.mark.parametrize("cut", [dict(threshold=1.5), dict(threshold=3.0), dict(n_clusters=25)])
def test_clustering_agrees_with_scipy_average_linkage(cut):
    tr, e = make_traces(400, law=linear_law, latent_dim=3, rng=5, action_noise=0.05)
    kept, _ = cut_traces(tr, e)
    F = trace_features(kept)
    labels = cluster_traces(F, **cut)
    Fz = (F - F.mean(0)) / np.where(F.std(0) > 0, F.std(0), 1.0)
    Zs = hierarchy.linkage(pdist(Fz), method="average")
    if "threshold" in cut:
        ref = hierarchy.fcluster(Zs, t=cut["threshold"], criterion="distance")
    else:
        ref = hierarchy.fcluster(Zs, t=cut["n_clusters"], criterion="maxclust")
    # same partition: a bijection between label sets
    pairs = set(zip(labels.tolist(), ref.tolist(), strict=True))
    assert len(pairs) == len(set(labels.tolist())) == len(set(ref.tolist()))
    assert 1 < len(pairs) < len(F)


def test_representative_is_the_member_closest_to_its_cluster_mean():
    rng = np.random.default_rng(6)
    X = rng.normal(size=(60, 4))
    labels = rng.integers(0, 7, size=60)
    labels = np.unique(labels, return_inverse=True)[1]
    reps = cluster_representatives(X, labels, standardize=False)
    for c, r in enumerate(reps):
        members = np.flatnonzero(labels == c)
        mean = X[members].mean(0)
        assert r == members[np.argmin(np.linalg.norm(X[members] - mean, axis=1))]


def test_cluster_traces_needs_exactly_one_cut():
    with pytest.raises(ValueError, match="exactly one"):
        cluster_traces(np.zeros((3, 2)), threshold=1.0, n_clusters=2)
    with pytest.raises(ValueError, match="exactly one"):
        SkillLearner(cluster_threshold=None).fit(*make_traces(10, law=linear_law, rng=0))


# -------------------------------------------------------------------------------- PCA
@pytest.mark.parametrize("rank", [1, 2, 3, 5])
def test_pca_keeps_the_rank_of_the_situations(rank):
    rng = np.random.default_rng(rank)
    S = rng.normal(size=(500, rank)) @ rng.normal(size=(rank, 10))
    S += 1e-4 * rng.normal(size=S.shape)
    p = SituationPCA.fit(S, 0.99)
    assert p.n_components == rank
    assert p.explained_variance_ratio.sum() > 0.99
    # z-scored: the transform equals sklearn's on standardised data
    from sklearn.decomposition import PCA
    from sklearn.preprocessing import StandardScaler

    Xs = StandardScaler().fit_transform(S)
    ref = PCA(n_components=rank).fit(Xs).transform(Xs)
    got = p.transform(S)
    np.testing.assert_allclose(np.abs(got), np.abs(ref), atol=1e-8)


def test_learner_records_kept_dims_and_variance_on_known_rank():
    tr, e = make_traces(600, law=linear_law, latent_dim=2, rng=8)
    sl = SkillLearner(cluster_threshold=0.0, random_state=0).fit(tr, e)
    assert sl.n_components_ == 2
    assert sl.explained_variance_ >= 0.95
    assert sl.explained_variance_ratio_.shape == (2,)


# ----------------------------------------------------------------- polynomial degrees
def test_degree_search_stops_at_the_true_degree_and_records_held_out_errors():
    tr, e = make_traces(1500, law=mixed_law, latent_dim=2, rng=9, action_noise=0.01)
    sl = SkillLearner(error_threshold=0.03, cluster_threshold=0.0, random_state=1).fit(tr, e)
    assert sl.degrees_.tolist() == [2, 1, 0, 0]
    assert sl.converged_.all()
    assert [len(h) for h in sl.heldout_errors_] == [3, 2, 1, 1]
    # the degrees below the chosen one were tried and did not reach the threshold
    assert np.all(sl.heldout_errors_[0][:2] >= 0.03) and sl.heldout_errors_[0][2] < 0.03


def test_pipeline_recovers_the_generating_law():
    for law, latent, tol in ((linear_law, None, 0.02), (mixed_law, 2, 0.03)):
        tr, e = make_traces(1500, law=law, latent_dim=latent, rng=10, action_noise=0.01)
        sl = SkillLearner(error_threshold=0.03, cluster_threshold=0.3, random_state=0).fit(tr, e)
        assert sl.n_traces_kept_ < sl.n_traces_in_  # non-improving traces were dropped
        I0, O0, S = _fresh_situations(law, latent)
        # inside the training range of the situations
        np.testing.assert_allclose(sl.predict(I0, O0), law(S), atol=tol)


def test_degree_cap_is_respected_and_below_zero_is_an_error():
    tr, e = make_traces(800, law=mixed_law, latent_dim=2, rng=11)
    sl = SkillLearner(error_threshold=1e-9, max_degree=1, cluster_threshold=0.0).fit(tr, e)
    assert sl.degrees_.max() <= 1
    assert not sl.converged_[0]
    assert all(len(h) == 2 for h in sl.heldout_errors_[:2])
    with pytest.raises(ValueError, match="max_degree must be >= 0; got -1"):
        SkillLearner(max_degree=-1).fit(tr, e)
    with pytest.raises(ValueError, match="max_degree must be a whole number"):
        select_polynomial_degree(np.zeros((3, 1)), np.zeros(3), np.zeros((1, 1)), np.zeros(1),
                                 threshold=0.1, max_degree=-2)


def test_a_median_constant_is_not_dragged_by_one_odd_trace():
    """Seven improving traces of a constant law, one of them with an odd act on actuator 2:
    the mean constant moves by a seventh of the odd value's offset, the median not at all."""
    def const(S):
        return np.tile([0.2, -0.1, -0.6, 0.3], (len(S), 1))

    tr, e = make_traces(7, law=const, good_fraction=1.0, rng=3)
    A = tr.A.copy()
    A[0, 2] = 0.8  # the odd one: paddles opening where the others close
    tr = Traces(A, tr.I, tr.O, tr.lengths)
    fits = {c: SkillLearner(max_degree=0, cluster_threshold=0.0, error_threshold=1e-9,
                            random_state=0, constant=c).fit(tr, e) for c in ("mean", "median")}
    I0, O0 = tr.starts()
    for sl in fits.values():
        assert sl.n_traces_kept_ == 7 and sl.degrees_.tolist() == [0, 0, 0, 0]
    np.testing.assert_allclose(fits["median"].predict(I0, O0), const(I0), atol=1e-12)
    np.testing.assert_allclose(fits["mean"].predict(I0, O0)[:, 2], -0.6 + 1.4 / 7, atol=1e-12)
    assert fits["median"].get_params()["constant"] == "median"
    with pytest.raises(ValueError, match="constant must be 'mean' or 'median'"):
        SkillLearner(constant="mode").fit(tr, e)


def test_situation_columns_can_be_selected_by_name():
    tr, e = make_traces(600, law=linear_law, rng=12)
    tr = Traces(tr.A, tr.I, tr.O, tr.lengths, obs_names=("x_b", "y_b", "w_b", "h_b", "d_z", "t_z"))
    sl = SkillLearner(situation=("a0", "x_b", "y_b"), cluster_threshold=0.0, variance=1.0,
                      error_threshold=0.02, random_state=0).fit(tr, e)
    assert sl.situation_columns_ == ("a0", "x_b", "y_b")
    assert sl.n_components_ == 3
    I0, O0, S = _fresh_situations(linear_law, None)
    np.testing.assert_allclose(sl.predict(I0, O0), linear_law(S), atol=0.02)
    with pytest.raises(ValueError, match="not columns of the traces"):
        SkillLearner(situation=("nope",)).fit(tr, e)


# ----------------------------------------------------------------- estimator checklist
def test_estimator_checklist():
    tr, e = make_traces(500, law=linear_law, rng=13)
    sl = SkillLearner(error_threshold=0.05, cluster_threshold=0.5, random_state=3)
    params = sl.get_params()
    with pytest.raises(RuntimeError, match="not fitted"):
        sl.predict(np.zeros((1, 4)), np.zeros((1, 6)))
    assert sl.fit(tr, e) is sl
    assert sl.get_params() == params  # hyperparameters untouched
    first = [c.copy() for c in sl.coefs_]
    sl.fit(tr, e)
    for a, b in zip(first, sl.coefs_, strict=True):
        np.testing.assert_array_equal(a, b)
    assert sl.n_traces_in_ == 500
    assert sl.n_clusters_ <= sl.n_traces_kept_ <= sl.n_traces_in_
    assert sl.representatives_.shape == (sl.n_clusters_,)
    assert set(sl.representatives_) <= set(sl.kept_index_)


def test_bad_hyperparameters_name_the_argument():
    tr, e = make_traces(50, law=linear_law, rng=14)
    for kw, match in [
        (dict(variance=0.0), "variance"), (dict(holdout=1.0), "holdout"),
        (dict(error_threshold=[0.1, 0.1]), "error_threshold has 2 values for 4"),
        (dict(error_threshold=-1.0), "error_threshold must be >= 0"),
        (dict(max_degree=1.5), "max_degree must be an int"),
    ]:
        with pytest.raises((ValueError, TypeError), match=match):
            SkillLearner(**kw).fit(tr, e)
    with pytest.raises(TypeError, match="Traces"):
        SkillLearner().fit(np.zeros((3, 3)), e)


def test_component_split_gives_exactly_the_plain_average_linkage_partition():
    rng = np.random.default_rng(21)
    # well separated blobs of different spread plus uniform background
    X = np.vstack([rng.normal(c, s, size=(80, 5)) for c, s in ((0, 0.3), (3, 0.5), (6, 0.2))]
                  + [rng.uniform(-2, 8, size=(60, 5))])
    for t in (0.4, 0.8, 1.5, 3.0, 50.0):
        a = cluster_traces(X, threshold=t, standardize=False, split=True)
        b = cluster_traces(X, threshold=t, standardize=False, split=False)
        ref = hierarchy.fcluster(hierarchy.linkage(X, "average"), t=t, criterion="distance")
        np.testing.assert_array_equal(a, b)
        pairs = set(zip(a.tolist(), ref.tolist(), strict=True))
        assert len(pairs) == len(set(a.tolist())) == len(set(ref.tolist())), t


def test_unreachable_threshold_picks_the_simplest_degree_within_one_standard_error():
    rng = np.random.default_rng(30)
    Z = rng.normal(size=(400, 2))
    y = 0.8 * Z[:, 0] - 0.3 * Z[:, 1] + rng.normal(0, 0.5, 400)  # linear + big noise
    sel = select_polynomial_degree(Z[:300], y[:300], Z[300:], y[300:], threshold=0.01,
                                   max_degree=3)
    assert not sel.converged and sel.degree == 1
    e, se = sel.heldout_errors, sel.heldout_se
    assert e[1] <= e.min() + se[int(np.argmin(e))]
    assert e[0] > e.min() + se[int(np.argmin(e))]  # degree 0 is clearly worse
    # the standard error matches the closed form on the residuals
    p, c = sel.trials[1]
    q = (polynomial_design(Z[300:], p) @ c - y[300:]) ** 2
    np.testing.assert_allclose(se[1], q.std(ddof=1) / (2 * np.sqrt(q.mean()) * 10.0))
