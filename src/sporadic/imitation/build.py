r"""Build a :class:`~sporadic.imitation.RecognitionModel` from what the imitator knows.

RECOGNIZE (Alg. 1) explains the demonstrator's subjective observations with the imitator's
*own* regions, skills and SMDP. This module turns those into the arrays of the
:class:`~sporadic.imitation.RecognitionModel` contract. Recognition sees only the observed
episode (:class:`~sporadic.imitation.perspective.SubjectiveEpisode`): nothing of the
demonstrator's labels, actuators or battery enters.

Emissions -- :func:`marginal_log_emission`
    The imitator's abstraction (:class:`~sporadic.strategy.NearestNeighbourAbstraction`)
    works on its *region vector* (e.g. ``ball_in_view, w_b, d_z, d_c, battery``). Fields the
    imitator cannot see from outside (the battery) are marginalised out: the abstraction's
    emission is a mixture of isotropic Gaussians, whose marginal over the visible dimensions
    is the same mixture over those dimensions alone, so this is exact. Invalid frames
    (long gaps in sight) get the same emission for every region (uninformative).

Votes -- :class:`SkillVotes`, :func:`change_noise`
    A skill's vote for step t is computed from its error function, calibrated on the error
    changes of the imitator's own executions of that skill:

    1. The *step change* of skill b's error at step t is the median of the per-step changes
       :math:`e_b(o_{k+1}) - e_b(o_k)` over the centred window :math:`k \in [t-h, t+h]`
       (``window = 2h + 1`` steps, shrinking at the ends; :func:`window_changes`). The
       median integrates the noisy evidence over ``window`` steps yet ignores a single
       jump (an error function with a step, such as approach goal's held-ball penalty).
    2. The imitator's own executions give the same statistic for its own steps; those that
       made progress (< 0) are the skill's calibration sample :math:`D_b`.
    3. The observed change carries observation noise of standard deviation
       :math:`\sigma_t` (per step and skill, from :func:`change_noise`: the imitator knows
       its own sensor noise and propagates it through the perspective transform). The vote
       is the posterior probability that the step was made by the skill rather than by a
       demonstrator that stood still (its error did not change, and only noise is seen):

       .. math::

           P_b(o_t | o_{t-1}) = \frac{\pi f_1(x)}{\pi f_1(x) + (1 - \pi) f_0(x)},
           \quad f_1 = \hat p_{D_b} * N(0, \sigma_t^2), \quad f_0 = N(0, \sigma_t^2),

       with prior :math:`\pi` (``prior``, default 1/2), made monotone (more progress never
       lowers the vote). This is :class:`~sporadic.skills.VoteModel` with
       ``method="ratio"``, the kernel bandwidth :math:`\sigma_t` for both densities and the
       null sample "no change". Calibration: on a mixture of the skill's own steps and
       standing-still steps (prior :math:`\pi`), seen with that noise, a vote ``p`` is right
       a fraction ``p`` of the time; ``theta = 1/2`` means "more likely my skill than
       nothing".
    Steps that touch an invalid frame get the vote ``theta`` from every skill: they
    neither prefer a skill nor declare a missing link.

Applicability -- :func:`applicability`
    :math:`a(s, b) = (n_{sb} + \epsilon) / (n_{sb} + 1)` from the SMDP's visit counts
    :math:`n_{sb}` (``visits_``) with :math:`\epsilon` = :data:`APPLICABILITY_FLOOR`: a skill
    never used in region s gets :math:`\epsilon`, one use 0.52, nine uses 0.9 (the posterior
    mean of "b works in s" after :math:`n_{sb}` successes, with a pseudo-count of
    :math:`\epsilon` for and :math:`1 - \epsilon` against).
    RECOGNIZE multiplies the applicability into the vote of *every step*, while
    :math:`a(s, b)` is the chance that a *run* of b works in s; spread over a run of the
    skill's mean duration :math:`d(s, b)` (steps), each step carries
    :math:`a(s, b)^{1 / d(s, b)}`, so that a run of typical length carries :math:`a(s, b)`
    once (otherwise a long run would pay the same doubt again at every step).

Novelty -- :func:`change_range`, :func:`novel_steps`
    A vote weighs "my skill" against "standing still", and a skill that stalls (turning
    against a ball in its paddles, pushing into the platform's side) is also seen standing
    still: low votes alone do not tell an unknown skill from a known one that makes no
    progress. The evidence of an unknown skill is progress the imitator's own skills never
    made: over its own executions it records, for every one of its error functions, the
    smallest and largest change over ``span`` steps (:func:`change_range`); an observed step
    whose error falls over the ``span`` steps around it by more than the imitator's own
    largest fall, beyond ``tolerance`` noise standard deviations (:func:`change_noise` with
    ``span``), is *novel* (:func:`novel_steps`). A span, not a single step, because an error
    with a step (approach goal's held-ball penalty) is as sensitive to noise as its step is
    high right at the step, but not a few frames before and after it. A run of low votes is
    a missing link only if it holds a novel step
    (:func:`~sporadic.imitation.explained_segments`). In the paper's experiment the lift is
    such a step: the approach-goal error drops by its held-ball penalty, which no approach
    of the imitator's (it cannot lift) ever did.

Transitions, durations, prior
    ``transitions`` are the SMDP's :math:`T(s', b, s)`; ``mean_duration`` is the SMDP's mean
    run time (seconds) divided by the control step (observation steps), where a skill was
    never tried in a region its visit-weighted mean over all regions, and at least 1;
    ``log_prior`` is the frequency of each region among the start and end regions of the
    imitator's experiences, with one pseudo-count each.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
from scipy.special import logsumexp

from sporadic.imitation.perspective import SubjectiveEpisode
from sporadic.imitation.recognize import RecognitionModel
from sporadic.skills.votes import VoteModel
from sporadic.strategy import NearestNeighbourAbstraction, StrategyLayer
from sporadic.world import ObservedEpisode

__all__ = [
    "APPLICABILITY_FLOOR",
    "NOVELTY_TOLERANCE",
    "VOTE_WINDOW",
    "ImitatorKnowledge",
    "SkillVotes",
    "applicability",
    "build_recognition_model",
    "change_noise",
    "change_range",
    "novel_steps",
    "span_changes",
    "greedy_policy",
    "smoothed_durations",
    "smoothed_transitions",
    "marginal_log_emission",
    "window_changes",
]

VOTE_WINDOW: int = 9
"""Default window (observation steps, odd) of the median error change of a vote."""

APPLICABILITY_FLOOR: float = 0.05
"""Applicability :math:`\\epsilon` of a skill in a region where it was never used."""

NOVELTY_TOLERANCE: float = 4.0
"""Noise standard deviations by which a step's change must leave the own range to be novel."""

