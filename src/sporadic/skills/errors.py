"""Error functions e(o) over the robot's perception (Sec. 3.2, Eq. 1).

Each function accepts an :class:`~sporadic.world.Observation` (returns a float) or an array
of observations (returns an array of the leading shape): ``(..., 6)`` in
:data:`~sporadic.world.OBS_FIELDS` order, or ``(..., 10)`` in
:data:`~sporadic.world.perception.OBS_ALL_FIELDS` order (:meth:`Observation.full_vector`).
The charger error needs ``d_c`` and ``theta_c`` and so the 10-column form. They are pure
and vectorised, so the recognition engine can evaluate whole episodes at once.

No ball in view is encoded, as the World API fixes it, by ``x_b = y_b = w_b = 0``; a
visible ball always has ``w_b > 0``, so ``w_b <= 0`` means "not in view" here.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial

import numpy as np

from sporadic.world import (
    CHASSIS_FRONT,
    OBS_FIELDS,
    PLATFORM_HEIGHT,
    PLATFORM_SIZE,
    Arena,
    Observation,
)
from sporadic.world.perception import OBS_ALL_FIELDS, grip_image_target, wrap_angle

GRIP_TARGET = tuple(float(v) for v in grip_image_target())
"""(x_b, y_b, w_b) of a ball on the floor at the grip point: the goal of approach ball.
The camera looks down over the gripper, so this is centred horizontally but below the
image centre: it is the "middle" of the paper's Eq. 1 on our robot."""

BALL_NOT_IN_VIEW_ERROR = 2.0
"""Approach-ball error when no ball is in view: above any in-view value (at most about
1.93: image corner plus the whole missing width)."""

LIFT_CLEARANCE = 0.08
"""How far (m) the ball's bottom must be above the platform's top for the lift goal."""
LIFT_TARGET = PLATFORM_HEIGHT + LIFT_CLEARANCE
"""Default lift goal for h_b (m): 0.38 for the 0.3 m platform."""

GOAL_DISTANCE = 0.5 * PLATFORM_SIZE + CHASSIS_FRONT + 0.05
"""Distance (m) of the robot from the platform centre at which a held ball is over the
platform (bumper at the edge when head-on, plus a margin)."""
GOAL_BEARING_WEIGHT = 0.5
"""Metres of approach-goal error per radian of platform bearing."""
NOT_HELD_PENALTY = 1.0
"""Approach-goal error added when no ball is up at the gripper (h_b below half the
platform height)."""

CHARGER_OK = 0.2
"""Distance (m) from the charger centre within which the approach-charger error is 0 (the
charging spot has a 0.4 m radius)."""
CHARGER_BEARING_WEIGHT = 0.2
"""Metres of approach-charger error per radian of charger bearing (faded out near it)."""

_IDX6 = {name: k for k, name in enumerate(OBS_FIELDS)}
_IDX10 = {name: k for k, name in enumerate(OBS_ALL_FIELDS)}


def _fields(obs, names: tuple[str, ...]):
    """Return (arrays..., scalar) for the named fields of an Observation or an array."""
    if isinstance(obs, Observation):
        return tuple(np.float64(getattr(obs, n)) for n in names), True
    a = np.asarray(obs, dtype=float)
    if a.ndim == 0 or a.shape[-1] not in (6, 10, 10 + len(WAY_FIELDS)):
        raise ValueError(
            "obs must be an Observation or an array of shape (..., 6) in OBS_FIELDS order or"
            f" (..., 10) in OBS_ALL_FIELDS order (optionally followed by {WAY_FIELDS}); got"
            f" shape {a.shape}"
        )
    idx = _IDX6 if a.shape[-1] == 6 else _IDX10
    missing = [n for n in names if n not in idx]
    if missing:
        raise ValueError(
            f"this error needs {missing}, which only the 10-column form (Observation."
            f"full_vector) has; got shape {a.shape}"
        )
    return tuple(a[..., idx[n]] for n in names), False


