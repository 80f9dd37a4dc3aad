r"""Guided exploration: learn the missing skill from the hints of RECOGNIZE (DESIGN.md Sec. 6).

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
from sporadic.rng import check_random_state
from sporadic.skills.wrappers import REST_MAX, FromRest, gripper_at_rest
from sporadic.world import OBS_FIELDS, Observation
from sporadic.world.perception import OBS_ALL_FIELDS

__all__ = [
    "ANGLE_FIELDS",
    "FIELD_RESOLUTION",
    "GOAL_THRESHOLD",
    "START_DIMS",
    "START_TOLERANCE",
    "ExplorationBatch",
    "ExplorationGoal",
    "GapExplorationConfig",
    "GapExplorer",
    "GapHint",
    "GapSkillFit",
    "StartCondition",
    "UnguidedExplorer",
    "exploration_goal",
    "gap_hints",
    "learn_gap_skill",
    "learn_unguided_skill",
    "moved_dimensions",
    "noise_scale",
    "own_moved_dimensions",
    "reach_start",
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


def own_moved_dimensions(
    agent: Any,
    seconds: float = 120.0,
    seed: int | np.random.Generator | None = None,
    *,
    reset: Any = None,
    threshold: float = GOAL_THRESHOLD,
) -> tuple[str, ...]:
    """Fields the imitator's own skills move, from its own runs (not from the demonstration).

    Each of the agent's skills in turn runs from a fresh start (``reset(world, rng)``,
    default ``world.reset(seed=rng)``) by :func:`sporadic.skills.execute` for at most 30 s,
    round after round, until ``seconds`` (simulated) are spent; nothing is learned. A field
    is moved when within some run its 5 %-95 % range exceeds ``threshold`` times the
    field's resolution :data:`FIELD_RESOLUTION` (its own perception is noise-free).

    Every skill is run, rather than the agent's greedy strategy followed: a strategy from a
    short life may never choose a skill where it works (measured: the paper experiment's
    imitator, 2 regions, greedily chose approach goal whenever a ball was in view, so in
    120 s its approach ball never saw a ball and ``x_b, w_b`` counted as not moved by its
    own skills).

    Returns
    -------
    tuple of str
        In :data:`~sporadic.world.OBS_FIELDS` order.
    """
    from sporadic.skills.explore import execute

    rng = check_random_state(seed)
    reset = _default_reset if reset is None else reset
    floor = np.array([FIELD_RESOLUTION[n] for n in OBS_FIELDS])
    runs: list[np.ndarray] = []
    spent = 0.0
    k = 0
    while spent < seconds:
        reset(agent.world, rng)
        skill = agent.skills[k % len(agent.skills)]
        k += 1
        ex = execute(agent.world, skill, max_time=30.0, robot=agent.robot)
        runs.append(ex.observations[:, [_IDX10[n] for n in OBS_FIELDS]])
        spent += max(ex.time, agent.dt)
    o = np.concatenate(runs)
    bounds = np.cumsum([0] + [r.shape[0] for r in runs])
    spans = [(int(a), int(b) - 1) for a, b in zip(bounds[:-1], bounds[1:], strict=True)]
    return moved_dimensions(o, spans, scale=floor, threshold=threshold)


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


# =========================================================================== exploration
@dataclass(frozen=True)
class GapExplorationConfig:
    """How the imitator explores, guided or not (the same rules for both).

    An action ``A`` is a change of the actuator values applied at every control step,
    ``command_t = I_t + A`` with ``I_t`` the measured actuator values -- exactly how a
    :class:`~sporadic.skills.LearnedSkill` with delta actions applies the action it
    computes, so that what is learned is what will be executed. It is drawn uniformly in
    ``[delta_low, delta_high]`` over all four actuators and held for a random time.
    """

    delta_low: tuple[float, float, float, float] = (-0.02, -0.06, -0.6, -0.03)
    """Lowest change per control step of (v m/s, omega rad/s, paddle, lift m): at most
    0.2 m/s^2 and 0.6 rad/s^2 of ramp for the wheels, a paddle or lift change per step
    that the servos can follow or saturate."""
    delta_high: tuple[float, float, float, float] = (0.02, 0.06, 0.6, 0.03)
    """Highest change per control step, same order."""
    hold: tuple[float, float] = (1.0, 3.0)
    """Range (s) of the time an action is held, uniform."""
    actions_per_try: int = 1
    """Actions chained in one try (later ones start from where the earlier ones left)."""
    tries_per_episode: int = 8
    """Tries before the world is reset to a new random situation."""
    rest_time: float = 0.5
    """Least seconds between tries with the gripper at rest (paddles open, lift down,
    standing), the posture the imitator's skills start from; the rest goes on until the
    gripper is there (at most :data:`REST_MAX` s)."""
    reach_time: float = 20.0
    """Simulated seconds a skill of the path may run to reach the start condition."""

    def __post_init__(self) -> None:
        lo, hi = np.asarray(self.delta_low, float), np.asarray(self.delta_high, float)
        if lo.shape != (4,) or hi.shape != (4,) or np.any(lo > hi) or not np.all(np.isfinite(lo)):
            raise ValueError(
                f"delta_low and delta_high need 4 finite values each with low <= high; got "
                f"{self.delta_low}, {self.delta_high}"
            )
        if not 0 < self.hold[0] <= self.hold[1]:
            raise ValueError(f"hold must be a range 0 < low <= high (s); got {self.hold}")
        for name in ("actions_per_try", "tries_per_episode"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"{name} must be an int >= 1; got {v!r}")
        if self.rest_time < 0 or self.reach_time <= 0:
            raise ValueError(
                f"rest_time must be >= 0 and reach_time > 0 (s); got {self.rest_time}, "
                f"{self.reach_time}"
            )


@dataclass(frozen=True)
class ExplorationBatch:
    """What one call of :meth:`GapExplorer.run` (or :meth:`UnguidedExplorer.run`) did.

    Attributes
    ----------
    traces : Traces or None
        The recorded traces (None if none was recorded).
    errors : ndarray of shape (sum(lengths),) or None
        The error of every step of ``traces`` (unguided: 1 until a delivery, then 0).
    seconds : float
        Simulated seconds spent, all of it: reaching the start, resting, acting.
    reach_seconds : float
        The part spent reaching start situations.
    n_tries, n_reached : int
        Tries, and tries in which the start condition was reached.
    """

    traces: Any
    errors: np.ndarray | None
    seconds: float
    reach_seconds: float
    n_tries: int
    n_reached: int

    @property
    def n_traces(self) -> int:
        """Number of traces recorded."""
        return 0 if self.traces is None else self.traces.n_traces


def _default_reset(world: Any, rng: np.random.Generator) -> None:
    world.reset(seed=rng)


class _Recorder:
    """Random held actions in a world, recorded as traces (the shared core of both explorers)."""

    def __init__(self, world: Any, config: GapExplorationConfig, rng: np.random.Generator,
                 robot: int) -> None:
        if not isinstance(config, GapExplorationConfig):
            raise TypeError(f"config must be a GapExplorationConfig; got {type(config).__name__}")
        self.world, self.config, self.rng, self.robot = world, config, rng, robot
        self.lo = np.asarray(config.delta_low, dtype=np.float64)
        self.hi = np.asarray(config.delta_high, dtype=np.float64)
        self.dt = float(world.config.control_dt)
        self.cmd = np.zeros((world.n_robots, 4))
        self.cmd[:, 2] = 1.0
        self.A: list[np.ndarray] = []
        self.I: list[np.ndarray] = []
        self.O: list[np.ndarray] = []
        self.deliveries: list[np.ndarray] = []

    def step(self, command: np.ndarray) -> tuple[bool, int]:
        """One control step; (ok, deliveries credited to the robot). ok False: tipped/diverged."""
        from sporadic.world import SimulationDiverged

        self.cmd[self.robot] = command
        try:
            rep = self.world.step(self.cmd)
        except SimulationDiverged:
            return False, 0
        if rep.tipped[self.robot]:
            return False, 0
        return True, sum(1 for _, r in rep.deliveries if r == self.robot)

    def rest(self, seconds: float) -> tuple[bool, int]:
        """Stand with the gripper at rest for ``seconds``, and on until it is; (ok, steps).

        The rest posture (stopped, paddles open, lift down) is held at least ``seconds``
        and at most :data:`REST_MAX` s, until the measured paddles are open and the lift is
        down (:data:`REST_PADDLE`, :data:`REST_LIFT`): the imitator's skills keep the
        gripper where they find it, so a try must not start with a raised lift.
        """
        n_min = int(round(seconds / self.dt))
        n_max = max(n_min, int(round(REST_MAX / self.dt)))
        for k in range(n_max):
            ok, _ = self.step(np.array([0.0, 0.0, 1.0, 0.0]))
            if not ok:
                return False, k + 1
            if k + 1 >= n_min:
                a = self.world.actuator_values(self.robot)
                if gripper_at_rest(a) and abs(a[0]) < 0.05:
                    return True, k + 1
        return True, n_max

    def action(self) -> tuple[bool, int]:
        """One random held action, recorded; (ok, steps). A failed trace is dropped."""
        w, i = self.world, self.robot
        A = self.rng.uniform(self.lo, self.hi)
        n = max(1, int(round(self.rng.uniform(*self.config.hold) / self.dt)))
        Is, Os, got = [w.actuator_values(i)], [w.perceive(i).full_vector()], [0]
        for k in range(n):
            ok, delivered = self.step(w.actuator_values(i) + A)
            if not ok:
                return False, k + 1
            Is.append(w.actuator_values(i))
            Os.append(w.perceive(i).full_vector())
            got.append(got[-1] + delivered)
        self.A.append(A)
        self.I.append(np.array(Is))
        self.O.append(np.array(Os))
        self.deliveries.append(np.array(got))
        return True, n

    def take(self) -> tuple[Any, np.ndarray | None]:
        """The traces recorded since the last call, and their delivery counts per step."""
        from sporadic.skills.traces import Traces
        from sporadic.world import ACTUATOR_NAMES

        if not self.A:
            return None, None
        tr = Traces.from_list(
            list(zip(self.A, self.I, self.O, strict=True)),
            act_names=ACTUATOR_NAMES, obs_names=OBS_ALL_FIELDS, action_kind="delta",
        )
        got = np.concatenate(self.deliveries)
        self.A, self.I, self.O, self.deliveries = [], [], [], []
        return tr, got


def reach_start(world: Any, path: Sequence[Any], start: StartCondition, *,
                max_time: float = 20.0, robot: int = 0,
                candidates: Sequence[Any] | None = None) -> tuple[bool, float]:
    r"""Reach a start condition with the imitator's own skills; (reached, simulated s).

    The skill of ``candidates`` (default: the path's; the experiment gives all the
    imitator's skills, since :math:`\Gamma` may have explained the demonstrator's last
    stretch before the gap by another skill) whose own error is lowest at :math:`o_a` --
    the one whose work ends where the gap began -- runs first (by
    :func:`sporadic.skills.execute`, until it ends by its own rule: its goal reached or its
    progress stalled; or ``max_time``); if
    the start condition does not hold then, the whole path runs from its first skill, that
    skill given one more run at the end, the condition checked after each. The skills run
    to their own end rather than stopping the moment the start condition holds (a start
    that holds before any skill ran, e.g. after a try that left the ball between the
    paddles, is taken as it is), because that condition is read off a noisy view of
    another robot: it says roughly where the gap began, the skill says precisely where its
    own work ends (for approach ball: the ball between the open paddles). The
    demonstrator's whole path is not replayed first: the imitator starts elsewhere, and
    another skill of the path (approach goal, where the demonstrator turned to the
    platform before it lifted) takes it away from the start (measured on the random
    starts of seeds 5 and 7: replaying the path first reached the start in 1 of 8, the
    lowest-error skill first in 8 of 8 for seed 7).

    Parameters
    ----------
    world : World
        In the situation to start from.
    path : sequence of Skill
        The skills :math:`\Gamma` explained before the gap (non-empty).
    start : StartCondition
        Where the gap began.
    max_time : float
        Simulated seconds each skill may run.
    robot : int
        The robot that runs them.
    candidates : sequence of Skill, optional
        Skills to choose the first one from.
    """
    from sporadic.skills.explore import execute

    spent = 0.0
    now = world.perceive(robot)
    if start.matches(now):
        return True, spent
    first = _closest_skill(list(path) if candidates is None else list(candidates), start, now)
    for skill in [first, *path, first] if len(path) > 1 else [first, first]:
        ex = execute(world, skill, max_time=max_time, robot=robot)
        spent += ex.time
        if ex.reason in ("tipped", "diverged"):
            return False, spent
        if start.matches(world.perceive(robot)):
            return True, spent
    return False, spent


def _closest_skill(skills: Sequence[Any], start: StartCondition, now: Any) -> Any:
    """The skill of ``skills`` with the lowest error at the start's :math:`o_a` (first if tied).

    :math:`o_a` as an :class:`~sporadic.world.Observation`: the six fields of the paper's
    ``o`` from the start condition, the charger and battery as the robot perceives them
    ``now`` (the demonstrator's are not observed).
    """
    o = start.obs
    o_a = Observation(
        x_b=float(o[0]), y_b=float(o[1]), w_b=float(o[2]), h_b=float(o[3]), d_z=float(o[4]),
        theta_z=float(o[5]), ball_in_view=bool(o[2] > 0), d_c=float(now.d_c),
        theta_c=float(now.theta_c), battery=float(now.battery),
    )
    errors = [float(sk.error(o_a)) for sk in skills]
    return skills[int(np.argmin(errors))]


class GapExplorer:
    """Guided exploration of one gap: reach its start condition, then act at random there.

    A *try*: (after the first try of an episode) rest for ``rest_time``; if the start
    condition does not hold, reach it with the path's skills (:func:`reach_start`); then
    ``actions_per_try`` random actions, each recorded
    as a trace. After ``tries_per_episode`` tries, or a failed reach, a tipped robot or a
    diverged simulation, the world is reset to a new random situation
    (``World.reset(seed=rng)``).

    Parameters
    ----------
    world : World
        Robot ``robot`` explores (the world is reset by the explorer).
    path : sequence of Skill
        The imitator's skills that lead to the start (:attr:`GapHint.path`).
    start : StartCondition
    config : GapExplorationConfig
    rng : int, Generator or None
    robot : int
    reset : callable, optional
        ``reset(world, rng)`` starts a new episode; default ``world.reset(seed=rng)``
        (random starts), e.g. :func:`sporadic.skills.explore.place_ball_in_view` for an
        imitator whose life starts with the ball in view.
    candidates : sequence of Skill, optional
        Skills :func:`reach_start` may start with (default: the path's).

    Notes
    -----
    This is an adapter over the trace format of :mod:`sporadic.skills.explore`, which
    resets the world to its own start situations in every episode and holds a command
    ``I_0 + A`` fixed; here the start is reached by skills and the action is re-applied
    to the measured actuator values at every step (see :class:`GapExplorationConfig`).
    """

    def __init__(
        self,
        world: Any,
        path: Sequence[Any],
        start: StartCondition,
        *,
        config: GapExplorationConfig | None = None,
        rng: int | np.random.Generator | None = None,
        robot: int = 0,
        reset: Any = None,
        candidates: Sequence[Any] | None = None,
    ) -> None:
        if not isinstance(start, StartCondition):
            raise TypeError(f"start must be a StartCondition; got {type(start).__name__}")
        path = list(path)
        if not path:
            raise ValueError(
                "path is empty: give the skills that lead to the start condition (GapHint.path "
                "mapped to skill objects); with no explained step before the gap, use the "
                "imitator's first skill"
            )
        self.path = path
        self.candidates = None if candidates is None else list(candidates)
        self.start = start
        self.config = GapExplorationConfig() if config is None else config
        self._rec = _Recorder(world, self.config, check_random_state(rng, "rng"), robot)
        self.world, self.robot = world, robot
        self.reset = _default_reset if reset is None else reset
        self._tries_in_episode = self.config.tries_per_episode  # forces a reset first

    def _reach(self) -> tuple[bool, float]:
        return reach_start(self.world, self.path, self.start,
                           max_time=self.config.reach_time, robot=self.robot,
                           candidates=self.candidates)

    def run(self, n_tries: int) -> ExplorationBatch:
        """Explore for ``n_tries`` tries; returns the traces and what it cost."""
        if isinstance(n_tries, bool) or not isinstance(n_tries, numbers.Integral) or n_tries < 1:
            raise ValueError(f"n_tries must be an int >= 1; got {n_tries!r}")
        rec, cfg, dt = self._rec, self.config, self._rec.dt
        seconds = reach = 0.0
        reached = 0
        for _ in range(int(n_tries)):
            if self._tries_in_episode >= cfg.tries_per_episode:
                self.reset(self.world, rec.rng)
                self._tries_in_episode = 0
            elif cfg.rest_time > 0:
                ok, n = rec.rest(cfg.rest_time)
                seconds += n * dt
                if not ok:
                    self._tries_in_episode = cfg.tries_per_episode
                    continue
            self._tries_in_episode += 1
            ok, spent = self._reach()
            seconds += spent
            reach += spent
            if not ok:
                self._tries_in_episode = cfg.tries_per_episode
                continue
            reached += 1
            for _ in range(cfg.actions_per_try):
                ok, n = rec.action()
                seconds += n * dt
                if not ok:
                    self._tries_in_episode = cfg.tries_per_episode
                    break
        traces, _ = rec.take()
        return ExplorationBatch(traces, None, seconds, reach, int(n_tries), reached)


# ============================================================================== learning
@dataclass(frozen=True)
class GapSkillFit:
    """A skill learned for a gap, with its learner (:func:`learn_gap_skill`).

    Attributes
    ----------
    skill : LearnedSkill
    learner : SkillLearner
        The fitted pipeline (kept traces, clusters, PCA, degrees).
    n_improving : int
        Traces that improved the goal's error by at least ``min_improvement``.
    """

    skill: Any
    learner: Any
    n_improving: int


def learn_gap_skill(
    traces: Any,
    goal: ExplorationGoal,
    *,
    name: str | None = None,
    errors: np.ndarray | None = None,
    situation: Sequence[str] | None = None,
    config: GapExplorationConfig | None = None,
    min_improvement: float = 0.5,
    goal_error: float = 0.1,
    patience: int = 15,
    random_state: int | np.random.Generator | None = None,
    min_traces: int = 3,
    **learner_kwargs: Any,
) -> GapSkillFit | None:
    """Learn a skill for a gap with the pipeline of Sec. 3.2 on the goal's error.

    The :class:`~sporadic.skills.SkillLearner` cuts every trace at its lowest goal error,
    drops those that improve by less than ``min_improvement`` (in goal-error units: 0.5 is
    half of the way from :math:`o_a` to :math:`o_b`), clusters with average linkage, runs PCA
    on the situation and fits the polynomials; the result is wrapped as a
    :class:`~sporadic.skills.LearnedSkill` that ends at ``goal_error`` or after
    ``patience`` steps without progress. The highest degree tried grows with the evidence:
    0 (the representatives' mean action) below 8 improving traces, 1 below 20, else 2 --
    with fewer representatives than coefficients the held-out test of Fig. 2 cannot judge
    a polynomial.

    Parameters
    ----------
    traces : Traces
        Exploration traces (perception with all fields, ``OBS_ALL_FIELDS``).
    goal : ExplorationGoal
        Its error drives the cut (unless ``errors`` are given).
    name : str, optional
        Skill name; default ``"learned_" + "_".join(goal.dims)``.
    errors : ndarray of shape (sum(lengths),), optional
        Per-step errors to cut by instead of the goal's (the unguided baseline's reward).
    situation : sequence of str, optional
        Situation columns; default all actuators and the goal's fields.
    config : GapExplorationConfig, optional
        The exploration's action ranges: the degree search stops below a held-out error of
        a quarter of each actuator's half range (default ``GapExplorationConfig()``).
    min_improvement, goal_error, patience :
        See above.
    random_state : int, Generator or None
        Seed of the held-out split.
    min_traces : int
        Improving traces needed before a skill is learned (at least 2: one is held out).
    **learner_kwargs :
        Override other :class:`~sporadic.skills.SkillLearner` arguments.

    Returns
    -------
    GapSkillFit or None
        None while fewer than ``min_traces`` traces improve enough (explore more).
    """
    from sporadic.skills.pipeline import SkillLearner, segment_argmin
    from sporadic.world import ACTUATOR_NAMES

    if not isinstance(goal, ExplorationGoal):
        raise TypeError(f"goal must be an ExplorationGoal; got {type(goal).__name__}")
    if traces is None:
        return None
    cfg = GapExplorationConfig() if config is None else config
    e = goal.error(traces.O) if errors is None else np.asarray(errors, dtype=np.float64)
    best = segment_argmin(e, traces.lengths)
    first = traces.offsets[:-1]
    n_improving = int(np.sum(e[first] - e[first + best] > min_improvement))
    if n_improving < max(2, int(min_traces)):
        return None
    half = 0.5 * (np.asarray(cfg.delta_high) - np.asarray(cfg.delta_low))
    # a polynomial needs more representatives than coefficients to be tested on held-out
    # ones: with a handful of good traces only their mean (degree 0) is supported
    max_degree = 0 if n_improving < 8 else (1 if n_improving < 20 else 2)
    kwargs: dict[str, Any] = {
        "variance": 0.95,
        "error_threshold": np.maximum(0.25 * half, 1e-6).tolist(),
        "max_degree": max_degree,
        "cluster_threshold": 0.5,
        "situation": tuple(situation) if situation is not None else (*ACTUATOR_NAMES, *goal.dims),
        "min_improvement": float(min_improvement),
        "random_state": random_state,
    }
    kwargs.update(learner_kwargs)
    learner = SkillLearner(**kwargs)
    try:
        learner.fit(traces, e)
    except ValueError:
        return None
    skill = learner.to_skill(
        name or "learned_" + "_".join(goal.dims), goal, goal_error=goal_error,
        patience=patience, error_name=goal.name,
    )
    return GapSkillFit(FromRest(skill), learner, n_improving)


# ================================================================ the unguided baseline
def _no_goal_error(obs: Any) -> Any:
    """Error of a skill learned without a goal: constant 1 (nothing to see in ``o``)."""
    if isinstance(obs, Observation):
        return 1.0
    a = np.asarray(obs, dtype=np.float64)
    return np.ones(a.shape[:-1]) if a.ndim > 1 else 1.0


class UnguidedExplorer:
    """The baseline: the same explorer without hints.

    A *try*: follow the imitator's own strategy (greedy skill choices, each skill run by
    :func:`sporadic.skills.execute`) for a random time drawn uniformly from
    ``follow_time``, so that tries start from random situations along its own strategy's
    trajectories; then ``actions_per_try`` random actions over all actuators, recorded
    as traces, exactly as :class:`GapExplorer` does. Resting between tries, episodes of
    ``tries_per_episode`` tries and world resets follow the same rules. The only signal
    is the task drive's: a trace is "improving" only if a ball was delivered onto the
    platform during it (:attr:`ExplorationBatch.errors` is 1 before and 0 after a delivery).

    Parameters
    ----------
    agent : Agent
        The imitator (its world, skills and strategy; only its choices are used).
    config : GapExplorationConfig
    rng : int, Generator or None
    follow_time : (float, float)
        Range (s) of the time the strategy is followed before a try.
    reset : callable, optional
        ``reset(world, rng)`` starts a new episode (see :class:`GapExplorer`).
    """

    def __init__(
        self,
        agent: Any,
        *,
        config: GapExplorationConfig | None = None,
        rng: int | np.random.Generator | None = None,
        follow_time: tuple[float, float] = (0.0, 30.0),
        reset: Any = None,
    ) -> None:
        self.agent = agent
        self.reset = _default_reset if reset is None else reset
        self.config = GapExplorationConfig() if config is None else config
        if not 0 <= follow_time[0] <= follow_time[1]:
            raise ValueError(
                f"follow_time must be a range 0 <= low <= high (s); got {follow_time}"
            )
        self.follow_time = follow_time
        self._rec = _Recorder(agent.world, self.config, check_random_state(rng, "rng"), agent.robot)
        self._tries_in_episode = self.config.tries_per_episode

    def _follow(self, seconds: float) -> tuple[bool, float]:
        from sporadic.skills.explore import execute

        ag, spent = self.agent, 0.0
        while spent < seconds - 1e-9:
            b, _ = ag.choose(explore=False)
            ex = execute(ag.world, ag.skills[b], max_time=seconds - spent, robot=ag.robot)
            spent += max(ex.time, ag.dt)
            if ex.reason in ("tipped", "diverged"):
                return False, spent
        return True, spent

    def run(self, n_tries: int) -> ExplorationBatch:
        """Explore for ``n_tries`` tries; returns the traces, their reward errors and the cost."""
        if isinstance(n_tries, bool) or not isinstance(n_tries, numbers.Integral) or n_tries < 1:
            raise ValueError(f"n_tries must be an int >= 1; got {n_tries!r}")
        rec, cfg, dt = self._rec, self.config, self._rec.dt
        seconds = reach = 0.0
        for _ in range(int(n_tries)):
            if self._tries_in_episode >= cfg.tries_per_episode:
                self.reset(self.agent.world, rec.rng)
                self._tries_in_episode = 0
            elif cfg.rest_time > 0:
                ok, n = rec.rest(cfg.rest_time)
                seconds += n * dt
                if not ok:
                    self._tries_in_episode = cfg.tries_per_episode
                    continue
            self._tries_in_episode += 1
            ok, spent = self._follow(float(rec.rng.uniform(*self.follow_time)))
            seconds += spent
            reach += spent
            if not ok:
                self._tries_in_episode = cfg.tries_per_episode
                continue
            for _ in range(cfg.actions_per_try):
                ok, n = rec.action()
                seconds += n * dt
                if not ok:
                    self._tries_in_episode = cfg.tries_per_episode
                    break
        traces, got = rec.take()
        errors = None if got is None else np.where(got > 0, 0.0, 1.0)
        return ExplorationBatch(traces, errors, seconds, reach, int(n_tries), int(n_tries))


def learn_unguided_skill(
    traces: Any,
    errors: np.ndarray,
    *,
    name: str = "learned_task",
    config: GapExplorationConfig | None = None,
    random_state: int | np.random.Generator | None = None,
) -> GapSkillFit | None:
    """The unguided learner's skill: the pipeline on the task reward (:class:`UnguidedExplorer`).

    The situation is every actuator and every field of the paper's o; a trace counts as
    improving when a delivery happened during it. Returns None while fewer than two did.
    """
    from sporadic.world import ACTUATOR_NAMES

    if traces is None:
        return None
    fit = learn_gap_skill(
        traces,
        _UNGUIDED_GOAL,
        name=name,
        errors=errors,
        situation=(*ACTUATOR_NAMES, *OBS_FIELDS),
        config=config,
        min_improvement=0.5,
        random_state=random_state,
        min_traces=2,
    )
    if fit is None:
        return None
    skill = fit.learner.to_skill(name, _no_goal_error, goal_error=None, patience=10,
                                 error_name="task_reward")
    return GapSkillFit(FromRest(skill), fit.learner, fit.n_improving)


_UNGUIDED_GOAL = ExplorationGoal(
    dims=("h_b",), target=np.zeros(1), origin=np.ones(1), span=np.ones(1),
    change=np.zeros(len(OBS_FIELDS)), scale=np.ones(len(OBS_FIELDS)),
)