_NOISE_LEVELS = np.geomspace(1e-3, 2.0, 34)
_FORMAT = "sporadic.skill_votes/1"


# --------------------------------------------------------------------------- changes


def _check_window(window: object) -> int:
    if isinstance(window, bool) or not isinstance(window, int | np.integer):
        raise TypeError(f"window must be an odd int >= 1; got {type(window).__name__}")
    if window < 1 or window % 2 == 0:
        raise ValueError(f"window must be an odd int >= 1 (2h + 1 steps); got {window}")
    return int(window)


def window_changes(errors: Any, window: int = VOTE_WINDOW) -> np.ndarray:
    """Median of the per-step error changes over a centred window, per step.

    Parameters
    ----------
    errors : array-like of shape (T,)
        A skill's error at every observation of one sequence.
    window : odd int
        ``2h + 1``: step t uses the changes of steps ``t - h .. t + h`` that exist.

    Returns
    -------
    ndarray of shape (T - 1,)

    Examples
    --------
    One jump in an otherwise steady fall does not move the median:

    >>> window_changes([5.0, 4.9, 4.8, 3.7, 3.6, 3.5], window=3).round(2).tolist()
    [-0.1, -0.1, -0.1, -0.1, -0.1]
    """
    window = _check_window(window)
    e = np.asarray(errors, dtype=np.float64).reshape(-1)
    if e.shape[0] < 2:
        raise ValueError(f"errors has {e.shape[0]} entries; a change needs at least 2")
    if not np.all(np.isfinite(e)):
        raise ValueError("errors must be finite (an error function is defined everywhere)")
    d = np.diff(e)
    h = window // 2
    if h == 0 or d.shape[0] == 1:
        return d
    padded = np.concatenate([np.full(h, np.nan), d, np.full(h, np.nan)])
    view = np.lib.stride_tricks.sliding_window_view(padded, window)
    return np.nanmedian(view, axis=1)


# --------------------------------------------------------------------------- votes