def _out(x, scalar: bool):
    return float(x) if scalar else np.asarray(x, dtype=float)


def approach_ball_error(obs, *, target: tuple[float, float, float] = GRIP_TARGET):
    """Eq. 1: ``e = sqrt(d^2 + dr^2)``.

    ``d`` is the ball's image distance from where a grippable ball appears
    (``target[:2]``), ``dr = max(0, target[2] - w_b)`` the missing width. No ball in view:
    :data:`BALL_NOT_IN_VIEW_ERROR`.

    Parameters
    ----------
    obs : Observation or ndarray of shape (..., 6) or (..., 10)
        One observation or many.
    target : (x, y, w)
        Goal in image coordinates; default :data:`GRIP_TARGET`.

    Returns
    -------
    float or ndarray of shape (...)

    Examples
    --------
    >>> import numpy as np
    >>> x, y, w = GRIP_TARGET
    >>> approach_ball_error(np.array([[x, y, w, 0, 3, 0], [0.3, y, w - 0.4, 0, 3, 0],
    ...                               [0, 0, 0, 0, 3, 0]])).round(3).tolist()
    [0.0, 0.5, 2.0]
    """
    (xb, yb, wb), scalar = _fields(obs, ("x_b", "y_b", "w_b"))
    d2 = (xb - target[0]) ** 2 + (yb - target[1]) ** 2
    dr = np.maximum(0.0, target[2] - wb)
    e = np.where(wb > 0.0, np.sqrt(d2 + dr * dr), BALL_NOT_IN_VIEW_ERROR)
    return _out(e, scalar)


def lift_error(obs, *, target: float = LIFT_TARGET):
    """Lift: ``e = |h_b - target|``, the ball's height off its goal above the platform.

    Examples
    --------
    >>> import numpy as np
    >>> lift_error(np.array([[0, 0, 0, 0.0, 1, 0], [0, 0, 0, 0.38, 1, 0]])).round(2).tolist()
    [0.38, 0.0]
    """
    (hb,), scalar = _fields(obs, ("h_b",))
    return _out(np.abs(hb - target), scalar)


def approach_goal_error(
    obs,
    *,
    goal_distance: float = GOAL_DISTANCE,
    platform_height: float = PLATFORM_HEIGHT,
):
    """Approach goal with a held ball.

    ``e = sqrt(max(0, d_z - goal_distance)^2 + (k theta_z)^2) + P [h_b < platform_height / 2]``
    with ``k`` = :data:`GOAL_BEARING_WEIGHT` and ``P`` = :data:`NOT_HELD_PENALTY`: far or
    facing away is bad, and without a ball up at the gripper the goal is not served.

    Examples
    --------
    >>> import numpy as np
    >>> o = np.array([[0, 0, 0, 0.39, GOAL_DISTANCE + 3, 0], [0, 0, 0, 0.39, 0.5, 0.2],
    ...               [0, 0, 0, 0.0, 0.5, 0.0]])
    >>> approach_goal_error(o).round(3).tolist()
    [3.0, 0.1, 1.0]
    """
    (hb, dz, tz), scalar = _fields(obs, ("h_b", "d_z", "theta_z"))
    far = np.maximum(0.0, dz - goal_distance)
    e = np.sqrt(far * far + (GOAL_BEARING_WEIGHT * tz) ** 2)
    e = e + NOT_HELD_PENALTY * (hb < 0.5 * platform_height)
    return _out(e, scalar)


def approach_charger_error(obs, *, ok_radius: float = CHARGER_OK):
    """Approach charger: ``e = max(0, d_c - ok) + k |theta_c| min(1, d_c)``.

    ``k`` = :data:`CHARGER_BEARING_WEIGHT`; the bearing term fades out on the spot, where
    the bearing of its centre is meaningless.

    Examples
    --------
    >>> import numpy as np
    >>> o = np.zeros((2, 10)); o[:, 7] = [2.2, 0.1]; o[:, 8] = [0.0, 3.0]
    >>> approach_charger_error(o).round(3).tolist()
    [2.0, 0.06]
    """
    (dc, tc), scalar = _fields(obs, ("d_c", "theta_c"))
    return _out(_charger_error(dc, tc, ok_radius), scalar)


