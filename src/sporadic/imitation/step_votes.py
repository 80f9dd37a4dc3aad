r"""The skill votes of RECOGNIZE, calibrated on the error changes of the imitator's own runs.

A skill's vote :math:`P_b(o_t | o_{t-1})` for step t (Eq. 7's vote before the applicability)
is computed from its error function, calibrated on the error changes of the imitator's own
executions of that skill:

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

:func:`span_changes` is the plain change over ``span`` steps, the statistic of the novelty
evidence (:mod:`sporadic.imitation.novelty`).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from sporadic.imitation.perspective import SubjectiveEpisode
from sporadic.skills.votes import VoteModel
from sporadic.world import ObservedEpisode

__all__ = ["VOTE_WINDOW", "SkillVotes", "change_noise", "span_changes", "value_noise",
           "window_changes"]

VOTE_WINDOW: int = 9
"""Default window (observation steps, odd) of the median error change of a vote."""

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



# --------------------------------------------------------------------------- votes


class SkillVotes:
    r"""Calibrated votes of one skill, from the error traces of its own executions.

    See the module docstring for the derivation.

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

    def changes(sub: SubjectiveEpisode) -> np.ndarray:
        if span is not None:
            return span_changes(np.stack([f(sub.obs) for f in error_fns], axis=1), span)
        return np.stack([window_changes(f(sub.obs), window) for f in error_fns], axis=1)

    base = changes(transform(observed))
    sq = np.zeros_like(base)
    for sub in _redraws(observed, transform, n_draws, rng, posterior):
        sq += (changes(sub) - base) ** 2
    return np.sqrt(_window_mean(sq / n_draws, window // 2 if span is None else 0))


def _window_mean(var: np.ndarray, h: int) -> np.ndarray:
    """Mean of ``var`` (rows) over the centred window of ``2 h + 1`` rows, cut at the ends."""
    if not h or var.shape[0] <= 1:
        return var
    c = np.vstack([np.zeros((1, var.shape[1])), np.cumsum(var, axis=0)])
    idx = np.arange(var.shape[0])
    a, b = np.maximum(idx - h, 0), np.minimum(idx + h + 1, var.shape[0])
    return (c[b] - c[a]) / (b - a)[:, None]


def _redraws(observed: ObservedEpisode, transform, n_draws: int, rng, posterior: bool):
    """The ``n_draws`` bootstrap transforms of :func:`change_noise` and :func:`value_noise`."""
    if isinstance(n_draws, bool) or not isinstance(n_draws, int) or n_draws < 2:
        raise ValueError(f"n_draws must be an int >= 2; got {n_draws!r}")
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    cfg = observed.config
    vis = np.asarray(observed.visible, dtype=bool)
    for _ in range(n_draws):
        if posterior:
            yield transform(observed, rng=gen)
            continue
        pose = observed.pose + gen.normal(
            0.0, [cfg.pose_noise_xy, cfg.pose_noise_xy, cfg.pose_noise_yaw], observed.pose.shape
        )
        balls = observed.balls + gen.normal(0.0, cfg.ball_noise, observed.balls.shape)
        yield transform(ObservedEpisode(
            times=observed.times, visible=vis,
            pose=np.where(vis[:, None], pose, 0.0),
            balls=np.where(vis[:, None, None], balls, 0.0),
            wellbeing=observed.wellbeing, target=observed.target, observer=observed.observer,
            config=cfg,
        ))


def value_noise(
    observed: ObservedEpisode,
    transform: Callable[[ObservedEpisode], SubjectiveEpisode],
    fns: Sequence[Callable[[np.ndarray], np.ndarray]],
    *,
    window: int = 1,
    n_draws: int = 8,
    rng: int | np.random.Generator | None = None,
    posterior: bool = False,
) -> np.ndarray:
    r"""Per-frame noise standard deviation of each function of the subjective observations.

    The bootstrap of :func:`change_noise` (the observer's noise added once more to what was
    seen, or posterior draws of the track with ``posterior``) applied to the values
    ``f(o_t)`` themselves rather than to their changes: the noise of a change between two
    frames far apart, whose smoothing windows do not overlap, is
    :math:`\sqrt{\sigma_a^2 + \sigma_b^2}` (:func:`~sporadic.imitation.novelty.novel_rises`
    holds changes across unseen stretches against it). The variance is averaged over the
    centred ``window`` frames, as :func:`change_noise` does for the votes: the noise varies
    slowly, and a field that the perspective transform clips (the ball's height, snapped
    to the floor within ``floor_tolerance``) has a bootstrap spread near 0 at a frame where
    what was seen happened to be clipped, though its neighbours show it is not.

    Parameters
    ----------
    observed, transform, n_draws, rng, posterior
        As in :func:`change_noise`.
    fns : sequence of callable
        Vectorised functions over (T, 6) subjective observations.
    window : odd int
        Frames the variance is averaged over (1: none).

    Returns
    -------
    ndarray of shape (T, len(fns))
    """
    window = _check_window(window)

    def values(sub: SubjectiveEpisode) -> np.ndarray:
        return np.stack([np.asarray(f(sub.obs), dtype=np.float64) for f in fns], axis=1)

    base = values(transform(observed))
    sq = np.zeros_like(base)
    for sub in _redraws(observed, transform, n_draws, rng, posterior):
        sq += (values(sub) - base) ** 2
    return np.sqrt(_window_mean(sq / n_draws, window // 2))