class SkillVotes:
    r"""Calibrated votes of one skill, from the error traces of its own executions.

    See the module docstring (Votes) for the derivation.

    Parameters
    ----------
    window : odd int
        Window of the median error change (:func:`window_changes`).
    prior : float in (0, 1)
        :math:`\pi`, the prior of "the skill" against "standing still".
    min_noise : float
        Smallest noise standard deviation used (error units per step); keeps the kernel
        from collapsing where the observation happens to be noise-free.

    Attributes
    ----------
    changes_ : ndarray of shape (n,)
        The calibration sample :math:`D_b`: window changes of own steps that made progress.
    n_executions_ : int

    Examples
    --------
    A skill that lowers its error by about 0.05 per step:

    >>> rng = np.random.default_rng(0)
    >>> runs = [np.cumsum(-rng.uniform(0.03, 0.07, size=30)) + 5 for _ in range(20)]
    >>> sv = SkillVotes(window=3).fit(np.concatenate(runs), lengths=[30] * 20)
    >>> v = sv.vote(np.array([-0.05, 0.0, 0.05]), noise_std=0.01)
    >>> bool(v[0] > 0.99), bool(v[1] < 0.1), bool(v[2] < 0.01)
    (True, True, True)
    """

    def __init__(self, window: int = VOTE_WINDOW, prior: float = 0.5, min_noise: float = 1e-3):
        self.window = window
        self.prior = prior
        self.min_noise = min_noise

    def fit(self, errors: Any, lengths: Any = None) -> SkillVotes:
        """Fit from the skill's own executions.

        Parameters
        ----------
        errors : array-like of shape (sum(lengths),)
            The skill's error at every observation of each execution, concatenated (the
            observation before its first step, then after each step).
        lengths : array-like of int, optional
            Observations per execution (HMM style); None: one execution.

        Returns
        -------
        self
        """
        _check_window(self.window)
        if not 0.0 < float(self.prior) < 1.0:
            raise ValueError(f"prior must lie in (0, 1); got {self.prior!r}")
        if not (math.isfinite(self.min_noise) and self.min_noise > 0):
            raise ValueError(f"min_noise must be > 0; got {self.min_noise!r}")
        e = np.asarray(errors, dtype=np.float64).reshape(-1)
        n = np.asarray([e.shape[0]] if lengths is None else lengths, dtype=np.int64)
        if n.sum() != e.shape[0] or (n < 1).any():
            raise ValueError(
                f"lengths must be positive and sum to len(errors) = {e.shape[0]}; got "
                f"{n.tolist()[:10]} (sum {int(n.sum())})"
            )
        parts = []
        for a, b in zip(np.r_[0, np.cumsum(n)[:-1]], np.cumsum(n), strict=True):
            if b - a >= 2:
                parts.append(window_changes(e[a:b], self.window))
        d = np.concatenate(parts) if parts else np.zeros(0)
        d = d[d < 0]
        if d.shape[0] < 2:
            raise ValueError(
                f"the executions hold {d.shape[0]} step(s) in which the skill made progress; "
                "votes need at least 2 (let the imitator run the skill more)"
            )
        self.changes_ = d
        self.n_executions_ = int(len(parts))
        self._models: dict[int, VoteModel] = {}
        return self

    def _check_fitted(self) -> None:
        if not hasattr(self, "changes_"):
            raise RuntimeError("this SkillVotes is not fitted; call fit(errors, lengths) first")

    def _model(self, level: int) -> VoteModel:
        m = self._models.get(level)
        if m is None:
            m = VoteModel(
                "ratio", bandwidth=float(_NOISE_LEVELS[level]), prior=float(self.prior)
            ).fit(self.changes_, np.zeros(16))
            self._models[level] = m
        return m

    def vote(self, changes: Any, noise_std: Any) -> np.ndarray:
        """Votes for observed window changes with per-step noise.

        Parameters
        ----------
        changes : array-like of shape (n,)
            :func:`window_changes` of the skill's error on the observed episode.
        noise_std : float or array-like of shape (n,)
            Noise standard deviation of each change (rounded up to a grid of 34 levels
            between 1e-3 and 2, and at least ``min_noise``).

        Returns
        -------
        ndarray of shape (n,) in (0, 1)
        """
        self._check_fitted()
        x = np.asarray(changes, dtype=np.float64).reshape(-1)
        s = np.broadcast_to(np.asarray(noise_std, dtype=np.float64), x.shape)
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(s)) and np.all(s >= 0)):
            raise ValueError("changes and noise_std must be finite (noise_std >= 0)")
        s = np.maximum(s, self.min_noise)
        lv = np.minimum(np.searchsorted(_NOISE_LEVELS, s, side="left"), len(_NOISE_LEVELS) - 1)
        out = np.empty_like(x)
        for k in np.unique(lv):
            sel = lv == k
            out[sel] = self._model(int(k)).vote_deltas(x[sel])
        return out

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write to ``.npz`` (arrays and a JSON ``meta``; no pickle)."""
        self._check_fitted()
        meta = {"format": _FORMAT, "window": int(self.window), "prior": float(self.prior),
                "min_noise": float(self.min_noise), "n_executions": self.n_executions_}
        np.savez(path, meta=np.array(json.dumps(meta)), changes=self.changes_)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> SkillVotes:
        """Read what :meth:`save` wrote."""
        with np.load(path, allow_pickle=False) as f:
            meta = json.loads(str(f["meta"]))
            if meta.get("format") != _FORMAT:
                raise ValueError(f"{path} has format {meta.get('format')!r}, not {_FORMAT!r}")
            sv = cls(meta["window"], meta["prior"], meta["min_noise"])
            sv.changes_ = f["changes"].copy()
        sv.n_executions_ = int(meta["n_executions"])
        sv._models = {}
        return sv


def change_noise(
    observed: ObservedEpisode,
    transform: Callable[[ObservedEpisode], SubjectiveEpisode],
    error_fns: Sequence[Callable[[np.ndarray], np.ndarray]],
    *,
    window: int = VOTE_WINDOW,
    n_draws: int = 8,
    rng: int | np.random.Generator | None = None,
    span: int | None = None,
    posterior: bool = False,
) -> np.ndarray:
    r"""Per-step noise standard deviation of every skill's observed window change.

    The imitator knows its own sensors' noise (``observed.config``). It adds that noise once
    more to what it saw, ``n_draws`` times, repeats the perspective transform and the window
    changes, and takes the root-mean-square difference from the changes of what it saw,
    averaged over ``window`` steps (the noise varies slowly: it depends on the distance to
    the ball and the platform). This is a parametric bootstrap of the observation noise.

    Parameters
    ----------
    observed : ObservedEpisode
        What the imitator saw (its ``config`` holds the noise).
    transform : callable
        ``transform(observed) -> SubjectiveEpisode`` (the same one recognition uses).
    error_fns : sequence of callable
        Vectorised error functions over (T, 6) observations, one per skill.
    window : odd int
        Window of the changes (:func:`window_changes`).
    n_draws : int >= 2
        Bootstrap draws.
    rng : int, Generator or None
        Source of the bootstrap noise.
    span : int, optional
        Given, the noise of the changes over ``span`` steps (:func:`span_changes`) instead of
        the window medians, and not averaged over steps.
    posterior : bool
        Draw the track from its posterior instead of adding the noise once more:
        ``transform(observed, rng=...)`` must return the transform of one joint posterior
        draw of the track (``perspective_transform(..., smoother="rts", rng=...)``). The
        spread then also holds the uncertainty of bridged gaps, which grows towards a
        gap's middle, so a stretch seen badly gets broad (uninformative) votes.

    Returns
    -------
    ndarray of shape (T - 1, B)
    """
    window = _check_window(window)
    if isinstance(n_draws, bool) or not isinstance(n_draws, int) or n_draws < 2:
        raise ValueError(f"n_draws must be an int >= 2; got {n_draws!r}")
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    cfg = observed.config
    vis = np.asarray(observed.visible, dtype=bool)

    def changes(ep: ObservedEpisode, draw: np.random.Generator | None = None) -> np.ndarray:
        sub = transform(ep) if draw is None else transform(ep, rng=draw)
        if span is not None:
            return span_changes(np.stack([f(sub.obs) for f in error_fns], axis=1), span)
        return np.stack([window_changes(f(sub.obs), window) for f in error_fns], axis=1)

    base = changes(observed)
    sq = np.zeros_like(base)
    for _ in range(n_draws):
        if posterior:
            sq += (changes(observed, gen) - base) ** 2
            continue
        pose = observed.pose + gen.normal(
            0.0, [cfg.pose_noise_xy, cfg.pose_noise_xy, cfg.pose_noise_yaw], observed.pose.shape
        )
        balls = observed.balls + gen.normal(0.0, cfg.ball_noise, observed.balls.shape)
        again = ObservedEpisode(
            times=observed.times, visible=vis,
            pose=np.where(vis[:, None], pose, 0.0),
            balls=np.where(vis[:, None, None], balls, 0.0),
            wellbeing=observed.wellbeing, target=observed.target, observer=observed.observer,
            config=cfg,
        )
        sq += (changes(again) - base) ** 2
    var = sq / n_draws
    h = window // 2 if span is None else 0
    if h and var.shape[0] > 1:
        c = np.vstack([np.zeros((1, var.shape[1])), np.cumsum(var, axis=0)])
        idx = np.arange(var.shape[0])
        a, b = np.maximum(idx - h, 0), np.minimum(idx + h + 1, var.shape[0])
        var = (c[b] - c[a]) / (b - a)[:, None]
    return np.sqrt(var)


# --------------------------------------------------------------------------- novelty


def span_changes(errors: Any, span: int) -> np.ndarray:
    """Change of each error over the ``span`` steps centred on every step.

    For step t (from :math:`o_t` to :math:`o_{t+1}`) the change is ``e[b] - e[a]`` with
    ``a = t - span // 2`` and ``b = a + span``, both clipped to the sequence.

    Parameters
    ----------
    errors : array-like of shape (T,) or (T, B)
        Error values at every observation.
    span : int >= 1
        Steps over which each change is taken.

    Returns
    -------
    ndarray of shape (T - 1,) or (T - 1, B)

    Examples
    --------
    >>> span_changes([0.0, 1.0, 3.0, 6.0], 1).tolist()
    [1.0, 2.0, 3.0]
    >>> span_changes([0.0, 1.0, 3.0, 6.0], 2).tolist()
    [3.0, 3.0, 5.0]
    """
    e = np.asarray(errors, dtype=np.float64)
    if isinstance(span, bool) or not isinstance(span, int | np.integer) or span < 1:
        raise ValueError(f"span must be an int >= 1; got {span!r}")
    if e.ndim not in (1, 2) or e.shape[0] < 2:
        raise ValueError(f"errors must have shape (T >= 2,) or (T >= 2, B); got {e.shape}")
    t = np.arange(e.shape[0] - 1)
    a = np.clip(t - span // 2, 0, e.shape[0] - 1)
    b = np.clip(a + span, 0, e.shape[0] - 1)
    return e[b] - e[a]


def change_range(errors: Any, lengths: Any = None, span: int = 1) -> np.ndarray:
    """Smallest and largest change of every error over ``span`` steps of the imitator's own life.

    Parameters
    ----------
    errors : array-like of shape (N, B)
        Every error function's value at every observation of each of its own executions,
        concatenated (whichever skill acted; NaN entries are ignored).
    lengths : array-like of int, optional
        Observations per execution (HMM style); None: one execution.
    span : int >= 1
        Steps over which the change is taken (only whole spans inside an execution).

    Returns
    -------
    ndarray of shape (B, 2)
        ``[min, max]`` of ``e[t + span] - e[t]`` per error function.

    Examples
    --------
    >>> change_range([[1.0, 2.0], [0.9, 2.0], [0.7, 1.5]]).round(2).tolist()
    [[-0.2, -0.1], [-0.5, 0.0]]
    >>> change_range([[1.0, 2.0], [0.9, 2.0], [0.7, 1.5]], span=2).round(2).tolist()
    [[-0.3, -0.3], [-0.5, -0.5]]
    """
    e = np.asarray(errors, dtype=np.float64)
    if e.ndim != 2:
        raise ValueError(f"errors must have shape (N, B); got {e.shape}")
    n = np.asarray([e.shape[0]] if lengths is None else lengths, dtype=np.int64)
    if n.sum() != e.shape[0] or (n < 1).any():
        raise ValueError(f"lengths must be positive and sum to len(errors) = {e.shape[0]}")
    if isinstance(span, bool) or not isinstance(span, int | np.integer) or span < 1:
        raise ValueError(f"span must be an int >= 1; got {span!r}")
    parts = [e[a + span:b] - e[a:b - span]
             for a, b in zip(np.r_[0, np.cumsum(n)[:-1]], np.cumsum(n), strict=True)
             if b - a > span]
    if not parts:
        raise ValueError(f"no execution is longer than span = {span} steps")
    d = np.concatenate(parts)
    ok = np.isfinite(d)
    if not ok.any(axis=0).all():
        raise ValueError("every error function needs at least one finite own change")
    lo = np.where(ok, d, np.inf).min(axis=0)
    hi = np.where(ok, d, -np.inf).max(axis=0)
    return np.column_stack([lo, hi])


def novel_steps(
    errors: Any,
    valid: Any,
    own_range: Any,
    noise: Any,
    tolerance: float = NOVELTY_TOLERANCE,
    span: int = 1,
    both_ways: bool = False,
) -> np.ndarray:
    r"""Steps whose error progress none of the imitator's own executions ever made (see Novelty).

    Step t is novel when, for some error b, its change over the ``span`` steps centred on it
    (:func:`span_changes`) lies below ``own_range[b, 0] - tolerance * noise[t, b]`` (more
    progress than the imitator ever made: the demonstrator got somewhere its skills do not
    get), and both ends of the span are valid frames (an invalid frame carries no
    information). An error that rises faster than ever in the imitator's life (a ball lost
    from view, seen from another robot's side) is a failure, not a skill, and counts only
    with ``both_ways``: then also a change above ``own_range[b, 1] + tolerance * noise[t, b]``
    is novel.

    Parameters
    ----------
    errors : array-like of shape (T, B)
        The error functions on the observed episode.
    valid : array-like of shape (T,) of bool
        Which frames were seen.
    own_range : array-like of shape (B, 2)
        :func:`change_range` of the imitator's own executions over the same ``span``.
    noise : float or array-like of shape (T - 1, B)
        Noise standard deviation of each span change (:func:`change_noise` with ``span``).
    tolerance : float >= 0
        Noise standard deviations by which a change must leave the own range.
    span : int >= 1
        Steps of each change (the ``span`` of ``own_range`` and ``noise``).
    both_ways : bool
        Also count changes above the own range.

    Returns
    -------
    ndarray of shape (T - 1,) of bool

    Examples
    --------
    An error that falls by 0.1 per own step at most, then drops by 1 at once:

    >>> e = np.array([[3.0], [2.95], [2.9], [1.9], [1.85]])
    >>> novel_steps(e, np.ones(5, bool), [[-0.1, 0.1]], 0.01).tolist()
    [False, False, True, False]
    """
    e = np.asarray(errors, dtype=np.float64)
    if e.ndim != 2 or e.shape[0] < 2:
        raise ValueError(f"errors must have shape (T >= 2, B); got {e.shape}")
    T, B = e.shape
    ok = np.asarray(valid, dtype=bool).reshape(-1)
    if ok.shape != (T,):
        raise ValueError(f"valid must have shape (T,) = ({T},); got {ok.shape}")
    lim = np.asarray(own_range, dtype=np.float64)
    if lim.shape != (B, 2) or not np.all(lim[:, 0] <= lim[:, 1]):
        raise ValueError(f"own_range must be (B, 2) = ({B}, 2) [min, max] rows; got {lim}")
    sd = np.broadcast_to(np.asarray(noise, dtype=np.float64), (T - 1, B))
    if not (np.all(np.isfinite(sd)) and np.all(sd >= 0)):
        raise ValueError("noise must be finite and >= 0")
    if not (math.isfinite(tolerance) and tolerance >= 0):
        raise ValueError(f"tolerance must be a finite number >= 0; got {tolerance!r}")
    d = span_changes(e, span)
    t = np.arange(T - 1)
    a = np.clip(t - span // 2, 0, T - 1)
    b = np.clip(a + span, 0, T - 1)
    out = d < lim[:, 0] - tolerance * sd
    if both_ways:
        out |= d > lim[:, 1] + tolerance * sd
    return out.any(axis=1) & ok[a] & ok[b]


# --------------------------------------------------------------------------- emissions


def marginal_log_emission(
    abstraction: NearestNeighbourAbstraction, values: np.ndarray, observed: Sequence[bool]
) -> np.ndarray:
    r"""``log P(o | s)`` over the observed dimensions only (exact marginal).

    The abstraction's emission is an equal-weight mixture of isotropic Gaussians (standard
    deviation ``h`` in normalised units) at each region's prototypes; integrating out the
    unobserved dimensions leaves the same mixture over the observed ones:

    .. math:: P(o_V | s) = \frac{1}{|K_s|} \sum_{k \in K_s} N(z_V; \mu_{k,V}, h^2 I) /
              \prod_{i \in V} \mathrm{scale}_i .

    Parameters
    ----------
    abstraction : NearestNeighbourAbstraction
        The imitator's regions.
    values : ndarray of shape (T, d)
        Region vectors; the entries of unobserved dimensions are ignored (may be NaN).
    observed : sequence of bool, length d
        Which dimensions are observed (at least one).

    Returns
    -------
    ndarray of shape (T, n_regions)
    """
    mask = np.asarray(observed, dtype=bool)
    if mask.shape != (abstraction.dim,) or not mask.any():
        raise ValueError(
            f"observed must flag {abstraction.dim} dimensions with at least one True; got "
            f"{mask.tolist()}"
        )
    x = np.asarray(values, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != abstraction.dim:
        raise ValueError(f"values must have shape (T, {abstraction.dim}); got {x.shape}")
    if not np.all(np.isfinite(x[:, mask])):
        raise ValueError("values must be finite in the observed dimensions (no NaN)")
    if abstraction.n_prototypes_ == 0:
        raise ValueError("the abstraction has no prototypes (the imitator has no regions yet)")
    z = abstraction.normalise(np.where(mask, x, 0.0))[:, mask]
    mu = abstraction.normalise(abstraction.prototypes_)[:, mask]
    lab = abstraction.labels_
    h = abstraction.effective_bandwidth
    scale = np.asarray(abstraction.scale, dtype=np.float64)[mask]
    const = -0.5 * mask.sum() * np.log(2.0 * np.pi * h * h) - np.log(scale).sum()
    L = -0.5 / (h * h) * ((z[:, None, :] - mu[None, :, :]) ** 2).sum(axis=2)  # (T, K)
    out = np.empty((x.shape[0], abstraction.n_regions_))
    for r in range(abstraction.n_regions_):
        cols = L[:, lab == r]
        out[:, r] = logsumexp(cols, axis=1) - np.log(cols.shape[1]) + const
    return out


# --------------------------------------------------------------------------- SMDP parts


def applicability(visits: np.ndarray, floor: float = APPLICABILITY_FLOOR) -> np.ndarray:
    r"""``a(s, b) = (n_sb + floor) / (n_sb + 1)`` from visit counts (see the module docstring).

    Examples
    --------
    >>> applicability(np.array([[0.0, 1.0], [9.0, 3.0]])).round(3).tolist()
    [[0.05, 0.525], [0.905, 0.762]]
    """
    n = np.asarray(visits, dtype=np.float64)
    if not 0.0 <= floor <= 1.0:
        raise ValueError(f"floor must lie in [0, 1]; got {floor}")
    if not np.all(np.isfinite(n)) or (n < 0).any():
        raise ValueError("visits must be finite counts >= 0")
    return (n + floor) / (n + 1.0)


def smoothed_durations(visits: np.ndarray, durations: np.ndarray, pseudocount: float = 1.0
                       ) -> np.ndarray:
    r"""Mean durations shrunk towards each skill's overall mean, in steps, at least 1.

    :math:`\tilde d(s, b) = (n_{sb} d(s, b) + k \bar d_b) / (n_{sb} + k)` with
    :math:`\bar d_b` the visit-weighted mean of skill b over all regions and k the
    pseudo-count: a duration seen once or twice is a poor estimate of how long the skill
    stays in a region (one run that ended at once would forbid it to stay at all).

    Examples
    --------
    >>> smoothed_durations(np.array([[9.0], [1.0], [0.0]]), np.array([[10.0], [1.0], [0.0]]))
    array([[9.91],
           [5.05],
           [9.1 ]])
    """
    n = np.asarray(visits, dtype=np.float64)
    d = np.asarray(durations, dtype=np.float64)
    tot = n.sum(axis=0)
    overall = np.divide((d * n).sum(axis=0), tot, out=np.ones(n.shape[1]), where=tot > 0)
    out = (n * d + pseudocount * overall[None, :]) / (n + pseudocount)
    return np.maximum(np.where(n + pseudocount > 0, out, overall[None, :]), 1.0)


def smoothed_transitions(transition: Any, visits: np.ndarray, pseudocount: float = 0.5
                         ) -> sp.csr_array:
    r"""Add-k smoothed :math:`T(s', b, \cdot)` over the regions, for regions b was tried in.

    :math:`\tilde T(s', b, s) = (n_{s'b} T(s', b, s) + k) / (n_{s'b} + k S)`: the SMDP's
    counts are a finite sample, and a transition never seen is not impossible (a run that
    ends in the region it started in, say). Rows of untried pairs stay 0.

    Examples
    --------
    >>> smoothed_transitions(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([3.0, 0.0])
    ...                      ).toarray().round(3).tolist()
    [[0.125, 0.875], [0.0, 0.0]]
    """
    T = np.asarray(sp.csr_array(transition).toarray(), dtype=np.float64)
    n = np.asarray(visits, dtype=np.float64).reshape(-1, 1)
    S = T.shape[0]
    tried = n > 0
    out = np.where(tried, (n * T + pseudocount) / (n + pseudocount * S), 0.0)
    return sp.csr_array(out)


def greedy_policy(layer: StrategyLayer, motivations: Sequence[float]) -> np.ndarray:
    """The imitator's greedy skill per region for the given drive motivations, shape (S,).

    Regions where nothing was tried get the skill most used overall (the baseline needs a
    skill everywhere).
    """
    layer.replan()
    visits = layer.model.visits_
    fallback = int(np.argmax(visits.sum(axis=0)))
    out = np.empty(visits.shape[0], dtype=np.int64)
    for s in range(visits.shape[0]):
        b = layer.strategies.choose(s, motivations)
        out[s] = fallback if b < 0 else b
    return out


@dataclass
class ImitatorKnowledge:
    """What the imitator brings to recognition: its regions, SMDP, skills and votes.

    Attributes
    ----------
    layer : StrategyLayer
        Its strategy layer (abstraction over ``fields``, SMDP over ``skill_names``).
    fields : tuple of str
        The region vector's fields (see :mod:`sporadic.strategy.agent`).
    skill_names : tuple of str
        Its skills, in SMDP action order.
    error_fns : tuple of callable
        Each skill's vectorised error function over (T, 6) observations.
    votes : tuple of SkillVotes
        Each skill's votes, fitted on its own executions.
    control_dt : float
        Seconds per observation step.
    duration_pseudocount, transition_pseudocount : float
        Smoothing of the SMDP's durations and transitions (:func:`smoothed_durations`,
        :func:`smoothed_transitions`).
    change_range : ndarray of shape (B, 2) or None
        :func:`change_range` of its own executions (for :func:`novel_steps`); None if unknown.
    """

    layer: StrategyLayer
    fields: tuple[str, ...]
    skill_names: tuple[str, ...]
    error_fns: tuple[Callable[[np.ndarray], np.ndarray], ...]
    votes: tuple[SkillVotes, ...]
    control_dt: float = 0.1
    duration_pseudocount: float = 1.0
    transition_pseudocount: float = 0.5
    change_range: np.ndarray | None = None

    def check(self) -> None:
        """Raise a clear error if the parts do not describe the same states and skills."""
        B = len(self.skill_names)
        if len(self.error_fns) != B or len(self.votes) != B:
            raise ValueError(
                f"the imitator has {B} skills {list(self.skill_names)} but "
                f"{len(self.error_fns)} error functions and {len(self.votes)} vote models"
            )
        ab, model = self.layer.abstraction, self.layer.model
        if ab.dim != len(self.fields):
            raise ValueError(
                f"the abstraction has {ab.dim} dimensions but fields names {len(self.fields)} "
                f"{list(self.fields)}"
            )
        if self.layer.strategies_stale():
            self.layer.replan()
        if model.n_states_ != ab.n_regions_:
            raise ValueError(
                f"mismatched state spaces: the SMDP has {model.n_states_} states but the "
                f"abstraction {ab.n_regions_} regions; replan the strategy layer"
            )
        if model.n_actions_ != B:
            raise ValueError(
                f"mismatched skills: the SMDP has {model.n_actions_} actions but the imitator "
                f"{B} skills {list(self.skill_names)}"
            )
        if self.change_range is not None and np.shape(self.change_range) != (B, 2):
            raise ValueError(
                f"change_range must have shape ({B}, 2) (one [min, max] row per skill's error); "
                f"got {np.shape(self.change_range)}"
            )


def _region_values(sub: SubjectiveEpisode, fields: Sequence[str]) -> tuple[np.ndarray, list]:
    cols, seen = [], []
    for f in fields:
        try:
            cols.append(sub.field(f))
            seen.append(True)
        except ValueError:
            cols.append(np.full(len(sub), np.nan))
            seen.append(False)
    return np.column_stack(cols), seen


def build_recognition_model(
    knowledge: ImitatorKnowledge,
    subjective: SubjectiveEpisode,
    *,
    noise: np.ndarray | float = 0.0,
    theta: float = 0.5,
    novelty_noise: np.ndarray | float | None = None,
    novelty_tolerance: float = NOVELTY_TOLERANCE,
    novelty_span: int = 1,
) -> RecognitionModel:
    """The RECOGNIZE input for one observed episode (see the module docstring).

    Parameters
    ----------
    knowledge : ImitatorKnowledge
        What the imitator knows (checked for consistency first).
    subjective : SubjectiveEpisode
        The demonstrator's episode after the perspective transform.
    noise : float or ndarray of shape (T - 1, B)
        Noise standard deviation of each observed window change (:func:`change_noise`).
    theta : float in [0, 1]
        Missing-link threshold; also the neutral vote of steps touching invalid frames.
    novelty_noise : float or ndarray of shape (T - 1, B), optional
        Noise standard deviation of each error's change over ``novelty_span`` steps
        (:func:`change_noise` with ``span``). Given, the model's ``novelty``
        (:func:`novel_steps` against ``knowledge.change_range``) is the evidence a missing
        link needs; None: no evidence is required.
    novelty_tolerance : float
        ``tolerance`` of :func:`novel_steps`.
    novelty_span : int
        ``span`` of :func:`novel_steps` (the same as ``knowledge.change_range``'s).

    Returns
    -------
    RecognitionModel
    """
    if not isinstance(knowledge, ImitatorKnowledge):
        raise TypeError(f"knowledge must be an ImitatorKnowledge; got {type(knowledge).__name__}")
    if not isinstance(subjective, SubjectiveEpisode):
        raise TypeError(
            f"subjective must be a SubjectiveEpisode (perspective_transform); got "
            f"{type(subjective).__name__}"
        )
    knowledge.check()
    T = len(subjective)
    if T < 2:
        raise ValueError(f"the episode has {T} observation(s); RECOGNIZE needs at least 2")
    if not np.all(np.isfinite(subjective.obs)):
        raise ValueError("subjective.obs contains NaN or inf; observations must be finite")
    B = len(knowledge.skill_names)
    sd = np.broadcast_to(np.asarray(noise, dtype=np.float64), (T - 1, B))
    theta = float(theta)
    if not 0.0 <= theta <= 1.0:
        raise ValueError(f"theta must lie in [0, 1]; got {theta}")

    layer = knowledge.layer
    ab, model = layer.abstraction, layer.model
    values, seen = _region_values(subjective, knowledge.fields)
    log_e = marginal_log_emission(ab, values, seen)
    log_e[~subjective.valid] = 0.0

    votes = np.empty((T - 1, B))
    errors = np.empty((T, B))
    for b, (fn, sv) in enumerate(zip(knowledge.error_fns, knowledge.votes, strict=True)):
        e = np.asarray(fn(subjective.obs), dtype=np.float64)
        if e.shape != (T,):
            raise ValueError(
                f"error function of {knowledge.skill_names[b]!r} returned shape {e.shape} for "
                f"{T} observations"
            )
        errors[:, b] = e
        votes[:, b] = sv.vote(window_changes(e, sv.window), sd[:, b])
    votes[~subjective.step_valid] = theta
    novelty = None
    if novelty_noise is not None:
        if knowledge.change_range is None:
            raise ValueError(
                "novelty_noise was given but knowledge.change_range is None; record the "
                "imitator's own error changes (change_range(error_before, error_after)) or "
                "pass novelty_noise=None"
            )
        novelty = novel_steps(errors, subjective.valid, knowledge.change_range, novelty_noise,
                              novelty_tolerance, novelty_span)

    visits = model.visits_
    S = ab.n_regions_
    dur = smoothed_durations(visits, model.mean_duration_ / knowledge.control_dt,
                             knowledge.duration_pseudocount)
    trans = [smoothed_transitions(model.transition(b), visits[:, b],
                                  knowledge.transition_pseudocount) for b in range(B)]
    counts = np.bincount(model.regions_from_, minlength=S) + np.bincount(
        model.regions_to_, minlength=S
    )
    prior = np.log(counts + 1.0)
    prior -= logsumexp(prior)
    return RecognitionModel(
        log_emission=log_e,
        step_votes=votes,
        applicability=applicability(visits) ** (1.0 / dur),
        transitions=trans,
        mean_duration=dur,
        log_prior=prior,
        skill_names=list(knowledge.skill_names),
        theta=theta,
        wellbeing=subjective.wellbeing,
        wellbeing_noise=subjective.wellbeing_noise,
        wellbeing_seen=subjective.observed,
        novelty=novelty,
    )