def _charger_error(d, theta, ok_radius: float):
    """``max(0, d - ok) + k |theta| min(1, d)`` over a distance and a bearing."""
    return np.maximum(0.0, d - ok_radius) + CHARGER_BEARING_WEIGHT * np.abs(theta) * np.minimum(
        1.0, d
    )


WAY_CLEARANCE = 0.5 * PLATFORM_SIZE * float(np.sqrt(2.0)) + 0.35
"""Radius (m) of the disc round the platform's centre that the way to the charger keeps
out of: half the platform's diagonal (0.71 m) plus the reach of the chassis round its axle
centre (0.36 m at the rear corners), so that a robot on that way passes the platform's
corners."""

WAY_FIELDS = ("d_w", "theta_w")
"""Derived columns of the way to the charger round the platform (:func:`way_to_charger`),
appended to the 10 observation fields where a learned skill's situation uses them."""


def way_to_charger(obs, *, clearance: float = WAY_CLEARANCE):
    """Length and first bearing of the shortest way to the charger round the platform.

    A map feature computed from the two landmarks the robot perceives, in its own frame:
    the platform's centre ``P = d_z (cos theta_z, sin theta_z)`` is the centre of a disc of
    radius ``clearance`` the way must not enter, the charger is at ``C = d_c (cos theta_c,
    sin theta_c)``. If the straight segment to ``C`` keeps out of the disc, the way is that
    segment: ``d_w = d_c``, ``theta_w = theta_c``. Otherwise it is the shortest path round
    the disc (tangent, arc, tangent) on the side ``C`` lies on: ``d_w`` its length and
    ``theta_w`` the bearing of the first tangent, ``theta_z +- asin(clearance / d_z)``. A
    robot inside the disc heads out of it on that side, ``theta_z +- (pi - asin(d_z /
    clearance))`` (straight away from the centre at the centre, along the boundary on it),
    and its way is longer by the depth ``clearance - d_z``.

    Parameters
    ----------
    obs : Observation or ndarray of shape (..., 10)
        The 10-column form (:meth:`Observation.full_vector`).
    clearance : float
        Radius (m) of the disc; default :data:`WAY_CLEARANCE`.

    Returns
    -------
    (d_w, theta_w) : floats, or arrays of the leading shape

    Examples
    --------
    >>> import numpy as np
    >>> o = np.zeros((2, 10))
    >>> o[:, 4] = 2.0; o[:, 5] = [0.0, np.pi / 2]        # platform ahead / to the left
    >>> o[:, 7] = 5.0                                     # charger 5 m ahead
    >>> d, t = way_to_charger(o, clearance=1.0)
    >>> d.round(3).tolist(), t.round(3).tolist()
    ([5.424, 5.0], [0.524, 0.0])
    """
    (dz, tz, dc, tc), scalar = _fields(obs, ("d_z", "theta_z", "d_c", "theta_c"))
    r = float(clearance)
    px, py = dz * np.cos(tz), dz * np.sin(tz)
    cx, cy = dc * np.cos(tc), dc * np.sin(tc)
    t = np.clip((px * cx + py * cy) / np.maximum(dc * dc, 1e-12), 0.0, 1.0)
    blocked = np.hypot(px - t * cx, py - t * cy) < r
    side = np.where(px * cy - py * cx >= 0.0, 1.0, -1.0)  # C left of the line to P: pass left
    a = np.maximum(dz, r)  # inside the disc: as if on its boundary
    pc = np.maximum(np.hypot(cx - px, cy - py), r)
    # angle at P between the robot and the charger, minus the two tangent angles: the arc
    cos_p = ((-px) * (cx - px) + (-py) * (cy - py)) / np.maximum(dz * pc, 1e-12)
    arc = np.maximum(
        np.arccos(np.clip(cos_p, -1.0, 1.0)) - np.arccos(r / a) - np.arccos(r / pc), 0.0
    )
    round_len = np.sqrt(a * a - r * r) + r * arc + np.sqrt(pc * pc - r * r) + (a - dz)
    offset = np.where(
        dz >= r, np.arcsin(np.clip(r / a, 0.0, 1.0)), np.pi - np.arcsin(np.clip(dz / r, 0.0, 1.0))
    )
    round_bearing = wrap_angle(tz + side * offset)
    d_w = np.where(blocked, round_len, dc)
    theta_w = np.where(blocked, round_bearing, tc)
    return _out(d_w, scalar), _out(theta_w, scalar)


