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

Votes -- :class:`SkillVotes`, :func:`change_noise` (:mod:`sporadic.imitation.step_votes`)
    A skill's vote for step t is the posterior probability that the step was made by the
    skill rather than by a demonstrator that stood still, from the median change of its
    error over a window of steps, calibrated on the imitator's own executions of the skill,
    with the observation noise propagated through the perspective transform. Steps that
    touch an invalid frame get the vote ``theta`` from every skill: they neither prefer a
    skill nor declare a missing link.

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

Novelty -- :func:`change_range`, :func:`novel_steps` (:mod:`sporadic.imitation.novelty`)
    A run of low votes is a missing link only if it holds a step whose error progress none
    of the imitator's own executions ever made (in the paper's experiment, the lift), or
    over which a perception field rose as it never did in the imitator's own life
    (:func:`~sporadic.imitation.novelty.novel_rises`; the ball's height: the imitator
    never lifts).

Transitions, durations, prior
    ``transitions`` are the SMDP's :math:`T(s', b, s)`; ``mean_duration`` is the SMDP's mean
    run time (seconds) divided by the control step (observation steps), where a skill was
    never tried in a region its visit-weighted mean over all regions, and at least 1;
    ``log_prior`` is the frequency of each region among the start and end regions of the
    imitator's experiences, with one pseudo-count each.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
from scipy.special import logsumexp

from sporadic._checks import check_type
from sporadic.imitation.model import RecognitionModel
from sporadic.imitation.novelty import NOVELTY_TOLERANCE as NOVELTY_TOLERANCE
from sporadic.imitation.novelty import change_range as change_range
from sporadic.imitation.novelty import change_ranges as change_ranges
from sporadic.imitation.novelty import novel_rises, novel_steps, rising_steps
from sporadic.imitation.perspective import SubjectiveEpisode
from sporadic.imitation.step_votes import VOTE_WINDOW as VOTE_WINDOW
from sporadic.imitation.step_votes import SkillVotes, window_changes
from sporadic.imitation.step_votes import change_noise as change_noise
from sporadic.imitation.step_votes import span_changes as span_changes
from sporadic.imitation.step_votes import value_noise as value_noise
from sporadic.strategy import NearestNeighbourAbstraction, StrategyLayer

# the votes (step_votes.py) and the novelty (novelty.py) are imported from here as well
__all__ = [
    "APPLICABILITY_FLOOR",
    "ImitatorKnowledge",
    "SkillVotes",
    "applicability",
    "build_recognition_model",
    "greedy_policy",
    "marginal_log_emission",
    "novel_rises",
    "novel_steps",
    "rising_steps",
    "smoothed_durations",
    "smoothed_transitions",
    "window_changes",
]

APPLICABILITY_FLOOR: float = 0.05
"""Applicability :math:`\\epsilon` of a skill in a region where it was never used."""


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
    change_by_span : ndarray of shape (S, B, 2) or None
        :func:`change_ranges` of its own executions (the own range per span length, for
        evidence across unseen stretches); None: the span range scaled linearly.
    novelty_fields : tuple of str
        Perception fields (:meth:`SubjectiveEpisode.field` names) whose rise beyond the
        imitator's own is also evidence of a missing link (:func:`novel_rises`); empty:
        none.
    field_by_span : ndarray of shape (S, F, 2) or None
        :func:`change_ranges` of those fields over its own life (F = len(novelty_fields)).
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
    change_by_span: np.ndarray | None = None
    novelty_fields: tuple[str, ...] = ()
    field_by_span: np.ndarray | None = None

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
        cs = self.change_by_span
        if cs is not None and (np.ndim(cs) != 3 or np.shape(cs)[1:] != (B, 2)):
            raise ValueError(
                f"change_by_span must have shape (S, {B}, 2) (per span length, one [min, max] "
                f"row per skill's error); got {np.shape(cs)}"
            )
        F = len(self.novelty_fields)
        fs = self.field_by_span
        if F and (fs is None or np.ndim(fs) != 3 or np.shape(fs)[1:] != (F, 2)):
            raise ValueError(
                f"field_by_span must have shape (S, {F}, 2) (per span length, one [min, max] "
                f"row per field of novelty_fields {list(self.novelty_fields)}); got "
                f"{None if fs is None else np.shape(fs)}"
            )
        if not F and fs is not None:
            raise ValueError("field_by_span was given but novelty_fields is empty")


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
    novelty_across: bool = True,
    field_noise: np.ndarray | float | None = None,
    field_votes: bool = False,
    field_margin: float = 0.0,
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
    novelty_across : bool
        ``across`` of :func:`novel_steps`: evidence also from changes across a stretch the
        demonstrator was not seen in.
    field_noise : float or ndarray of shape (T, F), optional
        Noise standard deviation of each of ``knowledge.novelty_fields`` at each frame
        (:func:`~sporadic.imitation.step_votes.value_noise`, the fields as functions).
        Given (with ``novelty_noise``), a step is also evidence when a field rose over it,
        between seen frames, beyond ``knowledge.field_by_span`` (:func:`novel_rises`, over
        ``novelty_span`` steps and, with ``novelty_across``, across stretches not seen);
        None: errors only.
    field_votes : bool
        With ``field_noise``: every skill's vote is 0 at the steps inside a seen rise of a
        field beyond the own (:func:`~sporadic.imitation.novelty.rising_steps`). A vote
        weighs "my skill made the step" against "the demonstrator stood still"; neither
        raises the ball as none of the imitator's own runs ever did, so no own skill
        explains the step (the votes of a skill whose error the rise does not touch, such
        as approach goal's while the demonstrator stands and lifts, are otherwise near 1/2).
    field_margin : float >= 0
        ``margin`` of :func:`novel_rises` (the evidence): a rise the perception does not
        resolve, added to the own largest (the paper's experiment passes the perspective
        transform's ``floor_tolerance``). The votes of ``field_votes`` use none: a noise
        spike cannot put a step inside a rise (both sides' spans must hold it), and the
        first and last step of a real lift are no own skill's either.

    Returns
    -------
    RecognitionModel
        Its ``unknown`` marks the steps touching an invalid frame (neutral votes).
    """
    check_type(knowledge, ImitatorKnowledge, "knowledge")
    check_type(subjective, SubjectiveEpisode, "subjective", " (perspective_transform)")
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
                              novelty_tolerance, novelty_span, across=novelty_across,
                              by_span=knowledge.change_by_span)
        if field_noise is not None:
            if not knowledge.novelty_fields:
                raise ValueError(
                    "field_noise was given but knowledge.novelty_fields is empty; record the "
                    "imitator's own field changes (field_by_span) or pass field_noise=None")
            fields = np.column_stack([subjective.field(f) for f in knowledge.novelty_fields])
            novelty |= novel_rises(fields, subjective.observed, knowledge.field_by_span,
                                   field_noise, novelty_tolerance, novelty_span,
                                   across=novelty_across, margin=field_margin)
            if field_votes:
                votes[rising_steps(fields, subjective.observed, knowledge.field_by_span,
                                   field_noise, novelty_tolerance, novelty_span)] = 0.0
    elif field_noise is not None:
        raise ValueError("field_noise needs novelty_noise (the evidence of the errors) too")
    if field_votes and field_noise is None:
        raise ValueError("field_votes needs field_noise (and novelty_noise)")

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
        unknown=~subjective.step_valid,
    )
