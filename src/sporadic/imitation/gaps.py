r"""Gap analysis: from a missing link to an exploration goal and a start condition (Sec. 6).

The paper stops at the hints; this module closes the loop. From a missing link
:math:`\psi \in \Psi` with the observations :math:`o_a` at its start and :math:`o_b` at its
end, the imitator builds

* an **exploration goal** (:func:`exploration_goal`): an error function over the
  perception dimensions the gap changed significantly and that its own skills do not
  already move (for the demonstrator's lift: ``h_b``), with the target values taken from
  :math:`o_b`;
* a **start condition** (:func:`start_condition`): the region where the gap began and
  :math:`o_a`, which it reaches with its own skills along the path :math:`\Gamma` explained
  (:func:`gap_hints`).

It then explores there (:class:`GapExplorer`): random actions over *all* actuators held for
random times, recorded as traces; the skill pipeline (:class:`~sporadic.skills.SkillLearner`:
cut, cluster, PCA, polynomial) on the goal's error gives a new
:class:`~sporadic.skills.LearnedSkill` (:func:`learn_gap_skill`), which joins the strategy
layer as a new SMDP action, with :math:`\Gamma` credited or not
(:func:`sporadic.strategy.credit.integrate_skill`).
:class:`UnguidedExplorer` is the baseline without hints.

Rules, with the reasons
-----------------------
Significance (:func:`exploration_goal`)
    A perception dimension ``j`` changed in the gap when
    :math:`|o_{b,j} - o_{a,j}| / \sigma_j >` ``threshold`` (default :data:`GOAL_THRESHOLD`),
    where :math:`\sigma_j` is the dimension's noise in the episode (1.4826 times the
    median absolute deviation of its second differences, divided by :math:`\sqrt 6`:
    the jitter of one reading), never below the field's resolution
    :data:`FIELD_RESOLUTION`. :math:`o_a` and :math:`o_b` are medians over ``window``
    observations at the gap's ends, so one noisy reading does not make or hide a change.
Own skills' dimensions
    A dimension counts as *moved by the imitator's own skills* when, inside the stretches
    its skills explained (the transitions of :math:`\Gamma`; by default everything outside
    the missing links), its 5 %-95 % range exceeds ``threshold`` noise units. Such
    dimensions are left out of the goal -- the gap is about what the imitator cannot do, and
    a ball that leaves the camera's view when lifted (``x_b, y_b, w_b`` drop to 0) is not
    what is to be learned. If every changed dimension is moved by own skills (a gap that is
    a new *way* of doing a known kind of change, e.g. an unexplained drive), the changed
    dimensions are kept all the same.
The goal's error
    :math:`e(o) = \sqrt{\frac1k \sum_j ((o_j - o_{b,j}) / \Delta_j)^2}` over the ``k`` goal
    dimensions, :math:`\Delta_j = |o_{b,j} - o_{a,j}|`: 1 at the gap's start, 0 at its end,
    dimensions weighted alike. Angles (``theta_z``) are wrapped.
Start condition
    The egocentric ball state :data:`START_DIMS` (``x_b, y_b, w_b, h_b``) of the imitator
    must be within :data:`START_TOLERANCE` of :math:`o_a`. The platform's range and bearing
    say *where on the field* the demonstrator was, which the imitator's own start (its
    ball lies elsewhere) cannot match, so they are not part of it; the decoded region
    ``region_start`` is kept and reported (``StartCondition.region``).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sporadic.imitation.recognize import MissingLink, Recognition, homogeneous_subgaps
from sporadic.world import OBS_FIELDS, Observation
from sporadic.world.perception import OBS_ALL_FIELDS

__all__ = [
    "ANGLE_FIELDS",
    "FIELD_RESOLUTION",
    "GOAL_THRESHOLD",
    "START_DIMS",
    "START_TOLERANCE",
    "ExplorationGoal",
    "GapHint",
    "StartCondition",
    "exploration_goal",
    "gap_hints",
    "moved_dimensions",
    "noise_scale",
    "start_condition",
    "subgap_links",
]

GOAL_THRESHOLD: float = 8.0
"""Noise units a dimension must change by (or range over) to count (see the module docstring)."""

FIELD_RESOLUTION: dict[str, float] = {
    "x_b": 0.01,
    "y_b": 0.01,
    "w_b": 0.01,
    "h_b": 0.005,
    "d_z": 0.02,
    "theta_z": 0.01,
}
"""Smallest noise scale of each perception field (image fractions, m, rad): a noise-free
episode does not make every rounding error significant."""

ANGLE_FIELDS: frozenset[str] = frozenset({"theta_z", "theta_c"})
"""Fields whose differences are wrapped to (-pi, pi]."""

START_DIMS: tuple[str, ...] = ("x_b", "y_b", "w_b", "h_b")
"""Fields the start condition checks: the ball as the robot sees and holds it."""

START_TOLERANCE: dict[str, float] = {"x_b": 0.2, "y_b": 0.35, "w_b": 0.25, "h_b": 0.05}
"""Largest absolute difference from ``o_a`` per start field (image fractions, m): wide in
the image, since ``o_a`` is read off a noisy, smoothed view of another robot (a ball in
its mouth looks smaller and higher in the image from outside than in one's own camera:
``w_b`` 0.44-0.49 and ``y_b`` -0.25 to -0.37 against about 0.58 and -0.54 in the imitator's
own), and since the path's
skills run to their own end anyway (:func:`reach_start`); tight on the ball's height."""

