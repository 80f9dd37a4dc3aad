r"""RECOGNIZE (Alg. 1): explain an observed episode with the imitator's own regions and skills.

The imitator sees the demonstrator's episode as subjective observations :math:`o_1 .. o_T`
and asks which of *its own* regions :math:`s_t` (strategy layer) and skills :math:`b_t`
(skill layer) explain it. What it understands becomes :math:`\Gamma`, a list of
:math:`\langle s', b, s\rangle` transitions with their time spans; what none of its skills
can explain becomes :math:`\Psi`, the *missing links* where exploration should go.

Input contract (:class:`RecognitionModel`, validated in :mod:`sporadic.imitation.model`);
everything is an array, no layer is imported:

============== ============ =================================================================
field          shape        meaning
============== ============ =================================================================
log_emission   (T, S)       :math:`\log P(o_t | s)` from the nearest-neighbour abstraction
step_votes     (T-1, B)     :math:`P_b(o_{t+1} | o_t)` in [0, 1]: skill b's vote for step t->t+1
applicability  (S, B)       in [0, 1]: how well skill b is known in region s (SMDP visits)
transitions    B x (S, S)   sparse :math:`T(s', b, s)`; rows sum to 1, or to 0 if b untried in s'
mean_duration  (S, B)       mean number of *observation* steps skill b stays in region s (>= 1)
log_prior      (S,)         :math:`\log P(s)`
skill_names    B            names of the imitator's skills
theta          scalar       missing-link threshold :math:`\theta` in [0, 1]
wellbeing      (T,) or None the demonstrator's visible well-being :math:`e_t` (optional)
wellbeing_noise scalar      its observation noise standard deviation (for the rise test)
wellbeing_seen (T,) bool    frames where it was seen (None: all)
novelty        (T-1,) bool  evidence of a behaviour none of the skills shows (optional, see
               or None      :func:`explained_segments`)
============== ============ =================================================================

**The full vote factorises.** Eq. 7's region-dependent vote is

.. math:: P_b(o_t | o_{t-1}, s) = \mathrm{step\_votes}[t-1, b] \cdot \mathrm{applicability}[s, b],

the skill's opinion of the observed step times how much the skill is known in region s
(a skill never used in s gets a low applicability there). This keeps the input O(T B + S B)
instead of O(T S B); the decoders form the product on the fly. The region is the one the
step *starts* from (:math:`s_{t-1}`), as in Eq. 6 and Alg. 1 line 9: a skill is executed from
a region.

**Two time scales** (the paper's footnote 1). :math:`T(s', b, s)` is the SMDP's transition:
where skill b, started in s', *ends*. At the observation rate a skill takes several steps,
so the observation-scale transition of skill b is

.. math::

    A_b(s', s) = p_\mathrm{stay}(s', b)\,\delta(s', s) + (1 - p_\mathrm{stay}(s', b))\,T(s', b, s),
    \qquad p_\mathrm{stay} = 1 - 1 / \mathrm{mean\_duration},

a geometric duration with the observed mean. Rows of :math:`A_b` sum to 1 where b was
tried from s' and to :math:`p_\mathrm{stay}` where it was not (the leaving mass is lost: the
imitator has no idea where b leads from there).

Decoders (``decoding=``, checked against :data:`DECODER_ALGORITHMS`):

``"viterbi"`` (default)
    The model decoded exactly. The episode is split at the missing links
    (:func:`explained_segments`, :mod:`sporadic.imitation.segments`), and each explained
    segment is decoded by log-space Viterbi with back-pointers over the joint hidden state
    (region, skill) -- see
    :func:`recognize` for the model -- then the path is collapsed into
    :math:`\langle s', b, s\rangle` transitions.
``"online"``
    Alg. 1 as printed: a forward recursion (Eq. 7) with the skill chosen per state by the
    largest vote, a transition recorded when the best predecessor changes, :math:`b_{ml}` by
    Eq. 6, a missing link when no skill's vote reaches :math:`\theta`, and a restart from the
    emission prior after it. Its reading of the ambiguous lines is documented in
    :func:`recognize`.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from sporadic._checks import check_count, check_reach, check_theta, readonly
from sporadic.imitation import _jit
from sporadic.imitation._kernels import VOTE_FLOOR as VOTE_FLOOR
from sporadic.imitation._kernels import (
    _joint_viterbi,
    _Prepared,
    _SegmentPath,
    _single,
)
from sporadic.imitation.model import RecognitionModel as RecognitionModel
from sporadic.imitation.rise import RISE_LEVEL, RISE_STRETCH, RiseTest, rise_test
from sporadic.imitation.segments import MIN_EXPLAINED as MIN_EXPLAINED
from sporadic.imitation.segments import MIN_GAP as MIN_GAP
from sporadic.imitation.segments import SubGap as SubGap
from sporadic.imitation.segments import drop_unsupported, reach_over_unknown, trim_unknown_edges
from sporadic.imitation.segments import explained_segments as explained_segments
from sporadic.imitation.segments import homogeneous_subgaps as homogeneous_subgaps

# the model (model.py) and the segmentation (segments.py) are imported from here as well
__all__ = [
    "DECODER_ALGORITHMS",
    "KERNELS",
    "VOTE_FLOOR",
    "MissingLink",
    "Recognition",
    "Transition",
    "recognize",
    "resolve_kernel",
    "worth_imitating",
]

DECODER_ALGORITHMS: tuple[str, ...] = ("online", "viterbi")
"""The decoders :func:`recognize` offers (``decoding=``)."""

KERNELS: tuple[str, ...] = ("auto", "numba", "numpy")
"""Implementations of the exact decoder's hot loop (``recognize(..., kernel=...)``): one
compiled loop per step (numba, the ``fast`` extra) or numpy calls; both give the same result bit
for bit. ``"auto"`` is numba when it is installed, unless the environment variable
``SPORADIC_KERNEL=numpy`` says otherwise."""


def resolve_kernel(kernel: str = "auto") -> str:
    """The kernel ``recognize(..., kernel=kernel)`` uses: ``"numba"`` or ``"numpy"``.

    >>> resolve_kernel("numpy")
    'numpy'
    """
    if not isinstance(kernel, str) or kernel not in KERNELS:
        raise ValueError(f"kernel must be one of {KERNELS}; got {kernel!r}")
    if kernel == "auto":
        env = os.environ.get("SPORADIC_KERNEL", "auto")
        if env not in KERNELS:
            raise ValueError(f"SPORADIC_KERNEL must be one of {KERNELS}; got {env!r}")
        kernel = env
    if kernel == "auto":
        return "numba" if _jit.AVAILABLE else "numpy"
    if kernel == "numba" and not _jit.AVAILABLE:
        raise ValueError(
            "kernel='numba' needs numba, which is not installed "
            "(pip install 'sporadic[fast]'; or use kernel='numpy')"
        )
    return kernel


# --------------------------------------------------------------------------- records


class Transition(NamedTuple):
    r"""One understood :math:`\langle s', b, s\rangle` triple of :math:`\Gamma` with its span.

    Skill ``skill`` ran from region ``s_from`` for the steps ``t_start .. t_end - 1``
    (observation indices; the step t goes from :math:`o_t` to :math:`o_{t+1}`) and brought
    the observation into region ``s_to`` at :math:`o_{t_{end}}`. ``s_from == s_to`` is a run that
    ended without leaving its region (at a missing link, the end of the episode, or a change
    of skill).
    """

    s_from: int
    """Region the skill started from, :math:`s'`."""
    skill: int
    """Skill index b (into ``Recognition.skill_names``)."""
    s_to: int
    """Region reached, :math:`s`."""
    t_start: int
    """Observation index where the run starts."""
    t_end: int
    """Observation index where the run ends (exclusive for steps, inclusive for observations)."""
    score: float
    r"""Eq. 6: mean full vote of ``skill`` over the run's steps, :math:`P_b(s|s')` in [0, 1]."""


class MissingLink(NamedTuple):
    r"""One missing link of :math:`\Psi`: steps ``t_start .. t_end - 1`` that no skill explains.

    The imitator should fetch :math:`o_a` = ``observations[t_start]`` and :math:`o_b` =
    ``observations[t_end]`` to build an exploration goal; ``region_start`` and
    ``region_end`` are the regions decoded at those two observations.
    """

    t_start: int
    """Observation index :math:`a` where the gap starts (last explained observation)."""
    t_end: int
    """Observation index :math:`b` where the gap ends (first observation explained again)."""
    region_start: int
    """Region at :math:`o_a`."""
    region_end: int
    """Region at :math:`o_b`."""
    cause: str
    """``"votes"``: no skill votes >= theta; ``"transitions"``: the SMDP has no transition."""



def worth_imitating(
    wellbeing: object,
    *,
    seen: object = None,
    noise_std: float = 0.0,
    level: float = RISE_LEVEL,
    stretch: int = RISE_STRETCH,
) -> bool:
    r"""Check Alg. 1's input condition :math:`e_1 < e_T` (the well-being improved).

    Seen with noise, the condition is a one-sided test that the last seen stretch lies
    above the first beyond what the noise explains (:func:`~sporadic.imitation.rise.rise_test`,
    where the arguments are described); with ``noise_std = 0`` and two frames it is
    :math:`e_1 < e_T` as printed.

    Parameters
    ----------
    wellbeing : array_like of shape (T,)
        The demonstrator's visible well-being :math:`e_t` over the episode.
    seen, noise_std, level, stretch
        See :func:`~sporadic.imitation.rise.rise_test`.

    Returns
    -------
    bool
        ``True`` when the well-being rose. An episode that did not improve is still
        recognisable, but not worth imitating; :func:`recognize` reports the answer in
        :attr:`Recognition.worth_imitating` and the reason in :attr:`Recognition.worth_reason`.

    Examples
    --------
    >>> worth_imitating([0.2, 0.1, 0.6])
    True
    >>> worth_imitating([0.5, 0.9, 0.5])
    False
    """
    return rise_test(wellbeing, seen, noise_std, level=level, stretch=stretch).accepted



# --------------------------------------------------------------------------- results


@dataclass(frozen=True, eq=False)
class Recognition:
    r"""Result of :func:`recognize` (and of the baselines in :mod:`.baselines`).

    ``labels`` and ``regions`` give the Fig. 5 timeline; ``transitions`` (:math:`\Gamma`) and
    ``missing_links`` (:math:`\Psi`) are Alg. 1's outputs; together they tile the episode:
    every step is in exactly one transition or one missing link.
    """

    transitions: tuple[Transition, ...]
    r""":math:`\Gamma`, in time order."""
    missing_links: tuple[MissingLink, ...]
    r""":math:`\Psi`, in time order."""
    labels: np.ndarray
    """(T,) int: skill of the step t -> t+1, -1 inside a missing link; the last entry repeats
    the last step's label so the array aligns with the observations."""
    regions: np.ndarray
    """(T,) int: decoded region of every observation; inside a missing link (not decoded) the
    most probable region of the observation alone, argmax of log_prior + log_emission."""
    segments: tuple[tuple[int, int], ...]
    """Explained segments as (first, last) observation indices, inclusive, in time order."""
    log_likelihood: float | None
    """Sum over the explained segments of the decoded path's log-score (``"viterbi"``; the
    model's joint log-probability with votes as emissions); None where undefined."""
    decoding: str
    """Which decoder produced this."""
    theta: float
    """The missing-link threshold used."""
    skill_names: tuple[str, ...]
    """Names for the labels."""
    worth_imitating: bool | None
    """Alg. 1's input condition e_1 < e_T (tested against the noise,
    :func:`~sporadic.imitation.rise.rise_test`), or None if the model had no well-being."""
    rise: RiseTest | None = None
    """The rise test behind :attr:`worth_imitating` (its ``reason`` says why), or None."""

    @property
    def worth_reason(self) -> str | None:
        """Why the episode is, or is not, worth imitating (None without a well-being)."""
        return None if self.rise is None else self.rise.reason

    def label_names(self) -> list[str]:
        """Per-observation skill names, ``"missing link"`` for -1."""
        return [self.skill_names[i] if i >= 0 else "missing link" for i in self.labels]



# --------------------------------------------------------------------------- decoders


def _decode_segment(
    prep: _Prepared, u: int, v: int, ends: bool = False
) -> tuple[list[_SegmentPath], list[tuple[int, int, str]]]:
    """Decode u..v, splitting at steps no SMDP transition can make; ``ends``: the run ends at v."""
    paths: list[_SegmentPath] = []
    dead_ends: list[tuple[int, int, str]] = []
    start = u
    while True:
        if start == v:
            paths.append(_single(prep, start))
            return paths, dead_ends
        res = _joint_viterbi(prep, start, v, check_dead=False, ends=ends)
        if isinstance(res, _SegmentPath):
            paths.append(res)
            return paths, dead_ends
        dead = res
        if dead == start:
            paths.append(_single(prep, start))
        else:
            head = _joint_viterbi(prep, start, dead, check_dead=False)
            assert isinstance(head, _SegmentPath)
            paths.append(head)
        dead_ends.append((dead, dead + 1, "transitions"))
        start = dead + 1


def _collapse(prep: _Prepared, path: _SegmentPath) -> list[Transition]:
    """Runs of constant (region, skill) -> <s', b, s> records with Eq. 6 scores."""
    n = path.skills.size
    if n == 0:
        return []
    r, b, u = path.regions, path.skills, path.start
    steps = np.arange(u, u + n)
    votes = prep.model.step_votes[steps, b] * prep.model.applicability[r[:n], b]
    change = np.flatnonzero((r[1:n] != r[: n - 1]) | (b[1:] != b[:-1])) + 1
    starts = np.concatenate(([0], change))
    ends = np.concatenate((change, [n]))
    csum = np.concatenate(([0.0], np.cumsum(votes)))
    out = []
    for a, e in zip(starts, ends, strict=True):
        score = float(np.clip((csum[e] - csum[a]) / (e - a), 0.0, 1.0))
        out.append(Transition(int(r[a]), int(b[a]), int(r[e]), u + int(a), u + int(e), score))
    return out


def _assemble(
    prep: _Prepared,
    transitions: list[Transition],
    gaps: list[tuple[int, int, str]],
    decoding: str,
    theta: float,
    log_likelihood: float | None,
) -> Recognition:
    model = prep.model
    n_obs = model.n_steps
    # observations no transition covers (single-observation segments, gap interiors) keep
    # the region of the observation alone, which is also what a restart from the prior gives
    regions = prep.map_regions.astype(np.int64)
    labels = np.full(n_obs, -1, dtype=np.int64)
    for tr in transitions:
        labels[tr.t_start : tr.t_end] = tr.skill
        regions[tr.t_start : tr.t_end] = tr.s_from
        regions[tr.t_end] = tr.s_to
    labels[-1] = labels[-2]
    gaps = sorted(gaps)
    links = tuple(
        MissingLink(a, b, int(regions[a]), int(regions[b]), cause) for a, b, cause in gaps
    )
    starts = [0] + [b for _, b, _ in gaps]
    ends = [a for a, _, _ in gaps] + [n_obs - 1]
    rise = None if model.wellbeing is None else rise_test(
        model.wellbeing, model.wellbeing_seen, model.wellbeing_noise)
    return Recognition(
        transitions=tuple(sorted(transitions, key=lambda t: t.t_start)),
        missing_links=links,
        labels=readonly(labels),
        regions=readonly(regions),
        segments=tuple(zip(starts, ends, strict=True)),
        log_likelihood=log_likelihood,
        decoding=decoding,
        theta=theta,
        skill_names=tuple(model.skill_names),
        worth_imitating=None if rise is None else rise.accepted,
        rise=rise,
    )


def _decode_viterbi(prep: _Prepared, theta: float, min_gap: int, min_explained: int,
                    evidence_reach: int = 0, run_ends: bool = True, over_unknown: bool = True
                    ) -> Recognition:
    segments, vote_gaps = explained_segments(
        prep.model.step_votes, theta, min_gap=min_gap, min_explained=min_explained,
        evidence=prep.model.novelty, reach=evidence_reach,
        unknown=prep.model.unknown if over_unknown else None,
    )
    paths: list[_SegmentPath] = []
    gaps: list[tuple[int, int, str]] = [(a, b, "votes") for a, b in vote_gaps]
    link_starts = {a for a, _ in vote_gaps} if run_ends else set()
    for u, v in segments:
        seg_paths, dead_ends = _decode_segment(prep, u, v, ends=v in link_starts)
        paths.extend(seg_paths)
        gaps.extend(dead_ends)
    transitions = [tr for p in paths for tr in _collapse(prep, p)]
    log_likelihood = float(sum(p.score for p in paths))
    return _assemble(prep, transitions, gaps, "viterbi", theta, log_likelihood)


def _decode_online(prep: _Prepared, theta: float, evidence_reach: int | None = None,
                   over_unknown: bool = True) -> Recognition:
    model = prep.model
    n_obs, n_regions, n_skills = model.n_steps, prep.S, prep.B
    op = prep.op
    low = model.step_votes.max(axis=1) < theta
    if evidence_reach is not None and model.novelty is not None:
        # the evidence condition on the missing links (as the viterbi decoder's): a run of
        # low votes with no evidence step within reach is the current skill going on
        ev = np.asarray(model.novelty, dtype=bool)
        unknown = model.unknown if over_unknown else None
        if unknown is not None:
            low = reach_over_unknown(low, unknown, ev)
        drop_unsupported(low, ev, evidence_reach)
        if unknown is not None:
            trim_unknown_edges(low, unknown, ev, evidence_reach)
    rows = np.arange(n_regions)
    transitions: list[Transition] = []
    gaps: list[tuple[int, int, str]] = []
    pos = np.empty(n_regions, dtype=np.intp)
    m = np.empty(n_regions)
    x = np.empty((n_skills, n_regions))
    xflat = x.reshape(-1)

    def close(start: int, end: int, region: int, to: int) -> None:
        # Eq. 6: mean vote over the span from its start region, b_ml its arg-max
        if end <= start:
            return
        mean = prep.full_votes(start, end, region).mean(axis=0)
        b_ml = int(np.argmax(mean))
        transitions.append(
            Transition(region, b_ml, to, start, end, float(np.clip(mean[b_ml], 0.0, 1.0)))
        )

    def restart(t: int) -> tuple[np.ndarray, int]:
        # line 4 / line 26: V from the emission prior
        v0 = prep.log_prior + prep.log_e[t]
        return v0, int(np.argmax(v0))

    v, span_region = restart(0)
    span_start = 0
    t = 1
    while t < n_obs:
        k = t - 1
        if low[k]:
            close(span_start, k, span_region, int(np.argmax(v)))
            c = k
            while c + 1 < n_obs - 1 and low[c + 1]:
                c += 1
            gaps.append((k, c + 1, "votes"))
            v, span_region = restart(c + 1)
            span_start = c + 1
            t = c + 2
            continue
        lw = prep.log_full_votes(k, k + 1)[0]
        bstar = np.argmax(lw, axis=0)
        lw_b = lw[bstar, rows]
        x.fill(-np.inf)
        x[bstar, rows] = v + lw_b
        op.argmax(xflat, pos, m, w=prep.w_final)
        stay = v + lw_b + prep.a_fin[bstar, rows]
        v_new = np.maximum(stay, m) + prep.log_e[t]
        best = int(np.argmax(v_new))
        if v_new[best] == -np.inf:
            close(span_start, k, span_region, int(np.argmax(v)))
            gaps.append((k, t, "transitions"))
            v, span_region = restart(t)
            span_start = t
            t += 1
            continue
        if stay[best] >= m[best]:
            pred = best
        else:
            pred = op.source(best, int(pos[best])) % n_regions
        if pred != span_region:
            close(span_start, t - 1, span_region, pred)
            span_start = t - 1
            span_region = pred
        v = v_new
        t += 1
    close(span_start, n_obs - 1, span_region, int(np.argmax(v)))
    return _assemble(prep, transitions, gaps, "online", theta, None)


def recognize(
    model: RecognitionModel,
    *,
    decoding: str = "viterbi",
    theta: float | None = None,
    min_gap: int = MIN_GAP,
    min_explained: int = MIN_EXPLAINED,
    evidence_reach: int = 0,
    online_evidence: bool = False,
    run_ends: bool = True,
    over_unknown: bool = True,
    kernel: str = "auto",
) -> Recognition:
    r"""RECOGNIZE (Alg. 1): decode an observed episode into :math:`\Gamma` and :math:`\Psi`.

    Parameters
    ----------
    model : RecognitionModel
        Emissions, votes and the SMDP (see the module docstring).
    decoding : {"viterbi", "online"}
        The decoder, checked against :data:`DECODER_ALGORITHMS`.
    theta : float in [0, 1], optional
        Missing-link threshold; default ``model.theta``.
    min_gap, min_explained : int >= 1
        Smoothing of the missing links for ``"viterbi"`` (see :func:`explained_segments`).
        ``"online"`` is Alg. 1 as printed and does not smooth.
    evidence_reach : int >= 0
        ``"viterbi"`` with ``model.novelty``: how far from a run of unexplained steps its
        evidence may lie (see :func:`explained_segments`). ``"online"`` ignores the novelty
        (Alg. 1 as printed declares a link from the votes alone) unless ``online_evidence``.
    online_evidence : bool
        ``"online"`` with ``model.novelty``: a run of steps whose best vote is below theta
        is a missing link only with an evidence step within ``evidence_reach`` steps of it
        (the viterbi decoder's condition); otherwise Alg. 1 goes on with the current skill.
        False (default): Alg. 1 as printed.
    run_ends : bool
        ``"viterbi"``: the skill of an explained segment that a missing link follows *ends*
        at the segment's last step (see Notes). False: it may go on, as at the episode's end.
    over_unknown : bool
        With ``model.unknown`` (and, for ``"online"``, ``online_evidence``): a missing link
        takes in the unknown steps next to it (see :func:`explained_segments`).
    kernel : {"auto", "numba", "numpy"}
        Implementation of ``"viterbi"``'s hot loop (:data:`KERNELS`, :func:`resolve_kernel`);
        the result is the same bit for bit, only the time differs.

    Returns
    -------
    Recognition

    Notes
    -----
    **The model decoded by** ``"viterbi"``. The hidden state at observation t is the region
    :math:`s_t` and the skill :math:`b_t` that makes the step t -> t+1. A skill keeps
    running until it *ends*; only then is a new one chosen (uniformly, :math:`\pi = 1/B`),
    which is the SMDP's semantics and what makes Eq. 6's "one skill per transition" a
    property of the path. On an explained segment of observations u..v the log-score of
    :math:`(s_u..s_v, b_u..b_{v-1})` is

    .. math::

        \log P(s_u) + \log\pi + \sum_{k=u}^{v} \log P(o_k | s_k)
        + \sum_{k=u}^{v-1} \log w_k(s_k, b_k)
        + \sum_{k=u+1}^{v-1} \log A((s_{k-1}, b_{k-1}) \to (s_k, b_k))
        + \log A_{b_{v-1}}(s_{v-1}, s_v)

    with the full vote :math:`w_k(s, b) = \max(\mathrm{step\_votes}[k, b]\,
    \mathrm{applicability}[s, b], \mathrm{VOTE\_FLOOR})` (Eq. 7, from the start region) and

    .. math::

        A((s', b') \to (s, b)) = p_\mathrm{stay}(s', b')\,[s = s'][b = b']
        + (1 - p_\mathrm{stay}(s', b'))\,T(s', b', s)\,\pi ,

    continue, or end (:math:`T`) and choose the next skill. The last step has no successor
    skill, so it uses :math:`A_{b}(s', s)` of the module docstring -- except before a missing
    link (``run_ends``), where the behaviour the imitator cannot explain begins, so the run
    was over: the last step uses :math:`(1 - p_\mathrm{stay}(s', b))\,T(s', b, s)`, the
    probability that b *ends* there. Two skills that both explain the steps (both votes near
    1: the demonstrator's way to the ball also closes on the platform) are then told apart
    by where and how soon their runs end: a run of approach goal does not end at a ball.
    Viterbi with back-pointers finds the best path exactly in O(T * (nnz + S B)) time: the
    maximum over the (s', b') predecessors of (s, b) splits into the continue term of (s, b)
    itself and one sparse max-plus product per region that all b share. ``log_likelihood``
    is the sum of the best scores of the segments. A step no transition of the SMDP can
    make (every path has probability 0, e.g. a skill with mean duration 1 that was never
    tried) ends the segment and becomes a missing link with cause ``"transitions"``. The
    path is collapsed into runs of constant (region, skill): each run is one
    :class:`Transition`, whose skill is the decoded one (the run is one skill by
    construction; Eq. 6's mean vote is its ``score``).

    **How** ``"online"`` **reads the printed Alg. 1** (1-based lines), where it is ambiguous:

    1. ``while t < |T|`` would never process :math:`o_T`; every observation is processed.
    2. Line 9 conditions the vote on :math:`s_{t-1} = s`, line 10 uses s as the destination;
       Eq. 6 conditions on the start region. The skill is chosen per *start* region s' by
       its largest full vote, :math:`b^*(s') = \arg\max_b w_t(s', b)`, before the transition
       is looked at (that greedy choice is what separates it from the exact decoder), and
       :math:`V(s, t) = P(o_t|s) \max_{s'} w_t(s', b^*) A_{b^*}(s', s) V(s', t-1)`.
    3. Eq. 7 drops Eq. 4's emission :math:`P(o_t | s)`; it is kept (without it the
       observations would reach the region estimate only through the votes).
    4. :math:`T(s', b, s)` is replaced by the observation-scale :math:`A_b(s', s)`
       (footnote 1).
    5. Line 12 tests :math:`\varphi(s, t) \ne \varphi(s, t_{last})` for the loop's s and then
       ``break`` s out of the loop over s, leaving :math:`V(\cdot, t)` unfinished. V is
       computed for all states and the test is applied to the best current state
       :math:`\hat s_t = \arg\max_s V(s, t)`: a transition is recorded when its best
       predecessor :math:`\varphi(\hat s_t, t)`, the estimate of :math:`s_{t-1}`, differs
       from the region held since :math:`t_{last}`.
    6. Line 14: :math:`b_{ml}` is the arg-max of Eq. 6, the mean full vote over the span's
       steps from its start region :math:`s'_{last}`.
    7. Line 21 tests :math:`\max_b P_b(o_t | s_{t-1}, o_{t-1})`, line 22 the region-free
       :math:`\max_b P_b(o_t | o_{t-1})`; both use the region-free step vote, so a missing
       link does not depend on the momentary region estimate (and with
       ``min_gap = min_explained = 1`` both decoders find the same gaps).
    8. Line 25 adds :math:`\langle t_{last}, t\rangle`, which would swallow the explained
       steps since the last transition; the gap itself (its unexplained steps) is recorded,
       and the open span before it is closed as a transition, so Fig. 5's B ends where the
       gap starts.
    9. Line 26 re-initialises V at the first observation whose *incoming* step is explained
       (that step is skipped) and does not reset :math:`t_{last}`. V is re-initialised at the
       observation that *starts* the first explained step, and :math:`t_{last}` is reset
       there (otherwise the next transition would span the gap).
    10. A step that no transition can make (:math:`V(\cdot, t) = -\infty`) is a missing link
        with cause ``"transitions"``, followed by a restart; the print does not consider it.

    Examples
    --------
    Three phases with two skills: skill 0 explains the start, nothing the middle, skill 1 the
    end (two regions, one per phase of known skills):

    >>> import numpy as np, scipy.sparse as sp
    >>> T = 12
    >>> votes = np.full((T - 1, 2), 0.05)
    >>> votes[:4, 0] = 0.9; votes[8:, 1] = 0.9
    >>> log_e = np.log(np.where(np.arange(T)[:, None] < 6, [0.8, 0.2], [0.2, 0.8]))
    >>> model = RecognitionModel(
    ...     log_emission=log_e, step_votes=votes, applicability=np.ones((2, 2)),
    ...     transitions=[sp.csr_array(np.array([[0.5, 0.5], [0.0, 1.0]]))] * 2,
    ...     mean_duration=np.full((2, 2), 4.0), log_prior=np.log([0.5, 0.5]),
    ...     skill_names=["approach ball", "approach goal"], theta=0.5)
    >>> rec = recognize(model)
    >>> rec.labels.tolist()
    [0, 0, 0, 0, -1, -1, -1, -1, 1, 1, 1, 1]
    >>> [(g.t_start, g.t_end) for g in rec.missing_links]
    [(4, 8)]
    """
    if not isinstance(model, RecognitionModel):
        raise TypeError(
            f"model must be a RecognitionModel; got {type(model).__name__} "
            "(build one with RecognitionModel(log_emission=..., step_votes=..., ...))"
        )
    if not isinstance(decoding, str):
        raise TypeError(f"decoding must be a str, one of {DECODER_ALGORITHMS}; got {decoding!r}")
    if decoding not in DECODER_ALGORITHMS:
        raise ValueError(f"decoding={decoding!r} is not one of {DECODER_ALGORITHMS}")
    theta = model.theta if theta is None else check_theta(theta)
    min_gap = check_count("min_gap", min_gap)
    min_explained = check_count("min_explained", min_explained)
    evidence_reach = check_reach("evidence_reach", evidence_reach)
    prep = _Prepared(model, resolve_kernel(kernel))
    if decoding == "online":
        return _decode_online(prep, theta, evidence_reach if online_evidence else None,
                              over_unknown)
    return _decode_viterbi(prep, theta, min_gap, min_explained, evidence_reach, run_ends,
                           over_unknown)
