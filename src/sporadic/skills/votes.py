r"""Votes ``P_b(o_t | o_{t-1})``: how well skill ``b`` explains an observed step (Sec. 4.2).

The paper says the votes "are determined by means of the corresponding error function
with which the behaviours were learnt". Our reading (DESIGN.md Sec. 3): a skill knows
from its own executions how its error usually changes per step; a step whose error change
fits that, or is better, gets a high vote, a step that leaves the error where it was, or
moves it the wrong way, gets a low one. Two calibrated ways to turn that into a number in
[0, 1] are offered (``VOTE_METHODS``):

``"cdf"`` (default) -- the one-sided tail probability of the skill's own error changes.
    Let :math:`\Delta e = e(o_t) - e(o_{t-1})` (negative = progress) and let :math:`D` be
    the error change of a step drawn from the skill's own executions. The vote is

    .. math:: v(\Delta e) = P(D \ge \Delta e),

    the fraction of the skill's own steps that made at most as much progress as the
    observed one. A step that beats the skill's usual progress gets a vote near 1; a
    step that does not move the error gets the fraction of own steps that did not make
    progress either (small for a skill that reliably progresses); a step the wrong way
    gets less. Calibration (probability integral transform): for steps drawn from the
    skill's own distribution, :math:`P(v \le p) = p` for every ``p`` -- a vote of ``p``
    is as low as or lower than that of a fraction ``p`` of the skill's own steps. ``P`` is
    estimated by the empirical distribution of the recorded changes, smoothed with a
    Gaussian kernel of bandwidth ``h`` (Silverman's rule, widened by the observation
    noise: :math:`h^2 = h_S^2 + \sigma_{noise}^2`):
    :math:`v(x) = \frac{1}{n}\sum_i \Phi((D_i - x) / h)`, then kept inside
    :math:`[\frac{1}{2(n+1)}, 1 - \frac{1}{2(n+1)}]` (no vote is exactly 0 or 1 from a
    finite sample).

``"ratio"`` -- the posterior probability that the step came from the skill rather than
    from a "not this skill" null, from the two recorded distributions of error changes
    (the skill's own executions, and steps where it was not acting, e.g. random
    exploration or other skills), with prior ``prior`` on the skill:

    .. math:: v(\Delta e) = \frac{\pi f_1(\Delta e)}{\pi f_1(\Delta e) + (1-\pi) f_0(\Delta e)},

    with Gaussian kernel density estimates :math:`f_1, f_0`, made one-sided by taking
    the running maximum towards larger progress (a step with more progress never gets a
    lower vote). Calibration: on a mixture with that prior, steps with vote ``p`` come from
    the skill a fraction ``p`` of the time (reliability).

The state the step starts from (``"cdf"`` only, optional) -- "a skill that the robot
never used in state s gets a low vote there" (DESIGN.md Sec. 3). Given the observations
``c_i`` at which the skill's recorded steps started (its contexts), the applicability of
a context ``c`` is the conformal p-value of its k-nearest-neighbour distance ``r(c)``
(in a scaled space) among the leave-one-out distances ``r_i`` of the skill's own contexts:

    .. math:: a(c) = \frac{1 + \#\{i : r_i \ge r(c)\}}{n + 1},

uniform on the skill's own contexts, near ``1/(n+1)`` far from anywhere the skill has been
used. The two p-values are combined by Fisher's method for two: the product
:math:`x = v(\Delta e)\, a(c)` of two independent uniforms has
:math:`P(x \le q) = q (1 - \ln q)`, so the vote

    .. math:: v(\Delta e, c) = x (1 - \ln x)

is again uniform on the skill's own steps (calibrated as above), and low when either the
error change or the state does not fit the skill.

Votes are per observed step; the error changes must be measured at the same step length
as the executions the model was fitted on (one control step, ``CONTROL_DT``).
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from scipy.special import ndtr

__all__ = ["VOTE_METHODS", "VoteModel", "delta_errors", "fit_skill_votes", "step_votes"]

VOTE_METHODS = ("cdf", "ratio")
_FORMAT = "sporadic.vote_model/1"


def delta_errors(errors: Any, lengths: Any = None) -> np.ndarray:
    """Per-step error changes ``e_t - e_{t-1}`` within each sequence.

    Parameters
    ----------
    errors : array-like of shape (sum(lengths),)
        Errors of one or several executions, concatenated.
    lengths : array-like of int, optional
        Length of each execution (HMM style); None means one sequence.

    Returns
    -------
    ndarray of shape (sum(lengths) - n_sequences,)

    Examples
    --------
    >>> delta_errors([3.0, 2.0, 1.5, 9.0, 8.0], lengths=[3, 2])
    array([-1. , -0.5, -1. ])
    """
    e = np.asarray(errors, dtype=np.float64).reshape(-1)
    if lengths is None:
        return np.diff(e)
    lengths = np.asarray(lengths, dtype=np.int64)
    if lengths.sum() != e.shape[0]:
        raise ValueError(
            f"lengths sum to {int(lengths.sum())} but errors has {e.shape[0]} entries"
        )
    d = np.diff(e)
    ends = np.cumsum(lengths)[:-1] - 1  # diff across a boundary sits at index end-of-seq
    keep = np.ones(d.shape[0], dtype=bool)
    keep[ends[ends < d.shape[0]]] = False
    return d[keep]


def _check_deltas(x: Any, name: str, min_n: int = 2) -> np.ndarray:
    arr = np.asarray(x, dtype=np.float64).reshape(-1)
    if arr.shape[0] < min_n:
        raise ValueError(
            f"{name} has {arr.shape[0]} error changes; a vote model needs at least {min_n} "
            "(record more executions)"
        )
    if not np.all(np.isfinite(arr)):
        raise ValueError(
            f"{name} contains NaN or inf; drop steps where the error is undefined"
        )
    return arr


def _silverman(x: np.ndarray) -> float:
    n = x.shape[0]
    sd = float(np.std(x, ddof=1)) if n > 1 else 0.0
    q75, q25 = np.percentile(x, [75, 25])
    iqr_sd = (q75 - q25) / 1.349
    # a degenerate IQR (most mass on one value) says nothing about the spread: use sd
    spread = min(sd, iqr_sd) if iqr_sd > 1e-3 * sd else sd
    return 0.9 * spread * n ** (-0.2)


def _quantile_points(x: np.ndarray, m: int) -> np.ndarray:
    x = np.sort(x)
    if x.shape[0] <= m:
        return x
    # mid-quantiles of m equal-mass bins represent the distribution with m points
    q = (np.arange(m) + 0.5) / m
    return np.quantile(x, q)


class VoteModel:
    """Calibrated votes for one skill from the error changes of its own executions.

    See the module docstring for the derivation of both methods.

    Parameters
    ----------
    method : {"cdf", "ratio"}
    noise_std : float
        Standard deviation of the noise on an observed error change (e.g. from noisy
        observations of another robot); widens the kernel so that votes are calibrated
        for noisy steps.
    bandwidth : float or None
        Kernel bandwidth in error units; None for Silverman's rule.
    prior : float
        ``"ratio"`` only: prior probability that a step comes from this skill.
    max_points : int
        The fitted distributions are summarised by at most this many quantiles (and at
        most this many contexts are kept, evenly subsampled).
    k_neighbors : int
        ``k`` of the context's k-nearest-neighbour distance.
    context_scale : array-like of shape (d,) or None
        Per-column scale of the contexts (distances are measured in ``c / scale``); None
        uses the standard deviation of the fitted contexts. Give one scale shared by all
        skills (e.g. the spread of all the robot's observations) so that their
        applicabilities are comparable.

    Attributes
    ----------
    points_ : ndarray
        Quantile summary of the skill's own error changes.
    null_points_ : ndarray or None
        Same for the null (``"ratio"``).
    bandwidth_, null_bandwidth_ : float
    n_ : int
        Number of own error changes fitted.
    contexts_ : ndarray of shape (m, d) or None
        Scaled contexts kept for the applicability (None: votes ignore the state).
    context_radii_ : ndarray of shape (m,) or None
        Their sorted leave-one-out k-NN distances.
    context_scale_ : ndarray of shape (d,) or None
    context_dim_ : int
        ``d`` (0 without contexts).

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> vm = VoteModel().fit(rng.normal(-0.05, 0.01, size=2000))
    >>> v = vm.vote([1.0, 1.0, 1.0], [0.90, 0.95, 1.0])   # better, typical, no progress
    >>> bool(v[0] > 0.99), bool(0.3 < v[1] < 0.7), bool(v[2] < 0.01)
    (True, True, True)
    """

    def __init__(
        self,
        method: str = "cdf",
        *,
        noise_std: float = 0.0,
        bandwidth: float | None = None,
        prior: float = 0.5,
        max_points: int = 2000,
        k_neighbors: int = 5,
        context_scale: Any = None,
    ) -> None:
        self.method = method
        self.noise_std = noise_std
        self.bandwidth = bandwidth
        self.prior = prior
        self.max_points = max_points
        self.k_neighbors = k_neighbors
        self.context_scale = context_scale

    def _bw(self, x: np.ndarray) -> float:
        h = _silverman(x) if self.bandwidth is None else float(self.bandwidth)
        h = float(np.hypot(h, self.noise_std))
        # all recorded changes (nearly) identical and no noise: a tiny kernel, so that
        # the vote is (almost) a step function at that value
        return max(h, 1e-9 * max(1.0, float(np.max(np.abs(x)))))

    def fit(
        self, delta_errors: Any, null_delta_errors: Any = None, *, contexts: Any = None
    ) -> VoteModel:
        """Fit from the skill's own per-step error changes ``e_t - e_{t-1}``.

        Parameters
        ----------
        delta_errors : array-like of shape (n,)
            Error changes of steps where the skill was active (e.g. :func:`delta_errors`
            of its executions; the steps where it made progress, if the vote should
            say how well a step fits the skill's progress).
        null_delta_errors : array-like of shape (m,), optional
            Error changes of the skill's error on steps where it was not acting;
            required by ``method="ratio"``, ignored by ``"cdf"``.
        contexts : array-like of shape (n, d), optional
            The observation ``o_{t-1}`` each of those steps started from (``"cdf"``
            only); then votes also need the context of the observed step.

        Returns
        -------
        self
        """
        if self.method not in VOTE_METHODS:
            raise ValueError(f"method must be one of {VOTE_METHODS}; got {self.method!r}")
        if not self.noise_std >= 0:
            raise ValueError(f"noise_std must be >= 0; got {self.noise_std}")
        if self.bandwidth is not None and not self.bandwidth > 0:
            raise ValueError(f"bandwidth must be > 0 or None; got {self.bandwidth}")
        if not 0.0 < self.prior < 1.0:
            raise ValueError(f"prior must lie in (0, 1); got {self.prior}")
        if int(self.max_points) != self.max_points or self.max_points < 2:
            raise ValueError(f"max_points must be an integer >= 2; got {self.max_points}")
        if int(self.k_neighbors) != self.k_neighbors or self.k_neighbors < 1:
            raise ValueError(f"k_neighbors must be a positive integer; got {self.k_neighbors}")
        own = _check_deltas(delta_errors, "delta_errors")
        self.n_ = int(own.shape[0])
        self._fit_contexts(contexts)
        self.bandwidth_ = self._bw(own)
        self.points_ = _quantile_points(own, int(self.max_points))
        self.null_points_ = None
        self.null_bandwidth_ = float("nan")
        if self.method == "ratio":
            if null_delta_errors is None:
                raise ValueError(
                    "method='ratio' needs null_delta_errors: the skill's error changes on "
                    "steps where it was not acting (e.g. random exploration); or use "
                    "method='cdf'"
                )
            null = _check_deltas(null_delta_errors, "null_delta_errors")
            self.null_bandwidth_ = self._bw(null)
            self.null_points_ = _quantile_points(null, int(self.max_points))
            self._build_ratio_grid()
        return self

    def _fit_contexts(self, contexts: Any) -> None:
        self.contexts_ = self.context_radii_ = self.context_scale_ = None
        self.context_dim_ = 0
        if contexts is None:
            return
        if self.method != "cdf":
            raise ValueError("contexts are supported with method='cdf' only")
        C = np.asarray(contexts, dtype=np.float64)
        if C.ndim != 2 or C.shape[0] != self.n_:
            raise ValueError(
                f"contexts must have shape ({self.n_}, d), one observation per error "
                f"change; got {C.shape}"
            )
        if not np.all(np.isfinite(C)):
            raise ValueError("contexts contain NaN or inf")
        k = int(self.k_neighbors)
        if C.shape[0] < k + 2:
            raise ValueError(
                f"contexts need at least k_neighbors + 2 = {k + 2} rows; got {C.shape[0]}"
            )
        if self.context_scale is None:
            scale = C.std(axis=0)
        else:
            scale = np.asarray(self.context_scale, dtype=np.float64).reshape(-1)
            if scale.shape != (C.shape[1],):
                raise ValueError(
                    f"context_scale has {scale.shape[0]} values for {C.shape[1]} context columns"
                )
        floor = 1e-9 * max(1.0, float(np.max(np.abs(scale))))
        scale = np.where(scale > floor, scale, 1.0)
        m = int(self.max_points)
        if C.shape[0] > m:
            C = C[np.linspace(0, C.shape[0] - 1, m).round().astype(np.int64)]
        Cs = C / scale
        from scipy.spatial import cKDTree

        d, _ = cKDTree(Cs).query(Cs, k=k + 1)  # the nearest is the point itself
        self.contexts_ = Cs
        self.context_radii_ = np.sort(d[:, -1])
        self.context_scale_ = scale
        self.context_dim_ = int(C.shape[1])

    def applicability(self, contexts: Any) -> np.ndarray:
        """The conformal p-value ``a(c)`` of each context (see the module docstring)."""
        self._check_fitted()
        if self.contexts_ is None:
            raise ValueError("this VoteModel was fitted without contexts")
        C = np.atleast_2d(np.asarray(contexts, dtype=np.float64))
        if C.shape[1] != self.context_dim_:
            raise ValueError(
                f"contexts have {C.shape[1]} columns; the model was fitted on "
                f"{self.context_dim_}"
            )
        if not np.all(np.isfinite(C)):
            raise ValueError("contexts contain NaN or inf")
        from scipy.spatial import cKDTree

        k = int(self.k_neighbors)
        d, _ = cKDTree(self.contexts_).query(C / self.context_scale_, k=k)
        r = d.reshape(C.shape[0], -1)[:, -1]
        n = self.context_radii_.shape[0]
        at_least = n - np.searchsorted(self.context_radii_, r, side="left")
        return (1.0 + at_least) / (n + 1.0)

    # ------------------------------------------------------------------ kernels
    def _check_fitted(self) -> None:
        if not hasattr(self, "points_"):
            raise RuntimeError("this VoteModel is not fitted yet; call fit(delta_errors) first")

    @staticmethod
    def _survival(points: np.ndarray, h: float, x: np.ndarray, chunk: int = 4096) -> np.ndarray:
        """``mean_i Phi((points_i - x) / h)`` for every x (smoothed P(D >= x))."""
        out = np.empty(x.shape[0])
        for a in range(0, x.shape[0], chunk):
            xs = x[a : a + chunk]
            with np.errstate(over="ignore"):  # +-inf standardised distances are fine
                out[a : a + chunk] = ndtr((points[None, :] - xs[:, None]) / h).mean(axis=1)
        return out

    @staticmethod
    def _density(points: np.ndarray, h: float, x: np.ndarray, chunk: int = 4096) -> np.ndarray:
        out = np.empty(x.shape[0])
        for a in range(0, x.shape[0], chunk):
            with np.errstate(over="ignore", under="ignore"):
                u = (x[a : a + chunk, None] - points[None, :]) / h
                out[a : a + chunk] = np.exp(-0.5 * u * u).mean(axis=1) / (h * np.sqrt(2 * np.pi))
        return out

    def _build_ratio_grid(self) -> None:
        own, null = self.points_, self.null_points_
        h1, h0 = self.bandwidth_, self.null_bandwidth_
        lo = min(own.min() - 5 * h1, null.min() - 5 * h0)
        hi = max(own.max() + 5 * h1, null.max() + 5 * h0)
        grid = np.linspace(lo, hi, 1024)
        f1 = self._density(own, h1, grid)
        f0 = self._density(null, h0, grid)
        tiny = 1e-300
        num = self.prior * f1
        post = num / np.maximum(num + (1 - self.prior) * f0, tiny)
        # where both densities vanish the posterior is undefined: 0 there, and the
        # running maximum below fills the side of more progress than ever recorded
        post[(num + (1 - self.prior) * f0) <= tiny] = 0.0
        # one-sided: more progress (smaller delta e) never lowers the vote
        post = np.maximum.accumulate(post[::-1])[::-1]
        self._grid, self._post = grid, post

    # -------------------------------------------------------------------- votes
    def vote_deltas(self, delta_errors: Any, contexts: Any = None) -> np.ndarray:
        """Votes for observed error changes ``e_t - e_{t-1}``, same shape, in (0, 1).

        ``contexts`` (shape (n, d), the observations the steps started from) is needed
        if and only if the model was fitted with contexts.
        """
        self._check_fitted()
        if (contexts is None) != (self.contexts_ is None):
            raise ValueError(
                "this VoteModel was fitted with contexts: pass the observations o_{t-1} "
                "of the steps" if contexts is None else
                "this VoteModel was fitted without contexts; do not pass any"
            )
        x = np.asarray(delta_errors, dtype=np.float64)
        shape = x.shape
        x = x.reshape(-1)
        if not np.all(np.isfinite(x)):
            raise ValueError(
                "observed error changes contain NaN or inf; an error function must be "
                "finite for every observation"
            )
        eps = 0.5 / (self.n_ + 1)
        if self.method == "cdf":
            v = np.clip(self._survival(self.points_, self.bandwidth_, x), eps, 1.0 - eps)
        else:
            v = np.clip(np.interp(x, self._grid, self._post), eps, 1.0 - eps)
        if contexts is not None:
            a = self.applicability(contexts)
            if a.shape[0] != x.shape[0]:
                raise ValueError(
                    f"got {a.shape[0]} contexts for {x.shape[0]} error changes"
                )
            q = v * a  # Fisher's combination of two p-values, in closed form
            v = q * (1.0 - np.log(q))
        return v.reshape(shape)

    def vote(self, errors_t_minus_1: Any, errors_t: Any, contexts: Any = None) -> np.ndarray:
        """Votes for steps with errors ``e(o_{t-1})`` and ``e(o_t)``: arrays of shape (T-1,).

        ``contexts``: the observations ``o_{t-1}``, shape (T-1, d), for a model fitted
        with contexts.
        """
        a = np.asarray(errors_t_minus_1, dtype=np.float64)
        b = np.asarray(errors_t, dtype=np.float64)
        if a.shape != b.shape:
            raise ValueError(
                f"errors_t_minus_1 has shape {a.shape} but errors_t has shape {b.shape}"
            )
        return self.vote_deltas(b - a, contexts)

    def vote_episode(self, errors: Any, observations: Any = None) -> np.ndarray:
        """Votes for every step of one episode's errors ``e(o_1..o_T)``: shape (T-1,).

        ``observations`` (shape (T, >= d)) supplies the contexts ``o_{t-1}`` (their first
        ``context_dim_`` columns) for a model fitted with contexts.
        """
        e = np.asarray(errors, dtype=np.float64).reshape(-1)
        if e.shape[0] < 2:
            raise ValueError(f"an episode needs at least 2 observations; got {e.shape[0]}")
        ctx = None
        if self.contexts_ is not None:
            if observations is None:
                raise ValueError(
                    "this VoteModel was fitted with contexts: pass the episode's observations"
                )
            ctx = _context_rows(observations, self.context_dim_)[:-1]
        return self.vote(e[:-1], e[1:], ctx)

    # ---------------------------------------------------------------------- I/O
    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the fitted model to ``.npz`` (arrays + JSON ``meta``; no pickling)."""
        self._check_fitted()
        meta = {
            "format": _FORMAT, "method": self.method, "noise_std": self.noise_std,
            "bandwidth": self.bandwidth, "prior": self.prior, "max_points": self.max_points,
            "n": self.n_, "bandwidth_": self.bandwidth_, "null_bandwidth_": self.null_bandwidth_,
            "k_neighbors": self.k_neighbors,
        }
        arrays = {"points": self.points_}
        if self.null_points_ is not None:
            arrays["null_points"] = self.null_points_
        if self.contexts_ is not None:
            arrays["contexts"] = self.contexts_
            arrays["context_radii"] = self.context_radii_
            arrays["context_scale"] = self.context_scale_
        np.savez(path, meta=np.array(json.dumps(meta)), **arrays)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> VoteModel:
        """Read a model written by :meth:`save`."""
        with np.load(path, allow_pickle=False) as f:
            meta = json.loads(str(f["meta"]))
            if meta.get("format") != _FORMAT:
                raise ValueError(
                    f"{path} has format {meta.get('format')!r}; this version reads {_FORMAT!r}"
                )
            vm = cls(
                meta["method"], noise_std=meta["noise_std"], bandwidth=meta["bandwidth"],
                prior=meta["prior"], max_points=meta["max_points"],
                k_neighbors=meta["k_neighbors"],
            )
            vm.n_ = int(meta["n"])
            vm.contexts_ = vm.context_radii_ = vm.context_scale_ = None
            vm.context_dim_ = 0
            if "contexts" in f.files:
                vm.contexts_ = f["contexts"].copy()
                vm.context_radii_ = f["context_radii"].copy()
                vm.context_scale_ = f["context_scale"].copy()
                vm.context_dim_ = int(vm.contexts_.shape[1])
            vm.bandwidth_ = float(meta["bandwidth_"])
            vm.null_bandwidth_ = float(meta["null_bandwidth_"])
            vm.points_ = f["points"].copy()
            vm.null_points_ = f["null_points"].copy() if "null_points" in f.files else None
        if vm.method == "ratio":
            vm._build_ratio_grid()
        return vm


def _context_rows(observations: Any, d: int) -> np.ndarray:
    """The first ``d`` columns of an episode's observations as an array (T, d)."""
    if isinstance(observations, np.ndarray):
        X = np.asarray(observations, dtype=np.float64)
    else:
        seq = list(observations)
        if seq and hasattr(seq[0], "vector"):
            vecs = [o.vector() for o in seq]
            if len(vecs[0]) < d and hasattr(seq[0], "full_vector"):
                vecs = [o.full_vector() for o in seq]
            X = np.asarray(vecs, dtype=np.float64)
        else:
            X = np.asarray(seq, dtype=np.float64)
    if X.ndim != 2 or X.shape[1] < d:
        raise ValueError(
            f"observations must give at least {d} context columns per step; got shape {X.shape}"
        )
    return X[:, :d]


def step_votes(
    skills_and_error_fns: Sequence[tuple[VoteModel, Callable[[Any], Any]]],
    observations: Any,
) -> np.ndarray:
    """Votes of several skills for every step of one episode.

    Parameters
    ----------
    skills_and_error_fns : sequence of (VoteModel, error_fn)
        One pair per skill ``b``; ``error_fn(observations) -> ndarray of shape (T,)``
        evaluates the skill's error on every observation of the episode.
    observations : ndarray of shape (T, n_obs) or sequence of T observations
        Passed unchanged to every ``error_fn``; models fitted with contexts take the first
        ``context_dim_`` columns of ``o_{t-1}`` (e.g. the paper's o: the first 6 fields of
        an ``Observation.full_vector``).

    Returns
    -------
    ndarray of shape (T-1, B)
        ``[t-1, b]`` is skill ``b``'s vote ``P_b(o_t | o_{t-1})``.
    """
    pairs = list(skills_and_error_fns)
    if not pairs:
        raise ValueError("step_votes needs at least one (VoteModel, error_fn) pair")
    T = len(observations)
    if T < 2:
        raise ValueError(f"an episode needs at least 2 observations; got {T}")
    out = np.empty((T - 1, len(pairs)))
    for b, (model, fn) in enumerate(pairs):
        if not isinstance(model, VoteModel):
            raise TypeError(
                f"skills_and_error_fns[{b}][0] must be a VoteModel; got {type(model).__name__}"
            )
        e = np.asarray(fn(observations), dtype=np.float64)
        if e.shape != (T,):
            raise ValueError(
                f"error function {b} returned shape {e.shape} for {T} observations; it must "
                "return one error per observation"
            )
        out[:, b] = model.vote_episode(e, observations if model.context_dim_ else None)
    return out


def fit_skill_votes(
    episodes: Sequence[Any],
    error_fn: Callable[[Any], Any],
    *,
    active: Sequence[Any] | None = None,
    progress_only: bool = True,
    context_dim: int | None = 6,
    **kwargs: Any,
) -> VoteModel:
    """A :class:`VoteModel` for one skill from recorded episodes of the robot itself.

    Parameters
    ----------
    episodes : sequence of ndarray of shape (T_k, n_obs)
        Observation sequences (e.g. ``Observation.full_vector`` per step) in which the
        skill ran, at the control step.
    error_fn : callable
        The skill's vectorised error function, ``(T, n_obs) -> (T,)``.
    active : sequence of bool arrays of shape (T_k - 1,), optional
        Which steps ``o_{t-1} -> o_t`` of each episode the skill produced (e.g. from the
        robot's own record of which skill ran); None: all steps (pure executions).
    progress_only : bool
        Fit on the active steps that lowered the error only ("when it is active and
        making progress"): then a step that leaves the error where it was gets a low vote.
    context_dim : int or None
        Use the first ``context_dim`` observation columns of ``o_{t-1}`` as the state
        factor (6: the paper's o); None ignores the state.
    **kwargs
        Passed to :class:`VoteModel` (``k_neighbors``, ``context_scale``, ``noise_std``...).

    Returns
    -------
    VoteModel
        Fitted.
    """
    eps = list(episodes)
    if not eps:
        raise ValueError("fit_skill_votes needs at least one episode")
    if active is not None and len(active) != len(eps):
        raise ValueError(f"active has {len(active)} masks for {len(eps)} episodes")
    deltas, ctxs = [], []
    for k, ep in enumerate(eps):
        obs = np.asarray(ep, dtype=np.float64)
        if obs.ndim != 2 or obs.shape[0] < 2:
            raise ValueError(f"episode {k} must have shape (T >= 2, n_obs); got {obs.shape}")
        e = np.asarray(error_fn(obs), dtype=np.float64)
        d = np.diff(e)
        m = np.ones(d.shape[0], dtype=bool)
        if active is not None:
            m = np.asarray(active[k], dtype=bool)
            if m.shape != d.shape:
                raise ValueError(
                    f"active[{k}] has shape {m.shape}; expected {d.shape} (one per step)"
                )
        if progress_only:
            m = m & (d < 0)
        deltas.append(d[m])
        if context_dim:
            ctxs.append(obs[:-1, :context_dim][m])
    D = np.concatenate(deltas)
    C = np.concatenate(ctxs) if context_dim else None
    return VoteModel(**kwargs).fit(D, contexts=C)