_IDX6 = {name: k for k, name in enumerate(OBS_FIELDS)}
_IDX10 = {name: k for k, name in enumerate(OBS_ALL_FIELDS)}


def _wrap(a: np.ndarray) -> np.ndarray:
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)


def _diff(a: np.ndarray, b: np.ndarray, names: Sequence[str]) -> np.ndarray:
    """``a - b`` per named column, angles wrapped (broadcasts over leading axes)."""
    d = np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64)
    for k, n in enumerate(names):
        if n in ANGLE_FIELDS:
            d[..., k] = _wrap(d[..., k])
    return d


def _columns(obs: Any, names: Sequence[str], what: str = "obs") -> tuple[np.ndarray, bool]:
    """The named fields of an Observation (scalar) or an array (..., 6) / (..., 10)."""
    if isinstance(obs, Observation):
        return np.array([float(getattr(obs, n)) for n in names]), True
    a = np.asarray(obs, dtype=np.float64)
    if a.ndim == 0 or a.shape[-1] not in (6, 10):
        raise ValueError(
            f"{what} must be an Observation or an array of shape (..., 6) in OBS_FIELDS order "
            f"or (..., 10) in OBS_ALL_FIELDS order; got shape {a.shape}"
        )
    idx = _IDX6 if a.shape[-1] == 6 else _IDX10
    missing = [n for n in names if n not in idx]
    if missing:
        raise ValueError(f"{what} has no fields {missing} (shape {a.shape})")
    return a[..., [idx[n] for n in names]], False