def way_columns(rows: np.ndarray) -> np.ndarray:
    """The :data:`WAY_FIELDS` columns of 10-column observation rows, shape (..., 2)."""
    d_w, theta_w = way_to_charger(np.asarray(rows, dtype=float))
    return np.stack([d_w, theta_w], axis=-1)


def approach_charger_way_error(obs, *, ok_radius: float = CHARGER_OK):
    """Approach charger round the platform: :func:`approach_charger_error` over the way.

    ``e = max(0, d_w - ok) + k |theta_w| min(1, d_w)`` with ``d_w, theta_w`` from
    :func:`way_to_charger`: the same as :func:`approach_charger_error` wherever the
    platform is not in the way.

    Examples
    --------
    >>> import numpy as np
    >>> o = np.zeros((2, 10)); o[:, 4] = 9.0; o[:, 7] = [2.2, 0.1]; o[:, 8] = [0.0, 3.0]
    >>> bool(np.all(approach_charger_way_error(o) == approach_charger_error(o)))
    True
    """
    d_w, theta_w = way_to_charger(obs)
    return _out(_charger_error(d_w, theta_w, ok_radius), isinstance(obs, Observation))


ERROR_FUNCTIONS = {
    "approach_ball": approach_ball_error,
    "lift_ball": lift_error,
    "approach_goal": approach_goal_error,
    "approach_charger": approach_charger_error,
}
"""Error function of each skill, by skill name (the default arena's)."""


def goal_distance(platform_size: float) -> float:
    """:data:`GOAL_DISTANCE` of a platform of side ``platform_size`` (m)."""
    return 0.5 * platform_size + CHASSIS_FRONT + 0.05


def arena_errors(arena: Arena | None = None) -> dict[str, Callable]:
    """:data:`ERROR_FUNCTIONS` for the platform of ``arena``.

    The approach-goal error takes its goal distance from the platform's size and its
    held-ball test from its height, the lift error its target from the height; the other
    errors do not depend on the arena. For the default arena (or None) these are the very
    functions of :data:`ERROR_FUNCTIONS`.

    Examples
    --------
    >>> arena_errors()["approach_goal"] is approach_goal_error
    True
    >>> e = arena_errors(Arena(platform_height=0.2))["lift_ball"]
    >>> round(float(e(np.array([[0, 0, 0, 0.28, 1, 0]]))[0]), 6)
    0.0
    """
    if arena is None or (
        arena.platform_size == PLATFORM_SIZE and arena.platform_height == PLATFORM_HEIGHT
    ):
        return dict(ERROR_FUNCTIONS)
    return {
        "approach_ball": approach_ball_error,
        "lift_ball": partial(lift_error, target=arena.platform_height + LIFT_CLEARANCE),
        "approach_goal": partial(
            approach_goal_error,
            goal_distance=goal_distance(arena.platform_size),
            platform_height=arena.platform_height,
        ),
        "approach_charger": approach_charger_error,
    }
