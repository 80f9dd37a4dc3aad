"""Learning a skill from an error function: the pipeline of the paper's Sec. 3.2.

Steps (DESIGN.md Sec. 3), each a plain function, composed by :class:`SkillLearner`:

1. :func:`cut_traces` -- cut every trace at the step of its lowest error ``e(O_i)`` and
   drop the traces that do not improve ``e``;
2. :func:`trace_features` + :func:`cluster_traces` + :func:`cluster_representatives` --
   agglomerative clustering with average linkage on ``(A, I_0, O_0, O_end)`` (Euclidean
   distance between the z-scored attribute values), one real trace per cluster;
3. :class:`SituationPCA` -- PCA on the situation ``(I_0, O_0)`` (z-scored first) keeping
   the fewest components that explain a given fraction of the variance;
4. :func:`select_polynomial_degree` -- for each actuator component ``a_i`` the simplest
   polynomial in the PCA coordinates, degree 0, 1, 2, ... until the held-out error falls
   below a threshold, never above a maximum degree (the paper's Fig. 2).
"""

from __future__ import annotations

import numbers
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.cluster import hierarchy
from scipy.spatial.distance import pdist

from sporadic._arrays import Size

from .traces import Traces

__all__ = [
    "DegreeSelection",
    "SituationPCA",
    "SkillLearner",
    "average_linkage",
    "cluster_representatives",
    "cluster_traces",
    "cut_traces",
    "fit_polynomial",
    "polynomial_design",
    "segment_argmin",
    "select_polynomial_degree",
    "threshold_components",
    "trace_features",
]

ErrorsLike = np.ndarray | Sequence[float] | Callable[[np.ndarray], np.ndarray]