def _as_obs_matrix(subjective_obs: Any) -> np.ndarray:
    """(T, 6) subjective observations from an array or anything with an ``obs`` array."""
    raw = getattr(subjective_obs, "obs", subjective_obs)
    try:
        arr = np.asarray(raw, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(
            "subjective_obs must be an array of shape (T, 6) in OBS_FIELDS order (or a "
            f"SubjectiveEpisode); got {type(subjective_obs).__name__}"
        ) from exc
    if arr.ndim != 2 or arr.shape[1] not in (6, 10):
        raise ValueError(
            f"subjective_obs must have shape (T, 6) in OBS_FIELDS order or (T, 10) in "
            f"OBS_ALL_FIELDS order; got {arr.shape}"
        )
    if arr.shape[1] == 10:
        arr = arr[:, [_IDX10[n] for n in OBS_FIELDS]]
    bad = ~np.isfinite(arr)
    if bad.any():
        t, j = (int(i) for i in np.argwhere(bad)[0])
        raise ValueError(
            f"subjective_obs[{t}, {j}] ({OBS_FIELDS[j]}) is {arr[t, j]}; the observations must "
            "be finite (the perspective transform fills unseen frames with finite values)"
        )
    return arr


def _check_link(link: Any, n_obs: int) -> MissingLink:
    if not isinstance(link, MissingLink):
        raise TypeError(
            f"link must be a sporadic.imitation.MissingLink (an entry of "
            f"Recognition.missing_links); got {type(link).__name__}"
        )
    a, b = link.t_start, link.t_end
    if not (isinstance(a, numbers.Integral) and isinstance(b, numbers.Integral)):
        raise TypeError(f"link.t_start and link.t_end must be ints; got {a!r}, {b!r}")
    if b <= a:
        raise ValueError(
            f"link spans observations {a}..{b}: a missing link needs t_end > t_start (at least "
            "one unexplained step); a zero-length link has no change to learn from"
        )
    if a < 0 or b >= n_obs:
        raise ValueError(
            f"link spans observations {a}..{b} but the episode has {n_obs} observations "
            f"(indices 0..{n_obs - 1}); pass the subjective observations the link came from"
        )
    return link


def noise_scale(subjective_obs: Any) -> np.ndarray:
    """Per-field noise of one reading, shape (6,) in :data:`~sporadic.world.OBS_FIELDS` order.

    ``1.4826 * MAD(second differences) / sqrt(6)`` per field -- the second difference of a
    reading with white noise of standard deviation sigma has standard deviation
    ``sqrt(6) sigma``, and a steady change has none, so only jitter counts -- never below
    :data:`FIELD_RESOLUTION`.

    Examples
    --------
    >>> import numpy as np
    >>> o = np.zeros((50, 6)); o[:, 3] = np.linspace(0.0, 0.4, 50)
    >>> noise_scale(o).tolist() == [FIELD_RESOLUTION[n] for n in OBS_FIELDS]
    True
    """
    o = _as_obs_matrix(subjective_obs)
    floor = np.array([FIELD_RESOLUTION[n] for n in OBS_FIELDS])
    if o.shape[0] < 4:
        return floor
    d = _diff(o[1:], o[:-1], OBS_FIELDS)
    second = np.diff(d, axis=0)
    mad = np.median(np.abs(second - np.median(second, axis=0)), axis=0)
    return np.maximum(1.4826 * mad / math.sqrt(6.0), floor)


def moved_dimensions(
    subjective_obs: Any,
    spans: Sequence[tuple[int, int]],
    *,
    scale: np.ndarray | None = None,
    threshold: float = GOAL_THRESHOLD,
) -> tuple[str, ...]:
    r"""Fields that the imitator's own skills move: large ranges inside explained spans.

    Parameters
    ----------
    subjective_obs : ndarray of shape (T, 6)
        Observations (e.g. the subjective episode, or the imitator's own runs).
    spans : sequence of (first, last)
        Inclusive observation ranges explained by own skills (e.g. the transitions of
        :math:`\Gamma`, ``(t.t_start, t.t_end)``).
    scale : ndarray of shape (6,), optional
        Noise per field (default :func:`noise_scale`).
    threshold : float
        Noise units the 5 %-95 % range of a field within one span must exceed.

    Returns
    -------
    tuple of str
        In :data:`~sporadic.world.OBS_FIELDS` order.
    """
    o = _as_obs_matrix(subjective_obs)
    sc = noise_scale(o) if scale is None else np.asarray(scale, dtype=np.float64)
    moved = np.zeros(len(OBS_FIELDS), dtype=bool)
    for a, b in spans:
        a, b = max(0, int(a)), min(o.shape[0] - 1, int(b))
        if b <= a:
            continue
        seg = o[a : b + 1]
        ref = seg[0]
        rel = ref + _diff(seg, ref, OBS_FIELDS)  # unwrap angles around the span's start
        lo, hi = np.percentile(rel, [5.0, 95.0], axis=0)
        moved |= (hi - lo) / sc > threshold
    return tuple(n for n, m in zip(OBS_FIELDS, moved, strict=True) if m)


@dataclass(frozen=True, eq=False)
class ExplorationGoal:
    r"""An error function over the perception dimensions a gap changed.

    :math:`e(o) = \sqrt{\frac1k \sum_j ((o_j - \mathrm{target}_j) / \mathrm{span}_j)^2}`:
    1 at the gap's start :math:`o_a`, 0 at its end :math:`o_b`. Usable wherever a skill's error
    is: on an :class:`~sporadic.world.Observation` (float) or an array ``(..., 6)`` /
    ``(..., 10)`` (array of the leading shape), so it can drive the skill pipeline on traces.

    Attributes
    ----------
    dims : tuple of str
        The goal's fields.
    target : ndarray of shape (k,)
        :math:`o_b` on them.
    origin : ndarray of shape (k,)
        :math:`o_a` on them.
    span : ndarray of shape (k,)
        :math:`|o_b - o_a|` on them (> 0).
    change : ndarray of shape (6,)
        :math:`(o_b - o_a) / \sigma` for every field of :data:`~sporadic.world.OBS_FIELDS`.
    scale : ndarray of shape (6,)
        The noise :math:`\sigma` per field.
    moved : tuple of str
        Fields the imitator's own skills move (left out unless nothing else changed).
    threshold : float
        The significance threshold used.
    """

    dims: tuple[str, ...]
    target: np.ndarray
    origin: np.ndarray
    span: np.ndarray
    change: np.ndarray
    scale: np.ndarray
    moved: tuple[str, ...] = ()
    threshold: float = GOAL_THRESHOLD

    @property
    def name(self) -> str:
        """``"goal_" + "_".join(dims)``, e.g. ``"goal_h_b"``."""
        return "goal_" + "_".join(self.dims)

    @property
    def novel(self) -> bool:
        """Whether no goal field is one the imitator's own skills move (a new kind of change)."""
        return not set(self.dims) & set(self.moved)

    def error(self, obs: Any) -> Any:
        """The goal's error on one observation (float) or an array of them."""
        cols, scalar = _columns(obs, self.dims)
        rel = _diff(cols, self.target, self.dims) / self.span
        e = np.sqrt(np.mean(rel * rel, axis=-1))
        return float(e) if scalar or np.ndim(e) == 0 else e

    __call__ = error

    def __repr__(self) -> str:
        parts = ", ".join(
            f"{n}: {o:.3g} -> {t:.3g}" for n, o, t in zip(self.dims, self.origin, self.target,
                                                         strict=True)
        )
        return f"ExplorationGoal({parts})"


def _end_values(o: np.ndarray, t: int, window: int, forward: bool) -> np.ndarray:
    """Median of up to ``window`` observations ending (or starting) at index ``t``."""
    if forward:
        seg = o[t : min(o.shape[0], t + window)]
    else:
        seg = o[max(0, t - window + 1) : t + 1]
    ref = o[t]
    return ref + np.median(_diff(seg, ref, OBS_FIELDS), axis=0)


def exploration_goal(
    link: MissingLink,
    subjective_obs: Any,
    *,
    explained: Sequence[tuple[int, int]] | None = None,
    moved: Sequence[str] | None = None,
    scale: np.ndarray | None = None,
    threshold: float = GOAL_THRESHOLD,
    window: int = 3,
    dims: Sequence[str] | None = None,
) -> ExplorationGoal:
    r"""The exploration goal of a missing link (see the module docstring for the rules).

    Parameters
    ----------
    link : MissingLink
        From ``Recognition.missing_links`` (:math:`\Psi`); ``t_start < t_end``.
    subjective_obs : ndarray of shape (T, 6) or SubjectiveEpisode
        The subjective observations the link was found in.
    explained : sequence of (first, last), optional
        Observation ranges explained by own skills (the spans of :math:`\Gamma`); default:
        everything before and after the link.
    moved : sequence of str, optional
        Fields own skills move; overrides ``explained``.
    scale : ndarray of shape (6,), optional
        Noise per field; default :func:`noise_scale` of the episode.
    threshold : float
        Significance in noise units.
    window : int
        Observations whose median gives :math:`o_a` (ending at ``t_start``) and
        :math:`o_b` (starting at ``t_end``).
    dims : sequence of str, optional
        Take these fields as the goal instead of choosing them (those that did not change
        at all are dropped), e.g. the steady effect of a homogeneous sub-gap.

    Returns
    -------
    ExplorationGoal

    Raises
    ------
    ValueError
        On a zero-length link, NaN observations, or a gap in which nothing changed
        significantly.

    Examples
    --------
    A lift: ``h_b`` rises 0 -> 0.38 m inside the gap while the ball leaves the view
    (``w_b`` drops), which approach ball, before the gap, also moves:

    >>> import numpy as np
    >>> from sporadic.imitation import MissingLink
    >>> o = np.zeros((40, 6)); o[:, 4] = 2.0
    >>> o[:15, 2] = np.linspace(0.1, 0.55, 15); o[15:20, 2] = 0.55
    >>> o[20:30, 3] = np.linspace(0.0, 0.38, 10); o[30:, 3] = 0.38
    >>> goal = exploration_goal(MissingLink(19, 31, 0, 1, "votes"), o)
    >>> goal.dims, round(goal.error(o[19]), 3), round(goal.error(o[35]), 3)
    (('h_b',), 1.0, 0.0)
    """
    o = _as_obs_matrix(subjective_obs)
    link = _check_link(link, o.shape[0])
    if isinstance(threshold, bool) or not isinstance(threshold, numbers.Real) or threshold <= 0:
        raise ValueError(f"threshold must be a number > 0 (noise units); got {threshold!r}")
    if isinstance(window, bool) or not isinstance(window, numbers.Integral) or window < 1:
        raise ValueError(f"window must be an int >= 1 (observations); got {window!r}")
    sc = noise_scale(o) if scale is None else np.asarray(scale, dtype=np.float64)
    if sc.shape != (len(OBS_FIELDS),) or not np.all(np.isfinite(sc)) or sc.min() <= 0:
        raise ValueError(f"scale must hold 6 finite values > 0 (OBS_FIELDS order); got {scale!r}")
    o_a = _end_values(o, link.t_start, int(window), forward=False)
    o_b = _end_values(o, link.t_end, int(window), forward=True)
    delta = _diff(o_b, o_a, OBS_FIELDS)
    change = delta / sc
    significant = np.abs(change) > threshold
    if moved is None:
        if explained is None:
            explained = [(0, link.t_start), (link.t_end, o.shape[0] - 1)]
        moved = moved_dimensions(o, explained, scale=sc, threshold=threshold)
    else:
        unknown = [m for m in moved if m not in OBS_FIELDS]
        if unknown:
            raise ValueError(
                f"moved names unknown fields {unknown}; expected names from {OBS_FIELDS}"
            )
    moved = tuple(moved)
    own = np.array([n in moved for n in OBS_FIELDS])
    if dims is not None:
        unknown = [d for d in dims if d not in OBS_FIELDS]
        if unknown:
            raise ValueError(f"dims names unknown fields {unknown}; expected {OBS_FIELDS}")
        chosen = np.array([n in dims for n in OBS_FIELDS]) & (np.abs(delta) > 0)
    else:
        chosen = significant & ~own
        if not chosen.any():
            chosen = significant
    if not chosen.any():
        top = int(np.argmax(np.abs(change)))
        raise ValueError(
            f"nothing changed significantly in the gap {link.t_start}..{link.t_end}: the "
            f"largest change is {OBS_FIELDS[top]} by {abs(change[top]):.2g} noise units "
            f"(threshold {threshold}); a gap without a visible effect gives no exploration goal"
        )
    idx = np.flatnonzero(chosen)
    dims = tuple(OBS_FIELDS[k] for k in idx)
    return ExplorationGoal(
        dims=dims,
        target=o_b[idx].copy(),
        origin=o_a[idx].copy(),
        span=np.abs(delta[idx]),
        change=change,
        scale=sc,
        moved=moved,
        threshold=float(threshold),
    )


@dataclass(frozen=True, eq=False)
class StartCondition:
    """Where a gap began: the decoded region and :math:`o_a` (see the module docstring).

    Attributes
    ----------
    region : int
        ``region_start`` of the missing link (the imitator's region at :math:`o_a`).
    obs : ndarray of shape (6,)
        :math:`o_a` in :data:`~sporadic.world.OBS_FIELDS` order.
    dims : tuple of str
        The fields checked (default :data:`START_DIMS`).
    tolerance : ndarray of shape (len(dims),)
        Largest absolute difference per checked field.
    """

    region: int
    obs: np.ndarray
    dims: tuple[str, ...] = START_DIMS
    tolerance: np.ndarray = field(
        default_factory=lambda: np.array([START_TOLERANCE[n] for n in START_DIMS])
    )

    def distance(self, obs: Any) -> Any:
        """Largest difference from :math:`o_a` in units of the tolerance (<= 1: reached)."""
        cols, scalar = _columns(obs, self.dims)
        ref = self.obs[[_IDX6[n] for n in self.dims]]
        d = np.max(np.abs(_diff(cols, ref, self.dims)) / self.tolerance, axis=-1)
        return float(d) if scalar or np.ndim(d) == 0 else d

    def matches(self, obs: Any) -> bool:
        """Whether ``obs`` (one Observation or a (6,) / (10,) vector) is at the start."""
        return bool(self.distance(obs) <= 1.0)

    __call__ = matches


def start_condition(
    link: MissingLink,
    subjective_obs: Any,
    *,
    dims: Sequence[str] = START_DIMS,
    tolerance: Sequence[float] | None = None,
    window: int = 3,
) -> StartCondition:
    """The start condition of a missing link: ``region_start`` and :math:`o_a`.

    Parameters
    ----------
    link : MissingLink
        The gap (``t_start < t_end``).
    subjective_obs : ndarray of shape (T, 6) or SubjectiveEpisode
        The observations it was found in.
    dims : sequence of str
        Fields to check (default :data:`START_DIMS`).
    tolerance : sequence of float, optional
        Per checked field; default :data:`START_TOLERANCE`.
    window : int
        Observations ending at ``t_start`` whose median is :math:`o_a`.
    """
    o = _as_obs_matrix(subjective_obs)
    link = _check_link(link, o.shape[0])
    dims = tuple(dims)
    unknown = [d for d in dims if d not in OBS_FIELDS]
    if not dims or unknown:
        raise ValueError(f"dims must name fields of {OBS_FIELDS}; got {dims!r}")
    if tolerance is None:
        tol = np.array([START_TOLERANCE.get(d, 10 * FIELD_RESOLUTION[d]) for d in dims])
    else:
        tol = np.asarray(tolerance, dtype=np.float64)
        if tol.shape != (len(dims),) or not np.all(np.isfinite(tol)) or tol.min() <= 0:
            raise ValueError(f"tolerance must hold {len(dims)} values > 0; got {tolerance!r}")
    o_a = _end_values(o, link.t_start, int(window), forward=False)
    return StartCondition(region=int(link.region_start), obs=o_a, dims=dims, tolerance=tol)


def subgap_links(
    link: MissingLink,
    subjective_obs: Any,
    *,
    moved: Sequence[str] = (),
    regions: np.ndarray | None = None,
    epsilon: float = 0.1,
    min_len: int = 3,
    half_window: int = 2,
    tol: float = 3.0,
    dominance: float = 0.5,
) -> tuple[tuple[MissingLink, tuple[str, ...]], ...]:
    r"""The :math:`\epsilon`-homogeneous sub-gaps of a missing link (Sec. 6's future work).

    :func:`~sporadic.imitation.homogeneous_subgaps` on the observation changes inside the
    gap, with these readings of "a step's type":

    * A step's change is the mean change over a centred window of ``2 half_window + 1``
      steps (clipped to the gap), in units of its noise :math:`\sqrt 2 \sigma_j / n_{win}`
      (:func:`noise_scale`), so that one tolerance ``tol`` fits every field and a slow
      steady change (a lift at 2 cm per step) stands out from the jitter.
    * Only the step's *dominant* changes count: a field whose change is below ``tol`` or
      below ``dominance`` times the largest change of the step is taken as unchanged.
    * Fields the imitator's own skills do not move (not in ``moved``) come first: when
      one of them changes beyond ``tol``, the step's type is made of those alone. A ball
      that rises in the image and then drops out of the camera's view while the lift goes
      up is one kind of step, the lift, not three.

    Returns
    -------
    tuple of (MissingLink, tuple of str)
        Each run in time order as a missing link over its own observation span (with the
        regions ``regions[t]`` at its ends when given, else the link's) and the fields of
        its majority type (its steady effect; empty for a run in which nothing changes).
    """
    o = _as_obs_matrix(subjective_obs)
    link = _check_link(link, o.shape[0])
    if isinstance(half_window, bool) or not isinstance(half_window, numbers.Integral) \
            or half_window < 0:
        raise ValueError(f"half_window must be an int >= 0; got {half_window!r}")
    seg = o[link.t_start : link.t_end + 1]
    n = seg.shape[0] - 1
    t = np.arange(n)
    lo = np.maximum(0, t - half_window)
    hi = np.minimum(n, t + half_window + 1)
    width = (hi - lo)[:, None].astype(np.float64)
    deltas = _diff(seg[hi], seg[lo], OBS_FIELDS) / width
    z = deltas / (math.sqrt(2.0) * noise_scale(o)[None, :] / width)
    big = np.abs(z)
    novel = np.array([f not in moved for f in OBS_FIELDS])
    novel_step = (big[:, novel] > tol).any(axis=1) if novel.any() else np.zeros(n, bool)
    big = np.where(novel_step[:, None] & ~novel[None, :], 0.0, big)
    keep = big >= np.maximum(tol, dominance * big.max(axis=1, keepdims=True))
    z = np.where(keep & (big > 0), z, 0.0)
    runs = homogeneous_subgaps(z, epsilon=epsilon, min_len=min_len, tol=tol)
    out = []
    for r in runs:
        a, b = link.t_start + r.start, link.t_start + r.end
        ra = link.region_start if regions is None else int(regions[a])
        rb = link.region_end if regions is None else int(regions[b])
        dims = tuple(f for f, s in zip(OBS_FIELDS, r.signature, strict=True) if s != 0)
        out.append((MissingLink(a, b, ra, rb, link.cause), dims))
    return tuple(out)


@dataclass(frozen=True, eq=False)
class GapHint:
    r"""Everything the imitator takes from one missing link to explore it.

    Attributes
    ----------
    link : MissingLink
        The (sub-)gap.
    goal : ExplorationGoal
    start : StartCondition
    path : tuple of int
        Skill ids of :math:`\Gamma`'s transitions before the gap, in order, consecutive
        repeats merged: the way the demonstrator got to the start, in the imitator's terms.
    parent : int
        Index of the missing link in ``Recognition.missing_links`` it came from.
    """

    link: MissingLink
    goal: ExplorationGoal
    start: StartCondition
    path: tuple[int, ...]
    parent: int = 0


def _path_before(recognition: Recognition, t: int) -> tuple[int, ...]:
    path: list[int] = []
    for tr in recognition.transitions:
        if tr.t_end <= t and (not path or path[-1] != tr.skill):
            path.append(int(tr.skill))
    return tuple(path)


def gap_hints(
    recognition: Recognition,
    subjective_obs: Any,
    *,
    subgaps: bool = False,
    epsilon: float = 0.1,
    min_len: int = 3,
    threshold: float = GOAL_THRESHOLD,
    moved: Sequence[str] | None = None,
) -> tuple[GapHint, ...]:
    r"""Exploration hints from RECOGNIZE's output: one per missing link (or per sub-gap).

    The imitator's own skills' dimensions come from :math:`\Gamma`'s spans; the path to the
    start from :math:`\Gamma`'s transitions before the gap. With ``subgaps`` every missing
    link is split into its :math:`\epsilon`-homogeneous runs (:func:`subgap_links`), each
    with the goal over the fields of its type (its steady effect);
    consecutive runs whose goals change the same fields in the same directions are merged
    into one sub-gap (the lift's closing, rising and the ball leaving the view are one
    thing to learn). A link or run in which nothing changed significantly (e.g. the robot
    standing while its paddles close, which no sensor sees) gives no hint.

    Parameters
    ----------
    recognition : Recognition
        Output of :func:`~sporadic.imitation.recognize`.
    subjective_obs : ndarray of shape (T, 6) or SubjectiveEpisode
        The observations it was computed from.
    subgaps : bool
        Split every missing link into its homogeneous runs (the two-gap case).
    epsilon, min_len : float, int
        See :func:`~sporadic.imitation.homogeneous_subgaps`.
    threshold : float
        Significance (noise units) of :func:`exploration_goal`.
    moved : sequence of str, optional
        Fields the imitator's own skills move (e.g. :func:`own_moved_dimensions`); default
        from :math:`\Gamma`'s spans (:func:`moved_dimensions`).

    Returns
    -------
    tuple of GapHint
        In time order; empty when there is no missing link.
    """
    if not isinstance(recognition, Recognition):
        raise TypeError(f"recognition must be a Recognition; got {type(recognition).__name__}")
    o = _as_obs_matrix(subjective_obs)
    if o.shape[0] != recognition.labels.shape[0]:
        raise ValueError(
            f"subjective_obs has {o.shape[0]} observations but the recognition covers "
            f"{recognition.labels.shape[0]}; pass the observations it was computed from"
        )
    spans = [(t.t_start, t.t_end) for t in recognition.transitions]
    scale = noise_scale(o)
    if moved is None:
        moved = moved_dimensions(o, spans, scale=scale, threshold=threshold)
    def goal_of(sub: MissingLink, dims: Sequence[str] | None = None) -> ExplorationGoal | None:
        try:
            return exploration_goal(sub, o, moved=moved, scale=scale, threshold=threshold,
                                    dims=dims or None)
        except ValueError:
            return None  # nothing visible changed there: no goal to explore

    def kind(goal: ExplorationGoal) -> tuple:
        sign = np.sign(goal.change[[OBS_FIELDS.index(d) for d in goal.dims]])
        return goal.dims, tuple(sign.astype(int).tolist())

    hints = []
    for k, link in enumerate(recognition.missing_links):
        links = (
            subgap_links(link, o, moved=moved, regions=recognition.regions, epsilon=epsilon,
                         min_len=min_len)
            if subgaps
            else ((link, ()),)
        )
        found: list[tuple[MissingLink, ExplorationGoal]] = []
        for sub, dims in links:
            goal = goal_of(sub, dims)
            if goal is None:
                continue
            if found and kind(found[-1][1]) == kind(goal):
                # consecutive runs with the same kind of effect are one sub-gap
                prev = found[-1][0]
                merged = MissingLink(prev.t_start, sub.t_end, prev.region_start,
                                     sub.region_end, prev.cause)
                merged_goal = goal_of(merged, goal.dims)
                if merged_goal is not None:
                    found[-1] = (merged, merged_goal)
                    continue
            found.append((sub, goal))
        for sub, goal in found:
            hints.append(
                GapHint(
                    link=sub,
                    goal=goal,
                    start=start_condition(sub, o),
                    path=_path_before(recognition, sub.t_start),
                    parent=k,
                )
            )
    return tuple(hints)
