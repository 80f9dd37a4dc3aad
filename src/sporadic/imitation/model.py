r"""The arrays RECOGNIZE (Alg. 1) needs, validated: :class:`RecognitionModel`.

The contract (shapes, meaning, the factorised vote of Eq. 7 and the two time scales of the
observation-scale transition :math:`A_b`) is the table in :mod:`sporadic.imitation.recognize`;
this module checks it field by field, every error naming the field that failed.
"""

from __future__ import annotations

import numbers
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.special import logsumexp

from sporadic._arrays import Size
from sporadic._checks import check_theta, readonly

__all__ = ["RecognitionModel"]

_ROW_SUM_TOL = 1e-6
_OWNER = "RecognitionModel"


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
        raise _fail(name, f"contains NaN at index {_first(bad)}; every entry must be a number")
    return arr


def _shaped(name: str, value: object, shape: tuple[int, ...], expected: str) -> np.ndarray:
    arr = _float_array(name, value, len(shape))
    if arr.shape != shape:
        raise _fail(name, f"has shape {arr.shape}; expected {expected}")
    return arr


def _mask(name: str, value: object, n: int, expected: str) -> np.ndarray:
    arr = np.asarray(value)
    if arr.dtype != np.bool_ or arr.shape != (n,):
        raise _fail(name, f"must be a bool array of shape {expected} or None; got dtype "
                    f"{arr.dtype} and shape {arr.shape}")
    return readonly(arr.copy())


def _first(bad: np.ndarray) -> tuple[int, ...]:
    """Index of the first True entry (the one an error message names)."""
    return tuple(int(i) for i in np.argwhere(bad)[0])


def _check_unit_interval(name: str, arr: np.ndarray) -> None:
    bad = (arr < 0.0) | (arr > 1.0)
    if bad.any():
        where = _first(bad)
        raise _fail(
            name, f"must lie in [0, 1] (probabilities); got {arr[where]!r} at index {where}"
        )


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
    unknown: np.ndarray | None = field(default=None)
    """(T-1,) bool: step t -> t+1 touches a frame that was not seen well enough to tell
    anything (its votes are neutral); a missing link next to such a stretch may reach over
    it (see :func:`explained_segments`). None: every step was seen."""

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
            where = _first(~np.isfinite(log_e))
            raise _fail(
                "log_emission",
                f"must be finite (a nearest-neighbour likelihood never reaches 0); got "
                f"{log_e[where]} at index {where}",
            )
        set_(self, "log_emission", readonly(log_e))

        votes = _float_array("step_votes", self.step_votes, 2)
        if votes.shape[0] != n_obs - 1 or votes.shape[1] < 1:
            raise _fail(
                "step_votes",
                f"has shape {votes.shape}; expected (T-1, B) = ({n_obs - 1}, B >= 1): one row "
                f"per step of the {n_obs} observations in log_emission",
            )
        _check_unit_interval("step_votes", votes)
        n_skills = votes.shape[1]
        set_(self, "step_votes", readonly(votes))

        app = _shaped(
            "applicability", self.applicability, (n_regions, n_skills),
            f"(S, B) = ({n_regions}, {n_skills}) (S from log_emission's columns, B from "
            "step_votes' columns)",
        )
        _check_unit_interval("applicability", app)
        set_(self, "applicability", readonly(app))

        set_(self, "transitions", self._validated_transitions(n_regions, n_skills))

        dur = _shaped("mean_duration", self.mean_duration, (n_regions, n_skills),
                      f"(S, B) = ({n_regions}, {n_skills})")
        bad = ~np.isfinite(dur) | (dur < 1.0)
        if bad.any():
            where = _first(bad)
            raise _fail(
                "mean_duration",
                f"must be finite and >= 1 (observation steps per skill run); got {dur[where]} "
                f"at index {where}",
            )
        set_(self, "mean_duration", readonly(dur))

        prior = _shaped("log_prior", self.log_prior, (n_regions,), f"(S,) = ({n_regions},)")
        if np.isposinf(prior).any() or (prior > 1e-12).any():
            raise _fail("log_prior", "must hold log-probabilities (<= 0, no +inf)")
        total = float(logsumexp(prior))
        if not abs(total) <= 1e-6:
            raise _fail(
                "log_prior",
                f"must sum to 1 in probability; logsumexp is {total:.3g} "
                "(normalise with log_prior - scipy.special.logsumexp(log_prior))",
            )
        set_(self, "log_prior", readonly(prior))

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

        set_(self, "theta", check_theta(self.theta, f"{_OWNER}.theta"))

        if self.wellbeing is not None:
            e = _float_array("wellbeing", self.wellbeing, 1)
            if e.shape != (n_obs,) or not np.isfinite(e).all():
                raise _fail(
                    "wellbeing",
                    f"must be a finite array of shape (T,) = ({n_obs},); got shape {e.shape}",
                )
            set_(self, "wellbeing", readonly(e))
        if self.wellbeing_seen is not None:
            set_(self, "wellbeing_seen",
                 _mask("wellbeing_seen", self.wellbeing_seen, n_obs, f"({n_obs},)"))
        wn = self.wellbeing_noise
        if isinstance(wn, bool) or not isinstance(wn, numbers.Real) or not (
                np.isfinite(wn) and wn >= 0):
            raise _fail("wellbeing_noise", f"must be a finite standard deviation >= 0; got {wn!r}")
        set_(self, "wellbeing_noise", float(wn))

        for name in ("novelty", "unknown"):
            if getattr(self, name) is not None:
                set_(self, name,
                     _mask(name, getattr(self, name), n_obs - 1, f"(T-1,) = ({n_obs - 1},)"))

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

    n_steps = Size("log_emission", 0, "T, the number of observations.")
    n_regions = Size("log_emission", 1, "S, the number of regions.")
    n_skills = Size("step_votes", 1, "B, the number of skills.")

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