# --------------------------------------------------------------------------- step 1: cut
def segment_argmin(values: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Index (within its segment) of the first minimum of each segment.

    Parameters
    ----------
    values : ndarray of shape (sum(lengths),)
        Concatenated segments.
    lengths : ndarray of int, shape (N,)
        Segment lengths, all >= 1.

    Returns
    -------
    ndarray of int, shape (N,)

    Examples
    --------
    >>> segment_argmin(np.array([3., 1., 1., 5., 0., 2.]), np.array([3, 1, 2]))
    array([1, 0, 0])
    """
    values = np.asarray(values, dtype=np.float64)
    lengths = np.asarray(lengths, dtype=np.int64)
    seg = np.repeat(np.arange(lengths.shape[0]), lengths)
    order = np.lexsort((values, seg))  # stable: ties keep the earliest step
    starts = np.cumsum(lengths) - lengths
    return order[starts] - starts


def _resolve_errors(traces: Traces, errors: ErrorsLike) -> np.ndarray:
    n_steps = int(traces.offsets[-1])
    if callable(errors):
        e = np.asarray(errors(traces.O), dtype=np.float64)
        src = "the error function's output"
    else:
        e = np.asarray(errors, dtype=np.float64)
        src = "errors"
    if e.shape != (n_steps,):
        raise ValueError(
            f"{src} has shape {e.shape}; expected ({n_steps},), one error per step of "
            "traces.O (an error function must map an (n, n_obs) array to (n,))"
        )
    if not np.all(np.isfinite(e)):
        raise ValueError(
            f"{src} contains NaN or inf at {int(np.sum(~np.isfinite(e)))} steps; an error "
            "function must give a finite error for every perception (e.g. a large value "
            "when the ball is out of view)"
        )
    return e


def cut_traces(
    traces: Traces, errors: ErrorsLike, *, min_improvement: float = 0.0
) -> tuple[Traces, np.ndarray]:
    """Cut every trace at its lowest error and drop the traces that do not improve.

    Trace ``k`` is cut after step ``i_k = argmin_i e(O_i)`` (the first minimum) and kept
    iff ``e(O_0) - e(O_{i_k}) > min_improvement``.

    Parameters
    ----------
    traces : Traces
        The exploration traces.
    errors : ndarray of shape (sum(lengths),) or callable
        ``e(O_i)`` for every step, aligned with ``traces.O``, or a vectorised error
        function mapping ``traces.O`` (shape ``(sum(lengths), n_obs)``) to it.
    min_improvement : float
        How much the error must fall for a trace to count as improving.

    Returns
    -------
    kept : Traces
        The cut, improving traces.
    index : ndarray of int, shape (kept.n_traces,)
        Index of each kept trace in ``traces``.

    Raises
    ------
    ValueError
        If no trace improves its error.
    """
    if not isinstance(traces, Traces):
        raise TypeError(f"traces must be a Traces; got {type(traces).__name__}")
    e = _resolve_errors(traces, errors)
    best = segment_argmin(e, traces.lengths)
    e0 = e[traces.offsets[:-1]]
    ebest = e[traces.offsets[:-1] + best]
    keep = (e0 - ebest) > min_improvement
    if not np.any(keep):
        raise ValueError(
            f"none of the {traces.n_traces} traces improves its error by more than "
            f"min_improvement={min_improvement}; explore longer or with larger actions, "
            "start from situations farther from the goal, lower min_improvement, or check "
            "that the error function decreases towards the goal"
        )
    index = np.flatnonzero(keep)
    return traces.subset(index).truncate(best[index] + 1), index


# ------------------------------------------------------------------------ step 2: cluster
def trace_features(
    traces: Traces, act_columns: Any = None, obs_columns: Any = None
) -> np.ndarray:
    """The clustering attributes ``(A, I_0, O_0, O_end)`` of every trace.

    Parameters
    ----------
    traces : Traces
        The (cut) traces.
    act_columns, obs_columns : array-like of int, optional
        Only these actuator / perception columns (e.g. the situation's: "actuators that
        don't influence the effect can be ignored"); None takes all.

    Returns
    -------
    ndarray of shape (N, 2 * n_act + 2 * n_obs)
        (with all columns).
    """
    ia = slice(None) if act_columns is None else np.asarray(act_columns, dtype=np.int64)
    io = slice(None) if obs_columns is None else np.asarray(obs_columns, dtype=np.int64)
    I0, O0 = traces.starts()
    return np.hstack([traces.A[:, ia], I0[:, ia], O0[:, io], traces.ends()[:, io]])


def _standardize(X: np.ndarray) -> np.ndarray:
    mu = X.mean(axis=0)
    sd = X.std(axis=0)
    sd[sd <= 1e-12 * np.maximum(1.0, np.abs(mu))] = 1.0
    return (X - mu) / sd


def average_linkage(X: np.ndarray, *, backend: str = "auto") -> np.ndarray:
    """Average-linkage (UPGMA) agglomerative clustering of the rows of ``X``.

    The Euclidean distance between rows, and between clusters the mean distance between
    their members. Returns the linkage matrix in scipy's format, shape (N - 1, 4).

    Memory: the condensed distance matrix, ``8 N (N - 1) / 2`` bytes (1.6 GB for
    N = 20,000), is unavoidable for exact average linkage. With ``fastcluster`` installed
    (``backend="auto"`` or ``"fastcluster"``) it is built once and clustered in place by
    fastcluster's kernel, so the peak is about one such matrix; scipy's ``linkage``
    (``backend="scipy"``) keeps a working copy, about twice that. Both give the same
    merges (up to the order of ties).

    Parameters
    ----------
    X : ndarray of shape (N, D)
        Points, N >= 2.
    backend : {"auto", "fastcluster", "scipy"}
        ``"auto"`` uses fastcluster when it is installed, else scipy.
    """
    X = np.ascontiguousarray(X, dtype=np.float64)
    if X.ndim != 2 or X.shape[0] < 2:
        raise ValueError(f"average_linkage needs at least 2 rows; got shape {X.shape}")
    if backend not in ("auto", "fastcluster", "scipy"):
        raise ValueError(f"backend must be 'auto', 'fastcluster' or 'scipy'; got {backend!r}")
    if backend in ("auto", "fastcluster"):
        try:
            import fastcluster
        except ImportError:
            if backend == "fastcluster":
                raise ImportError(
                    "backend='fastcluster' needs the fastcluster package: "
                    "pip install fastcluster"
                ) from None
        else:
            d = pdist(X)
            n = X.shape[0]
            Z = np.empty((n - 1, 4))
            wrap = getattr(fastcluster, "linkage_wrap", None)
            method = getattr(fastcluster, "mthidx", {}).get("average")
            if wrap is not None and method is not None:
                # fastcluster.linkage copies its input even with preserve_input=False
                # (1.3.0: ``array(X, subok=True)`` first); its kernel clusters in place
                wrap(n, d, Z, method)
            else:
                Z = np.asarray(fastcluster.linkage(d, method="average", preserve_input=False))
            del d
            return Z
    return hierarchy.linkage(X, method="average", metric="euclidean")


def threshold_components(X: np.ndarray, threshold: float) -> np.ndarray:
    """Connected components of the graph linking rows at Euclidean distance <= threshold.

    Average linkage never merges two clusters from different components below
    ``threshold`` (every cross pair is farther apart than ``threshold``, so their mean
    distance is too), and merges inside one component do not change distances in another.
    So the average-linkage clusters cut at ``threshold`` are exactly those of each
    component clustered on its own -- which needs memory for the largest component's
    distance matrix only. The radius is widened by a relative 1e-9 so that rounding can
    only join components (harmless), never split one.

    Returns
    -------
    ndarray of int, shape (N,)
        Component label of every row.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    n = X.shape[0]
    r = threshold * (1.0 + 1e-9) + 1e-12
    pairs = cKDTree(X).query_pairs(r, output_type="ndarray")
    graph = coo_matrix(
        (np.ones(pairs.shape[0], dtype=np.int8), (pairs[:, 0], pairs[:, 1])), shape=(n, n)
    )
    return connected_components(graph, directed=False)[1]


def _first_appearance(raw: np.ndarray) -> np.ndarray:
    _, first, inv = np.unique(raw, return_index=True, return_inverse=True)
    rank = np.empty_like(first)
    rank[np.argsort(first)] = np.arange(first.shape[0])
    return rank[inv].astype(np.int64)


def cluster_traces(
    features: np.ndarray,
    *,
    threshold: float | None = None,
    n_clusters: int | None = None,
    standardize: bool = True,
    backend: str = "auto",
    split: bool = True,
) -> np.ndarray:
    """Cluster labels ``0 .. n_clusters-1`` from average linkage, cut by distance or count.

    Parameters
    ----------
    features : ndarray of shape (N, D)
        E.g. :func:`trace_features`.
    threshold : float, optional
        Cut the dendrogram where the average-linkage distance exceeds ``threshold``
        (scipy ``fcluster(criterion="distance")``), in the (z-scored) feature space.
    n_clusters : int, optional
        Cut into at most this many clusters instead (``criterion="maxclust"``).
    standardize : bool
        z-score every column first (columns with zero spread are left unscaled) so that
        metres, radians and image fractions weigh alike.
    backend : str
        See :func:`average_linkage`.
    split : bool
        With ``threshold``: cluster each connected component of the "distance <=
        threshold" graph on its own (:func:`threshold_components`). Exact -- the same
        partition as one average linkage over all rows -- and needs time and memory for
        the largest component only.

    Returns
    -------
    ndarray of int, shape (N,)
        Labels numbered by first appearance.
    """
    X = np.asarray(features, dtype=np.float64)
    if X.ndim != 2 or X.shape[0] == 0:
        raise ValueError(f"features must be a non-empty 2-D array; got shape {X.shape}")
    if (threshold is None) == (n_clusters is None):
        raise ValueError("give exactly one of threshold= or n_clusters=")
    if threshold is not None and not threshold >= 0:
        raise ValueError(f"threshold must be >= 0; got {threshold}")
    if n_clusters is not None and (int(n_clusters) != n_clusters or n_clusters < 1):
        raise ValueError(f"n_clusters must be a positive integer; got {n_clusters}")
    n = X.shape[0]
    if n == 1:
        return np.zeros(1, dtype=np.int64)
    if standardize:
        X = _standardize(X)
    if threshold is None:
        Z = average_linkage(X, backend=backend)
        return _first_appearance(hierarchy.fcluster(Z, t=int(n_clusters), criterion="maxclust"))
    if not split:
        Z = average_linkage(X, backend=backend)
        return _first_appearance(hierarchy.fcluster(Z, t=threshold, criterion="distance"))
    comp = threshold_components(X, threshold)
    raw = np.empty(n, dtype=np.int64)
    order = np.argsort(comp, kind="stable")
    bounds = np.flatnonzero(np.diff(comp[order])) + 1
    next_label = 0
    for members in np.split(order, bounds):
        if members.shape[0] == 1:
            raw[members] = next_label
            next_label += 1
            continue
        Z = average_linkage(X[members], backend=backend)
        sub = hierarchy.fcluster(Z, t=threshold, criterion="distance")
        raw[members] = next_label + sub - 1
        next_label += int(sub.max())
    return _first_appearance(raw)


def cluster_representatives(
    features: np.ndarray, labels: np.ndarray, *, standardize: bool = True
) -> np.ndarray:
    """For each cluster, the index of the member closest to the cluster mean.

    A representative is a real trace (its action, situation and effect belong together),
    not an average of traces with different actions.

    Returns
    -------
    ndarray of int, shape (n_clusters,)
        Ordered by label.
    """
    X = np.asarray(features, dtype=np.float64)
    labels = np.asarray(labels, dtype=np.int64)
    if labels.shape != (X.shape[0],):
        raise ValueError(f"labels has shape {labels.shape}; expected ({X.shape[0]},)")
    if standardize:
        X = _standardize(X)
    k = int(labels.max()) + 1
    counts = np.bincount(labels, minlength=k).astype(np.float64)
    sums = np.zeros((k, X.shape[1]))
    np.add.at(sums, labels, X)
    means = sums / np.maximum(counts, 1.0)[:, None]
    d2 = np.sum((X - means[labels]) ** 2, axis=1)
    order = np.lexsort((np.arange(X.shape[0]), d2, labels))
    first = np.searchsorted(labels[order], np.arange(k))
    return order[first]


# ---------------------------------------------------------------------------- step 3: PCA
@dataclass(frozen=True)
class SituationPCA:
    """z-scoring followed by PCA: ``z = ((s - mean) / scale - pca_mean) @ components.T``.

    Attributes
    ----------
    mean, scale : ndarray of shape (D,)
        Per-column centre and spread of the situations (zero spread -> scale 1).
    pca_mean : ndarray of shape (D,)
        Mean of the z-scored data (zero up to rounding; kept for exactness).
    components : ndarray of shape (k, D)
        Principal axes of the z-scored data, by decreasing variance.
    explained_variance_ratio : ndarray of shape (k,)
        Fraction of the (z-scored) variance each kept component explains.
    """

    mean: np.ndarray
    scale: np.ndarray
    pca_mean: np.ndarray
    components: np.ndarray
    explained_variance_ratio: np.ndarray

    @classmethod
    def fit(cls, S: np.ndarray, variance: float, *, standardize: bool = True) -> SituationPCA:
        """Keep the fewest components whose variance ratios sum to at least ``variance``.

        Uses scikit-learn's ``StandardScaler`` and ``PCA(n_components=variance,
        svd_solver="full")``; ``variance=1.0`` keeps every component with non-zero
        variance.
        """
        S = np.asarray(S, dtype=np.float64)
        if S.ndim != 2 or S.shape[0] < 2:
            raise ValueError(f"PCA needs at least 2 situations; got shape {S.shape}")
        if not 0.0 < variance <= 1.0:
            raise ValueError(f"variance must lie in (0, 1]; got {variance}")
        if standardize:
            # scikit-learn (and the scipy.stats it loads) only where it is used: `sporadic
            # --help` and a config error need none of it
            from sklearn.preprocessing import StandardScaler

            scaler = StandardScaler().fit(S)
            mean, scale = scaler.mean_.copy(), scaler.scale_.copy()
        else:
            mean, scale = np.zeros(S.shape[1]), np.ones(S.shape[1])
        X = (S - mean) / scale
        total = X.var(axis=0).sum()
        if total <= 1e-300:
            raise ValueError(
                "all situations (I_0, O_0) of the kept traces are identical; PCA needs "
                "traces that start from varied situations"
            )
        from sklearn.decomposition import PCA

        if variance < 1.0:
            pca = PCA(n_components=variance, svd_solver="full").fit(X)
        else:
            pca = PCA(svd_solver="full").fit(X)
            keep = pca.explained_variance_ratio_ > 1e-12
            return cls(
                mean, scale, pca.mean_.copy(), pca.components_[keep].copy(),
                pca.explained_variance_ratio_[keep].copy(),
            )
        return cls(
            mean, scale, pca.mean_.copy(), pca.components_.copy(),
            pca.explained_variance_ratio_.copy(),
        )

    n_components = Size("components", 0, "Number of kept components ``k``.")

    def transform(self, S: np.ndarray) -> np.ndarray:
        """Situations (M, D) -> PCA coordinates (M, k)."""
        S = np.asarray(S, dtype=np.float64)
        return ((S - self.mean) / self.scale - self.pca_mean) @ self.components.T


# --------------------------------------------------------------------- step 4: polynomial
def polynomial_design(Z: np.ndarray, powers: np.ndarray) -> np.ndarray:
    """Monomials ``prod_j z_j ** powers[m, j]`` of every row: shape (M, n_monomials)."""
    Z = np.asarray(Z, dtype=np.float64)
    out = np.ones((Z.shape[0], powers.shape[0]))
    for j in range(powers.shape[1]):
        pj = powers[:, j]
        if np.any(pj):
            out *= Z[:, j : j + 1] ** pj[None, :]
    return out


def polynomial_powers(n_features: int, degree: int) -> np.ndarray:
    """Exponents of all monomials of total degree <= ``degree`` (sklearn's order)."""
    from sklearn.preprocessing import PolynomialFeatures

    pf = PolynomialFeatures(degree=degree, include_bias=True)
    pf.fit(np.zeros((1, n_features)))
    return pf.powers_.astype(np.int64)


def fit_polynomial(Z: np.ndarray, y: np.ndarray, degree: int) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares polynomial of total degree ``degree`` (all cross terms).

    ``f(z) = sum_m c_m prod_j z_j ** p_mj`` over all monomials with ``sum_j p_mj <= d``
    (scikit-learn ``PolynomialFeatures``; the paper's ``sum_i prod_j p_ij x_j^i``).
    Minimum-norm solution when underdetermined.

    Returns
    -------
    powers : ndarray of int, shape (n_monomials, k)
    coef : ndarray of shape (n_monomials,)
    """
    powers = polynomial_powers(Z.shape[1], degree)
    X = polynomial_design(Z, powers)
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    return powers, coef


@dataclass(frozen=True)
class DegreeSelection:
    """Outcome of :func:`select_polynomial_degree` for one actuator component.

    Attributes
    ----------
    degree : int
        The chosen degree.
    heldout_errors : ndarray of shape (n_tried,)
        Held-out RMSE of the degrees ``0 .. n_tried - 1`` that were tried.
    heldout_se : ndarray of shape (n_tried,)
        Standard error of each held-out RMSE (delta method on the squared residuals).
    converged : bool
        Whether the chosen degree's held-out error fell below the threshold (otherwise
        every degree up to the maximum was tried; see :func:`select_polynomial_degree`).
    trials : tuple of (powers, coef)
        The polynomial fitted on the training part for each degree tried (Fig. 2).
    """

    degree: int
    heldout_errors: np.ndarray
    heldout_se: np.ndarray
    converged: bool
    trials: tuple[tuple[np.ndarray, np.ndarray], ...]


def select_polynomial_degree(
    Z_train: np.ndarray,
    y_train: np.ndarray,
    Z_test: np.ndarray,
    y_test: np.ndarray,
    *,
    threshold: float,
    max_degree: int,
) -> DegreeSelection:
    """Try degrees 0, 1, ..., ``max_degree``; stop at the first with held-out RMSE < threshold.

    Held-out RMSE: ``sqrt(mean((f_d(Z_test) - y_test) ** 2))`` with ``f_d`` fitted on the
    training part. If no degree gets below ``threshold`` (``converged`` False), the
    simplest degree whose held-out RMSE is within one standard error of the smallest is
    chosen (the "one-standard-error rule"): a higher degree must beat a lower one by more
    than the held-out estimate's own noise, otherwise the simpler polynomial wins -- the
    paper's "simplest reasonable hypothesis" when the threshold is out of reach. The
    standard error of an RMSE ``r`` from ``n`` squared residuals ``q_i`` is
    ``sd(q) / (2 r sqrt(n))``.
    """
    if int(max_degree) != max_degree or max_degree < 0:
        raise ValueError(
            f"max_degree must be a whole number >= 0; got {max_degree} (0 means constant "
            "actions)"
        )
    errors: list[float] = []
    ses: list[float] = []
    trials = []
    n = max(1, y_test.shape[0])
    for d in range(int(max_degree) + 1):
        powers, coef = fit_polynomial(Z_train, y_train, d)
        pred = polynomial_design(Z_test, powers) @ coef
        q = (pred - y_test) ** 2
        err = float(np.sqrt(np.mean(q)))
        sd = float(np.std(q, ddof=1)) if q.shape[0] > 1 else 0.0
        errors.append(err)
        ses.append(sd / (2.0 * err * np.sqrt(n)) if err > 0 else 0.0)
        trials.append((powers, coef))
        if err < threshold:
            return DegreeSelection(d, np.array(errors), np.array(ses), True, tuple(trials))
    e = np.array(errors)
    best = int(np.argmin(e))
    chosen = int(np.flatnonzero(e <= e[best] + ses[best])[0])
    return DegreeSelection(chosen, e, np.array(ses), False, tuple(trials))


# -------------------------------------------------------------------------- the estimator
class SkillLearner:
    """Learn a skill's action law from exploration traces and an error function.

    The pipeline of the paper's Sec. 3.2 (see the module docstring): cut and drop, cluster
    with average linkage, PCA on the situation, per-actuator polynomial of the smallest
    sufficient degree. Then ``A = f(PCA(s))`` with ``s`` the situation ``(I, O)``.

    Parameters
    ----------
    variance : float
        Fraction of the situation's (z-scored) variance the kept PCA components explain.
    error_threshold : float or sequence of float
        Held-out RMSE (in actuator units) below which the degree search stops; one value
        for all actuators or one per actuator.
    max_degree : int
        Highest polynomial degree tried (>= 0).
    cluster_threshold : float or None
        Average-linkage distance (in the z-scored ``(A, I_0, O_0, O_end)`` space) at which
        the dendrogram is cut; ``0.0`` merges only identical traces.
    n_clusters : int or None
        Cut into this many clusters instead (then ``cluster_threshold`` must be None).
    holdout : float
        Fraction of the cluster representatives held out to score the degrees, in (0, 1).
        The chosen degree is refitted on all representatives.
    situation : sequence of str or None
        Columns of ``(I, O)`` (by ``Traces.act_names`` / ``obs_names``) that form the
        situation; None uses all ("actuators that don't influence the effect can be
        ignored").
    min_improvement : float
        Error decrease a trace must achieve to be kept (see :func:`cut_traces`).
    standardize : bool
        z-score the clustering attributes and the situation before clustering and PCA.
    cluster_on : {"situation", "all"}
        Cluster on ``(A, I_0, O_0, O_end)`` restricted to the situation's actuator and
        perception columns (``"situation"``; the same as ``"all"`` when ``situation`` is
        None), or on every column. Restricting matters with z-scoring: a column that
        only holds sensor noise (a fixed actuator, a battery level) would otherwise
        weigh as much as the ball's position.
    constant : {"mean", "median"}
        The action of an actuator whose chosen degree is 0: the representatives' mean
        (the least-squares constant, as in the paper's polynomial fit) or their median
        (robust to one odd trace among a handful: one that improved the error by a
        different act, say, drags the mean of its actuator; the society's learners use it).
    random_state : int, Generator or None
        Seed of the held-out split.

    Attributes
    ----------
    n_traces_in_ : int
    n_traces_kept_ : int
        Traces left after cutting and dropping.
    n_clusters_ : int
    kept_index_ : ndarray of int
        Indices (in the input traces) of the kept traces.
    representatives_ : ndarray of int
        Indices (in the input traces) of the cluster representatives.
    situation_columns_ : tuple of str
    pca_ : SituationPCA
    n_components_ : int
    explained_variance_ratio_ : ndarray of shape (n_components_,)
    explained_variance_ : float
        Sum of the above.
    degrees_ : ndarray of int, shape (n_act,)
    powers_, coefs_ : list of ndarray
        Per actuator, the monomial exponents and coefficients of the final polynomial.
    heldout_errors_ : list of ndarray
        Per actuator, the held-out RMSE of every degree tried.
    heldout_se_ : list of ndarray
        Their standard errors.
    converged_ : ndarray of bool, shape (n_act,)
    selections_ : list of DegreeSelection
        Per actuator, the full degree search (trial polynomials, for Fig. 2).
    Z_ : ndarray of shape (n_clusters_, n_components_)
        PCA coordinates of the representatives.
    targets_ : ndarray of shape (n_clusters_, n_act)
        Their actions.
    train_mask_ : ndarray of bool, shape (n_clusters_,)
        Which representatives were in the training part of the degree search.

    Examples
    --------
    >>> import numpy as np
    >>> from sporadic.skills.traces import make_traces
    >>> law = lambda S: np.column_stack([0.5 * S[:, 4] - 0.2 * S[:, 5], 0 * S[:, 0]])
    >>> tr, e = make_traces(400, law=law, n_act=2, n_obs=4, rng=0)
    >>> sl = SkillLearner(error_threshold=0.05, cluster_threshold=0.0, random_state=0)
    >>> sl = sl.fit(tr, e)
    >>> sl.degrees_.tolist()
    [1, 0]
    """

    def __init__(
        self,
        variance: float = 0.95,
        error_threshold: float | Sequence[float] = 0.1,
        max_degree: int = 3,
        cluster_threshold: float | None = 0.5,
        n_clusters: int | None = None,
        holdout: float = 0.2,
        situation: Sequence[str] | None = None,
        min_improvement: float = 0.0,
        standardize: bool = True,
        cluster_on: str = "situation",
        random_state: int | np.random.Generator | None = None,
        constant: str = "mean",
    ) -> None:
        self.variance = variance
        self.error_threshold = error_threshold
        self.max_degree = max_degree
        self.cluster_threshold = cluster_threshold
        self.n_clusters = n_clusters
        self.holdout = holdout
        self.situation = situation
        self.min_improvement = min_improvement
        self.standardize = standardize
        self.cluster_on = cluster_on
        self.random_state = random_state
        self.constant = constant

    def get_params(self) -> dict[str, Any]:
        """The constructor arguments, as given."""
        return {
            k: getattr(self, k)
            for k in (
                "variance", "error_threshold", "max_degree", "cluster_threshold",
                "n_clusters", "holdout", "situation", "min_improvement", "standardize",
                "cluster_on", "random_state", "constant",
            )
        }

    # ----------------------------------------------------------------- validation
    def _check_params(self, n_act: int) -> np.ndarray:
        md = self.max_degree
        if isinstance(md, bool) or not isinstance(md, numbers.Integral):
            raise TypeError(f"max_degree must be an int; got {type(md).__name__}")
        if md < 0:
            raise ValueError(
                f"max_degree must be >= 0; got {md} (0 means constant actions)"
            )
        if not 0.0 < float(self.variance) <= 1.0:
            raise ValueError(f"variance must lie in (0, 1]; got {self.variance}")
        if not 0.0 < float(self.holdout) < 1.0:
            raise ValueError(
                f"holdout must lie strictly between 0 and 1; got {self.holdout}"
            )
        thr = np.asarray(self.error_threshold, dtype=np.float64)
        if thr.ndim == 0:
            thr = np.full(n_act, float(thr))
        if thr.shape != (n_act,):
            raise ValueError(
                f"error_threshold has {thr.shape[0]} values for {n_act} actuators; give "
                "one value or one per actuator"
            )
        if not np.all(thr >= 0):
            raise ValueError(f"error_threshold must be >= 0; got {self.error_threshold}")
        if (self.cluster_threshold is None) == (self.n_clusters is None):
            raise ValueError(
                "give exactly one of cluster_threshold= and n_clusters= (set the other "
                "to None)"
            )
        return thr

    def _situation_index(self, traces: Traces) -> np.ndarray:
        names = traces.act_names + traces.obs_names
        if self.situation is None:
            return np.arange(len(names))
        wanted = list(self.situation)
        unknown = [w for w in wanted if w not in names]
        if unknown:
            raise ValueError(
                f"situation names {unknown} are not columns of the traces; available: "
                f"{names}"
            )
        if not wanted:
            raise ValueError("situation must name at least one column")
        return np.array([names.index(w) for w in wanted], dtype=np.int64)

    # ------------------------------------------------------------------------ fit
    def fit(self, traces: Traces, errors: ErrorsLike) -> SkillLearner:
        """Learn from ``traces`` and the error ``e(O_i)`` of every step.

        Parameters
        ----------
        traces : Traces
            Exploration traces.
        errors : ndarray of shape (sum(lengths),) or callable
            See :func:`cut_traces`.

        Returns
        -------
        self
        """
        if not isinstance(traces, Traces):
            raise TypeError(f"traces must be a Traces; got {type(traces).__name__}")
        thr = self._check_params(traces.n_act)
        if self.constant not in ("mean", "median"):
            raise ValueError(f"constant must be 'mean' or 'median'; got {self.constant!r}")
        if self.cluster_on not in ("situation", "all"):
            raise ValueError(
                f"cluster_on must be 'situation' or 'all'; got {self.cluster_on!r}"
            )
        sit_idx = self._situation_index(traces)
        rng = np.random.default_rng(self.random_state)

        kept, kept_index = cut_traces(traces, errors, min_improvement=self.min_improvement)
        if self.cluster_on == "situation":
            n_act = traces.n_act
            acts = sit_idx[sit_idx < n_act]
            feats = trace_features(
                kept, acts if acts.size else None, sit_idx[sit_idx >= n_act] - n_act
            )
        else:
            feats = trace_features(kept)
        labels = cluster_traces(
            feats, threshold=self.cluster_threshold, n_clusters=self.n_clusters,
            standardize=self.standardize,
        )
        reps = cluster_representatives(feats, labels, standardize=self.standardize)
        n_rep = reps.shape[0]
        if n_rep < 2:
            raise ValueError(
                f"only {n_rep} cluster representative(s) remain ({kept.n_traces} improving "
                "traces); record more traces or lower cluster_threshold / raise n_clusters"
            )
        I0, O0 = kept.starts()
        S = np.hstack([I0, O0])[reps][:, sit_idx]
        targets = kept.A[reps]
        pca = SituationPCA.fit(S, float(self.variance), standardize=self.standardize)
        Z = pca.transform(S)

        n_test = min(max(1, int(round(self.holdout * n_rep))), n_rep - 1)
        perm = rng.permutation(n_rep)
        train_mask = np.ones(n_rep, dtype=bool)
        train_mask[perm[:n_test]] = False

        selections, powers, coefs = [], [], []
        for i in range(traces.n_act):
            sel = select_polynomial_degree(
                Z[train_mask], targets[train_mask, i], Z[~train_mask], targets[~train_mask, i],
                threshold=float(thr[i]), max_degree=int(self.max_degree),
            )
            p, c = fit_polynomial(Z, targets[:, i], sel.degree)
            if sel.degree == 0 and self.constant == "median":
                c = np.full_like(c, np.median(targets[:, i]))
            selections.append(sel)
            powers.append(p)
            coefs.append(c)

        self.n_traces_in_ = traces.n_traces
        self.n_traces_kept_ = kept.n_traces
        self.n_clusters_ = n_rep
        self.kept_index_ = kept_index
        self.representatives_ = kept_index[reps]
        self.situation_columns_ = tuple((traces.act_names + traces.obs_names)[j] for j in sit_idx)
        self.situation_index_ = sit_idx
        self.act_names_ = traces.act_names
        self.obs_names_ = traces.obs_names
        self.action_kind_ = traces.action_kind
        self.pca_ = pca
        self.n_components_ = pca.n_components
        self.explained_variance_ratio_ = pca.explained_variance_ratio
        self.explained_variance_ = float(pca.explained_variance_ratio.sum())
        self.selections_ = selections
        self.degrees_ = np.array([s.degree for s in selections], dtype=np.int64)
        self.heldout_errors_ = [s.heldout_errors for s in selections]
        self.heldout_se_ = [s.heldout_se for s in selections]
        self.converged_ = np.array([s.converged for s in selections])
        self.powers_ = powers
        self.coefs_ = coefs
        self.Z_ = Z
        self.targets_ = targets
        self.train_mask_ = train_mask
        self.action_range_ = np.vstack([targets.min(axis=0), targets.max(axis=0)])
        self.z_range_ = np.vstack([Z.min(axis=0), Z.max(axis=0)])
        return self

    # ------------------------------------------------------------------ applying
    def _check_fitted(self) -> None:
        if not hasattr(self, "coefs_"):
            raise RuntimeError(
                "this SkillLearner is not fitted yet; call fit(traces, errors) first"
            )

    def situations(self, I: np.ndarray, O: np.ndarray) -> np.ndarray:  # noqa: E741
        """Situation columns of ``(I, O)``: arrays (M, n_act), (M, n_obs) -> (M, D)."""
        self._check_fitted()
        I = np.atleast_2d(np.asarray(I, dtype=np.float64))  # noqa: E741
        O = np.atleast_2d(np.asarray(O, dtype=np.float64))  # noqa: E741
        if I.shape[1] != len(self.act_names_) or O.shape[1] != len(self.obs_names_):
            raise ValueError(
                f"expected I with {len(self.act_names_)} and O with {len(self.obs_names_)} "
                f"columns; got {I.shape} and {O.shape}"
            )
        return np.hstack([I, O])[:, self.situation_index_]

    def transform(self, I: np.ndarray, O: np.ndarray) -> np.ndarray:  # noqa: E741
        """PCA coordinates of the situations ``(I, O)``, shape (M, n_components_)."""
        S = self.situations(I, O)
        return self.pca_.transform(S)

    def predict(self, I: np.ndarray, O: np.ndarray) -> np.ndarray:  # noqa: E741
        """The learned action ``A = f(PCA(I, O))`` for each row, shape (M, n_act)."""
        Z = self.transform(I, O)
        return np.column_stack(
            [polynomial_design(Z, p) @ c for p, c in zip(self.powers_, self.coefs_, strict=True)]
        )

    def to_skill(self, name: str, error: Callable[..., float], **kwargs: Any) -> Any:
        """A :class:`~sporadic.skills.learned.LearnedSkill` from this fit.

        ``kwargs`` go to ``LearnedSkill.from_learner`` (``goal_error``, ``patience``,
        ``error_name``, ...).
        """
        from .learned import LearnedSkill

        return LearnedSkill.from_learner(self, name=name, error=error, **kwargs)
