r"""RECOGNIZE (Alg. 1): explain an observed episode with the imitator's own regions and skills.

The imitator sees the demonstrator's episode as subjective observations :math:`o_1 .. o_T`
and asks which of *its own* regions :math:`s_t` (strategy layer) and skills :math:`b_t`
(skill layer) explain it. What it understands becomes :math:`\Gamma`, a list of
:math:`\langle s', b, s\rangle` transitions with their time spans; what none of its skills
can explain becomes :math:`\Psi`, the *missing links* where exploration should go.

Input contract (:class:`RecognitionModel`); everything is an array, no layer is imported:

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
    (:func:`explained_segments`), and each explained segment is decoded by log-space Viterbi
    with back-pointers over the joint hidden state (region, skill) -- see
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

import numbers
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
import scipy.sparse as sp
from scipy.special import logsumexp

from sporadic.imitation import _jit
from sporadic.imitation._kernels import VOTE_FLOOR as VOTE_FLOOR
from sporadic.imitation._kernels import (
    _joint_viterbi,
    _Prepared,
    _SegmentPath,
    _single,
)
from sporadic.imitation.rise import RISE_LEVEL, RISE_STRETCH, RiseTest, rise_test

__all__ = [
    "DECODER_ALGORITHMS",
    "KERNELS",
    "MIN_EXPLAINED",
    "MIN_GAP",
    "VOTE_FLOOR",
    "MissingLink",
    "Recognition",
    "RecognitionModel",
    "SubGap",
    "Transition",
    "explained_segments",
    "homogeneous_subgaps",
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

MIN_GAP: int = 3
"""Default shortest run of unexplained steps that counts as a missing link (0.3 s at 10 Hz)."""

MIN_EXPLAINED: int = 3
"""Default shortest explained run between two missing links that is not swallowed by them."""

_ROW_SUM_TOL = 1e-6
_OWNER = "RecognitionModel"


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


class SubGap(NamedTuple):
    """One epsilon-homogeneous run inside a missing link (see :func:`homogeneous_subgaps`)."""

    start: int
    """First step of the run, relative to the gap (index into ``deltas``)."""
    end: int
    """One past the last step of the run."""
    signature: tuple[int, ...]
    """Per observation dimension: +1 rises, -1 falls, 0 does not change (the run's majority)."""
    purity: float
    """Fraction of the run's steps that have the majority signature (>= 1 - epsilon)."""


# --------------------------------------------------------------------------- validation


def _fail(name: str, message: str) -> ValueError:
    return ValueError(f"{_OWNER}.{name} {message}")


def _float_array(name: str, value: object, ndim: int) -> np.ndarray:
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(
            f"{_OWNER}.{name} must be a numeric array; got {type(value).__name__}"
        ) from exc
    if arr.ndim != ndim:
        raise _fail(name, f"must be a {ndim}-D array; got shape {arr.shape}")
    bad = np.isnan(arr)
    if bad.any():
        where = tuple(int(i) for i in np.argwhere(bad)[0])
        raise _fail(name, f"contains NaN at index {where}; every entry must be a number")
    return arr


def _check_unit_interval(name: str, arr: np.ndarray) -> None:
    bad = (arr < 0.0) | (arr > 1.0)
    if bad.any():
        where = tuple(int(i) for i in np.argwhere(bad)[0])
        raise _fail(
            name, f"must lie in [0, 1] (probabilities); got {arr[where]!r} at index {where}"
        )


def _check_theta(value: object, name: str = "theta") -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a real number in [0, 1]; got {type(value).__name__}")
    theta = float(value)
    if not 0.0 <= theta <= 1.0:
        raise ValueError(f"{name} must lie in [0, 1] (it is compared with votes); got {value!r}")
    return theta


def _check_steps(name: str, value: object, least: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name} must be an integer >= {least}; got {type(value).__name__}")
    if int(value) < least:
        raise ValueError(f"{name} must be >= {least} (a number of steps); got {value}")
    return int(value)


def _check_count(name: str, value: object) -> int:
    return _check_steps(name, value, 1)


def _check_reach(name: str, value: object) -> int:
    return _check_steps(name, value, 0)


def _readonly(arr: np.ndarray) -> np.ndarray:
    arr.flags.writeable = False
    return arr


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


@dataclass(frozen=True, eq=False)
class RecognitionModel:
    """The arrays RECOGNIZE needs, validated (see the module docstring for the contract).

    Arrays are copied to float64 and made read-only; ``transitions`` become
    ``scipy.sparse.csr_array``. Every check names the field that failed.

    Examples
    --------
    >>> import numpy as np, scipy.sparse as sp
    >>> m = RecognitionModel(
    ...     log_emission=np.log(np.full((3, 2), 0.5)),
    ...     step_votes=np.array([[0.9], [0.8]]),
    ...     applicability=np.ones((2, 1)),
    ...     transitions=[sp.csr_array(np.array([[0.0, 1.0], [0.0, 1.0]]))],
    ...     mean_duration=np.full((2, 1), 2.0),
    ...     log_prior=np.log([0.5, 0.5]),
    ...     skill_names=["approach ball"],
    ... )
    >>> m.n_steps, m.n_regions, m.n_skills
    (3, 2, 1)
    >>> m.observation_transition(0).toarray().tolist()
    [[0.5, 0.5], [0.0, 1.0]]
    """

    log_emission: np.ndarray
    """(T, S) :math:`\\log P(o_t | s)`; finite (T >= 2)."""
    step_votes: np.ndarray
    """(T-1, B) in [0, 1]: skill b's vote that it could have made step t -> t+1."""
    applicability: np.ndarray
    """(S, B) in [0, 1]: how well skill b is known in region s."""
    transitions: Sequence[sp.csr_array]
    """B sparse (S, S) matrices T(s', b, s); each row sums to 1 or to 0."""
    mean_duration: np.ndarray
    """(S, B) mean number of observation steps skill b stays in region s (>= 1)."""
    log_prior: np.ndarray
    """(S,) :math:`\\log P(s)`, summing to one in probability."""
    skill_names: Sequence[str]
    """B distinct skill names."""
    theta: float = 0.5
    """Missing-link threshold: a step no skill votes >= theta for is unexplained."""
    wellbeing: np.ndarray | None = field(default=None)
    """(T,) the demonstrator's well-being :math:`e_t`, or None if not observed."""
    wellbeing_noise: float = 0.0
    """Standard deviation of the noise on each seen :math:`e_t` (the rise test's sigma)."""
    wellbeing_seen: np.ndarray | None = field(default=None)
    """(T,) bool: frames where :math:`e_t` was seen (others are filled in); None: all."""
    novelty: np.ndarray | None = field(default=None)
    """(T-1,) bool: step t -> t+1 shows a change none of the imitator's skills ever made (the
    evidence a missing link needs, see :func:`explained_segments`), or None: no evidence is
    required (every run of unexplained steps is a missing link)."""

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        log_e = _float_array("log_emission", self.log_emission, 2)
        n_obs, n_regions = log_e.shape
        if n_obs < 2:
            raise _fail(
                "log_emission",
                f"has {n_obs} observation(s) (rows); RECOGNIZE needs at least 2 (one step)",
            )
        if n_regions < 1:
            raise _fail("log_emission", "has no columns; expected one column per region (S >= 1)")
        if not np.isfinite(log_e).all():
            where = tuple(int(i) for i in np.argwhere(~np.isfinite(log_e))[0])
            raise _fail(
                "log_emission",
                f"must be finite (a nearest-neighbour likelihood never reaches 0); got "
                f"{log_e[where]} at index {where}",
            )
        set_(self, "log_emission", _readonly(log_e))

        votes = _float_array("step_votes", self.step_votes, 2)
        if votes.shape[0] != n_obs - 1 or votes.shape[1] < 1:
            raise _fail(
                "step_votes",
                f"has shape {votes.shape}; expected (T-1, B) = ({n_obs - 1}, B >= 1): one row "
                f"per step of the {n_obs} observations in log_emission",
            )
        _check_unit_interval("step_votes", votes)
        n_skills = votes.shape[1]
        set_(self, "step_votes", _readonly(votes))

        app = _float_array("applicability", self.applicability, 2)
        if app.shape != (n_regions, n_skills):
            raise _fail(
                "applicability",
                f"has shape {app.shape}; expected (S, B) = ({n_regions}, {n_skills}) "
                "(S from log_emission's columns, B from step_votes' columns)",
            )
        _check_unit_interval("applicability", app)
        set_(self, "applicability", _readonly(app))

        set_(self, "transitions", self._validated_transitions(n_regions, n_skills))

        dur = _float_array("mean_duration", self.mean_duration, 2)
        if dur.shape != (n_regions, n_skills):
            raise _fail(
                "mean_duration",
                f"has shape {dur.shape}; expected (S, B) = ({n_regions}, {n_skills})",
            )
        bad = ~np.isfinite(dur) | (dur < 1.0)
        if bad.any():
            where = tuple(int(i) for i in np.argwhere(bad)[0])
            raise _fail(
                "mean_duration",
                f"must be finite and >= 1 (observation steps per skill run); got {dur[where]} "
                f"at index {where}",
            )
        set_(self, "mean_duration", _readonly(dur))

        prior = _float_array("log_prior", self.log_prior, 1)
        if prior.shape != (n_regions,):
            raise _fail("log_prior", f"has shape {prior.shape}; expected (S,) = ({n_regions},)")
        if np.isposinf(prior).any() or (prior > 1e-12).any():
            raise _fail("log_prior", "must hold log-probabilities (<= 0, no +inf)")
        total = float(logsumexp(prior))
        if not abs(total) <= 1e-6:
            raise _fail(
                "log_prior",
                f"must sum to 1 in probability; logsumexp is {total:.3g} "
                "(normalise with log_prior - scipy.special.logsumexp(log_prior))",
            )
        set_(self, "log_prior", _readonly(prior))

        names = self.skill_names
        if isinstance(names, str) or not isinstance(names, Sequence):
            raise TypeError(
                f"{_OWNER}.skill_names must be a sequence of str; got {type(names).__name__}"
            )
        names = tuple(names)
        if len(names) != n_skills or not all(isinstance(n, str) for n in names):
            raise _fail(
                "skill_names",
                f"must be {n_skills} strings (one per column of step_votes); got {names!r}",
            )
        if len(set(names)) != len(names):
            raise _fail("skill_names", f"must be distinct; got {names!r}")
        set_(self, "skill_names", names)

        set_(self, "theta", _check_theta(self.theta, f"{_OWNER}.theta"))

        if self.wellbeing is not None:
            e = _float_array("wellbeing", self.wellbeing, 1)
            if e.shape != (n_obs,) or not np.isfinite(e).all():
                raise _fail(
                    "wellbeing",
                    f"must be a finite array of shape (T,) = ({n_obs},); got shape {e.shape}",
                )
            set_(self, "wellbeing", _readonly(e))
        if self.wellbeing_seen is not None:
            ws = np.asarray(self.wellbeing_seen)
            if ws.dtype != np.bool_ or ws.shape != (n_obs,):
                raise _fail("wellbeing_seen", f"must be a bool array of shape ({n_obs},) or "
                            f"None; got dtype {ws.dtype} and shape {ws.shape}")
            set_(self, "wellbeing_seen", _readonly(ws.copy()))
        wn = self.wellbeing_noise
        if isinstance(wn, bool) or not isinstance(wn, numbers.Real) or not (
                np.isfinite(wn) and wn >= 0):
            raise _fail("wellbeing_noise", f"must be a finite standard deviation >= 0; got {wn!r}")
        set_(self, "wellbeing_noise", float(wn))

        if self.novelty is not None:
            nov = np.asarray(self.novelty)
            if nov.dtype != np.bool_ or nov.shape != (n_obs - 1,):
                raise _fail(
                    "novelty",
                    f"must be a bool array of shape (T-1,) = ({n_obs - 1},) or None; got dtype "
                    f"{nov.dtype} and shape {nov.shape}",
                )
            set_(self, "novelty", _readonly(nov.copy()))

    def _validated_transitions(self, n_regions: int, n_skills: int) -> tuple[sp.csr_array, ...]:
        value = self.transitions
        if isinstance(value, np.ndarray) and value.ndim == 3:
            value = list(value)
        if sp.issparse(value) or not isinstance(value, Sequence):
            raise TypeError(
                f"{_OWNER}.transitions must be a sequence of B = {n_skills} (S, S) matrices "
                f"(one per skill); got {type(value).__name__}"
            )
        if len(value) != n_skills:
            raise _fail(
                "transitions",
                f"has {len(value)} matrices; expected B = {n_skills} (one per column of "
                "step_votes)",
            )
        out = []
        for b, mat in enumerate(value):
            name = f"transitions[{b}]"
            try:
                csr = sp.csr_array(mat, dtype=np.float64)
            except (TypeError, ValueError) as exc:
                raise TypeError(
                    f"{_OWNER}.{name} must be a scipy.sparse matrix or 2-D array; got "
                    f"{type(mat).__name__}"
                ) from exc
            if csr.shape != (n_regions, n_regions):
                raise _fail(
                    name, f"has shape {csr.shape}; expected (S, S) = ({n_regions}, {n_regions})"
                )
            csr.sum_duplicates()
            if not np.isfinite(csr.data).all() or (csr.data < 0).any():
                raise _fail(name, "must hold finite probabilities >= 0")
            rows = np.asarray(csr.sum(axis=1)).ravel()
            bad = (np.abs(rows - 1.0) > _ROW_SUM_TOL) & (np.abs(rows) > _ROW_SUM_TOL)
            if bad.any():
                s = int(np.flatnonzero(bad)[0])
                raise _fail(
                    name,
                    f"row {s} sums to {rows[s]:.6g}; each row T({s}, {b}, .) must sum to 1 "
                    "(or to 0 if the skill was never tried there)",
                )
            csr.data.flags.writeable = False
            out.append(csr)
        return tuple(out)

    @property
    def n_steps(self) -> int:
        """T, the number of observations."""
        return int(self.log_emission.shape[0])

    @property
    def n_regions(self) -> int:
        """S, the number of regions."""
        return int(self.log_emission.shape[1])

    @property
    def n_skills(self) -> int:
        """B, the number of skills."""
        return int(self.step_votes.shape[1])

    def p_stay(self) -> np.ndarray:
        """(S, B) probability that skill b is still running in region s after one step."""
        return 1.0 - 1.0 / self.mean_duration

    def observation_transition(self, skill: int) -> sp.csr_array:
        r"""(S, S) observation-scale transition :math:`A_b(s', s)` of skill ``skill``.

        :math:`A_b = \mathrm{diag}(p_\mathrm{stay}) + \mathrm{diag}(1 - p_\mathrm{stay}) T_b`.
        """
        p = self.p_stay()[:, skill]
        out = sp.diags_array(1.0 - p) @ self.transitions[skill] + sp.diags_array(p)
        return sp.csr_array(out)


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


# --------------------------------------------------------------------------- segmentation


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Maximal runs [start, end) of True in a 1-D boolean array."""
    padded = np.concatenate(([False], mask, [False]))
    edges = np.flatnonzero(padded[1:] != padded[:-1])
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def _drop_unsupported(low: np.ndarray, evidence: np.ndarray, reach: int) -> None:
    """Clear (in place) every run of ``low`` with no ``evidence`` step within ``reach`` of it."""
    n = low.shape[0]
    for a, b in _runs(low):
        if not evidence[max(0, a - reach):min(n, b + reach)].any():
            low[a:b] = False


def explained_segments(
    step_votes: np.ndarray,
    theta: float,
    *,
    min_gap: int = MIN_GAP,
    min_explained: int = MIN_EXPLAINED,
    evidence: np.ndarray | None = None,
    reach: int = 0,
) -> tuple[tuple[tuple[int, int], ...], tuple[tuple[int, int], ...]]:
    r"""Split an episode at its missing links: runs of steps no skill votes for.

    A step t (from :math:`o_t` to :math:`o_{t+1}`) is *unexplained* when
    :math:`\max_b P_b(o_{t+1} | o_t) < \theta` (Alg. 1 line 22). Smoothing, in this order:

    1. an unexplained run shorter than ``min_gap`` steps becomes explained (one noisy step is
       not a missing link; the decoders floor its votes at :data:`VOTE_FLOOR`);
    2. then an explained run shorter than ``min_explained`` steps *between* two missing links
       becomes unexplained (one lucky step does not split a gap in two);
    3. with ``evidence``, a run that has no evidence step within ``reach`` steps of it
       becomes explained. A vote only says "my skill rather than standing still"; a skill
       that stalls or creeps (turning against a ball, pushing into the platform) looks like
       standing still as well, so low votes alone do not tell an unknown skill from a known
       one that makes no progress. The evidence is a change that none of the imitator's own
       skills ever made (``RecognitionModel.novelty``); the run's low-vote steps around it
       form the missing link. Runs without it are the current skill going on.

    ``min_gap = min_explained = 1`` (no ``evidence``) is the raw rule.

    Parameters
    ----------
    step_votes : ndarray of shape (T-1, B)
        Skill votes per step, in [0, 1].
    theta : float in [0, 1]
        Missing-link threshold.
    min_gap : int >= 1
        Shortest unexplained run that counts as a missing link.
    min_explained : int >= 1
        Shortest explained run between two missing links that survives.
    evidence : ndarray of shape (T-1,) of bool, optional
        Steps that show a behaviour none of the skills shows; None: not required.
    reach : int >= 0
        How many steps from a run its evidence may lie (a vote looks at a window of steps,
        so a run's ends are uncertain by about half of it).

    Returns
    -------
    segments : tuple of (first, last)
        Explained stretches as inclusive observation ranges; a missing link is always
        flanked by two of them (possibly a single observation).
    gaps : tuple of (a, b)
        Missing links as observation indices: steps a .. b-1 are unexplained.

    Examples
    --------
    >>> import numpy as np
    >>> v = np.array([[.9], [.9], [.1], [.1], [.1], [.9], [.2], [.9]])
    >>> explained_segments(v, 0.5, min_gap=2, min_explained=1)
    (((0, 2), (5, 8)), ((2, 5),))
    >>> explained_segments(v, 0.5, min_gap=2, min_explained=1, evidence=np.zeros(8, bool))
    (((0, 8),), ())
    >>> ev = np.zeros(8, bool); ev[3] = True
    >>> explained_segments(v, 0.5, min_gap=2, min_explained=1, evidence=ev)
    (((0, 2), (5, 8)), ((2, 5),))
    """
    votes = np.asarray(step_votes, dtype=np.float64)
    if votes.ndim != 2 or votes.shape[1] < 1:
        raise ValueError(f"step_votes must have shape (T-1, B >= 1); got {votes.shape}")
    theta = _check_theta(theta)
    min_gap = _check_count("min_gap", min_gap)
    min_explained = _check_count("min_explained", min_explained)
    n_step = votes.shape[0]
    low = votes.max(axis=1) < theta if n_step else np.zeros(0, dtype=bool)
    if min_gap > 1:
        for a, b in _runs(low):
            if b - a < min_gap:
                low[a:b] = False
    if min_explained > 1 and low.any():
        for a, b in _runs(~low):
            between = a > 0 and b < n_step  # a run at either end has no gap on one side
            if b - a < min_explained and between:
                low[a:b] = True
    if evidence is not None:
        ev = np.asarray(evidence)
        if ev.dtype != np.bool_ or ev.shape != (n_step,):
            raise ValueError(
                f"evidence must be a bool array of shape (T-1,) = ({n_step},); got dtype "
                f"{ev.dtype} and shape {ev.shape}"
            )
        _drop_unsupported(low, ev, _check_reach("reach", reach))
    gaps = tuple((a, b) for a, b in _runs(low))
    segments = []
    start = 0
    for a, b in gaps:
        segments.append((start, a))
        start = b
    segments.append((start, n_step))
    return tuple(segments), gaps


# --------------------------------------------------------------------------- decoders


def _decode_segment(
    prep: _Prepared, u: int, v: int
) -> tuple[list[_SegmentPath], list[tuple[int, int, str]]]:
    """Decode u..v, splitting at steps no SMDP transition can make."""
    paths: list[_SegmentPath] = []
    dead_ends: list[tuple[int, int, str]] = []
    start = u
    while True:
        if start == v:
            paths.append(_single(prep, start))
            return paths, dead_ends
        res = _joint_viterbi(prep, start, v, check_dead=False)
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
        labels=_readonly(labels),
        regions=_readonly(regions),
        segments=tuple(zip(starts, ends, strict=True)),
        log_likelihood=log_likelihood,
        decoding=decoding,
        theta=theta,
        skill_names=tuple(model.skill_names),
        worth_imitating=None if rise is None else rise.accepted,
        rise=rise,
    )


def _decode_viterbi(prep: _Prepared, theta: float, min_gap: int, min_explained: int,
                    evidence_reach: int = 0) -> Recognition:
    segments, vote_gaps = explained_segments(
        prep.model.step_votes, theta, min_gap=min_gap, min_explained=min_explained,
        evidence=prep.model.novelty, reach=evidence_reach,
    )
    paths: list[_SegmentPath] = []
    gaps: list[tuple[int, int, str]] = [(a, b, "votes") for a, b in vote_gaps]
    for u, v in segments:
        seg_paths, dead_ends = _decode_segment(prep, u, v)
        paths.extend(seg_paths)
        gaps.extend(dead_ends)
    transitions = [tr for p in paths for tr in _collapse(prep, p)]
    log_likelihood = float(sum(p.score for p in paths))
    return _assemble(prep, transitions, gaps, "viterbi", theta, log_likelihood)


def _decode_online(prep: _Prepared, theta: float, evidence_reach: int | None = None
                   ) -> Recognition:
    model = prep.model
    n_obs, n_regions, n_skills = model.n_steps, prep.S, prep.B
    op = prep.op
    low = model.step_votes.max(axis=1) < theta
    if evidence_reach is not None and model.novelty is not None:
        # the evidence condition on the missing links (as the viterbi decoder's): a run of
        # low votes with no evidence step within reach is the current skill going on
        _drop_unsupported(low, np.asarray(model.novelty, dtype=bool), evidence_reach)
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
    skill, so it uses :math:`A_{b}(s', s)` of the module docstring. Viterbi with back-pointers
    finds the best path exactly in O(T * (nnz + S B)) time: the maximum over the (s', b')
    predecessors of (s, b) splits into the continue term of (s, b) itself and one sparse
    max-plus product per region that all b share. ``log_likelihood`` is the sum of the best
    scores of the segments. A step no transition of the SMDP can make (every path has
    probability 0, e.g. a skill with mean duration 1 that was never tried) ends the segment
    and becomes a missing link with cause ``"transitions"``. The path is collapsed into
    runs of constant (region, skill): each run is one :class:`Transition`, whose skill is the
    decoded one (the run is one skill by construction; Eq. 6's mean vote is its ``score``).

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
    theta = model.theta if theta is None else _check_theta(theta)
    min_gap = _check_count("min_gap", min_gap)
    min_explained = _check_count("min_explained", min_explained)
    evidence_reach = _check_reach("evidence_reach", evidence_reach)
    prep = _Prepared(model, resolve_kernel(kernel))
    if decoding == "online":
        return _decode_online(prep, theta, evidence_reach if online_evidence else None)
    return _decode_viterbi(prep, theta, min_gap, min_explained, evidence_reach)


# --------------------------------------------------------------------------- future work


def _noise_tolerance(deltas: np.ndarray) -> np.ndarray:
    """Per-dimension change threshold: 4 robust sigmas of the step-to-step jitter."""
    if deltas.shape[0] < 3:
        return np.full(deltas.shape[1], 1e-12)
    second = np.diff(deltas, axis=0)
    mad = np.median(np.abs(second - np.median(second, axis=0)), axis=0)
    sigma = 1.4826 * mad / np.sqrt(2.0)
    return np.maximum(4.0 * sigma, 1e-12)


def homogeneous_subgaps(
    deltas: np.ndarray,
    epsilon: float = 0.1,
    min_len: int = 3,
    *,
    tol: float | np.ndarray | None = None,
) -> tuple[SubGap, ...]:
    r"""Split a missing link into consecutive :math:`\epsilon`-homogeneous runs (Sec. 6).

    Eq. 6 cannot tell that a gap needs *two* new skills. The paper's remedy: look for
    consecutive :math:`\epsilon`-homogeneous sequences, each holding "actions of the same
    type with probability :math:`1 - \epsilon`". The type of a step is which observation
    dimensions change and in which direction: its *signature*
    :math:`\mathrm{sign}(\Delta o_j)` where :math:`|\Delta o_j| >` ``tol[j]``, else 0. The gap is
    cut into the fewest runs, each at least ``min_len`` steps long, in which one signature
    covers at least :math:`1 - \epsilon` of the steps (dynamic programming, ties broken
    towards the purer split). A gap where no such split exists (shorter than ``min_len``, or
    too mixed) comes back as one run with its majority signature and its true purity.

    Parameters
    ----------
    deltas : ndarray of shape (T_gap, d)
        Observation changes inside the gap, ``np.diff(observations[a:b + 1], axis=0)`` for a
        :class:`MissingLink` (a, b).
    epsilon : float in [0, 1)
        Allowed fraction of steps of another type in a run.
    min_len : int >= 1
        Shortest run, in steps.
    tol : float or ndarray of shape (d,), optional
        Change below which a dimension counts as unchanged. Default: four robust standard
        deviations of the step-to-step jitter of each dimension (median absolute deviation of
        the second differences), which ignores sensor noise but not a steady change.

    Returns
    -------
    tuple of SubGap
        Runs in time order, covering ``0 .. T_gap``; steps are relative to the gap.

    Examples
    --------
    A lift (dimension 0 rises) followed by a turn (dimension 1 falls):

    >>> import numpy as np
    >>> d = np.zeros((10, 2)); d[:6, 0] = 0.1; d[6:, 1] = -0.2
    >>> [(g.start, g.end, g.signature) for g in homogeneous_subgaps(d, 0.1, 3)]
    [(0, 6, (1, 0)), (6, 10, (0, -1))]
    """
    try:
        arr = np.asarray(deltas, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"deltas must be a numeric array; got {type(deltas).__name__}") from exc
    if arr.ndim != 2:
        raise ValueError(f"deltas must have shape (T_gap, d); got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError("deltas must be finite (no NaN or inf)")
    if isinstance(epsilon, bool) or not isinstance(epsilon, numbers.Real):
        raise TypeError(f"epsilon must be a real number in [0, 1); got {type(epsilon).__name__}")
    if not 0.0 <= float(epsilon) < 1.0:
        raise ValueError(f"epsilon must lie in [0, 1); got {epsilon!r}")
    min_len = _check_count("min_len", min_len)
    n, d = arr.shape
    if n == 0:
        return ()
    if tol is None:
        tol_arr = _noise_tolerance(arr)
    else:
        tol_arr = np.broadcast_to(np.asarray(tol, dtype=np.float64), (d,))
        if (tol_arr < 0).any() or not np.isfinite(tol_arr).all():
            raise ValueError(f"tol must be finite and >= 0; got {tol!r}")
    signs = np.where(np.abs(arr) > tol_arr, np.sign(arr), 0.0).astype(np.int64)
    patterns, codes = np.unique(signs, axis=0, return_inverse=True)
    codes = codes.ravel()
    onehot = np.zeros((n, patterns.shape[0]), dtype=np.int64)
    onehot[np.arange(n), codes] = 1
    prefix = np.vstack((np.zeros((1, patterns.shape[0]), np.int64), np.cumsum(onehot, axis=0)))
    need = 1.0 - float(epsilon)
    big = n + 1
    runs = np.full(n + 1, big, dtype=np.int64)
    pure = np.full(n + 1, -1, dtype=np.int64)
    parent = np.full(n + 1, -1, dtype=np.int64)
    runs[0], pure[0] = 0, 0
    for i in range(min_len, n + 1):
        j = np.arange(0, i - min_len + 1)
        counts = prefix[i] - prefix[j]
        maj = counts.max(axis=1)
        ok = (maj >= need * (i - j) - 1e-9) & (runs[j] < big)
        if not ok.any():
            continue
        cand_runs = np.where(ok, runs[j] + 1, big)
        best_runs = cand_runs.min()
        sel = np.flatnonzero(cand_runs == best_runs)
        score = pure[j[sel]] + maj[sel]
        pick = int(sel[np.argmax(score)])
        runs[i], pure[i], parent[i] = best_runs, int(score.max()), int(j[pick])
    if runs[n] >= big:
        counts = prefix[n]
        top = int(np.argmax(counts))
        return (SubGap(0, n, tuple(int(x) for x in patterns[top]), float(counts[top] / n)),)
    bounds = []
    i = n
    while i > 0:
        bounds.append((int(parent[i]), i))
        i = int(parent[i])
    out = []
    for a, b in reversed(bounds):
        counts = prefix[b] - prefix[a]
        top = int(np.argmax(counts))
        out.append(SubGap(a, b, tuple(int(x) for x in patterns[top]), float(counts[top] / (b - a))))
    return tuple(out)
