"""The arena's geometry and its named queries (the dm_control "physics helper" style).

An :class:`Arena` is the walled square field, the platform (the target zone: a square box
standing on the floor) and the charging spot. It is part of every experiment's
configuration (:attr:`sporadic.world.WorldConfig.arena`); everything that asks where the
platform is, how far a point is from it, whether a line crosses it or whether it hides
something asks an Arena, never a module constant.

Coordinates are the world's: x, y on the floor (m), the field centred at the origin.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sporadic.world._mjcf import (
    CAMERA_POS,
    CHARGER_CENTER,
    CHARGER_RADIUS,
    FIELD_SIZE,
    PLATFORM_CENTER,
    PLATFORM_HEIGHT,
    PLATFORM_SIZE,
)

__all__ = [
    "CHARGER_CENTER",
    "CHARGER_RADIUS",
    "FIELD_SIZE",
    "PLATFORM_CENTER",
    "PLATFORM_HEIGHT",
    "PLATFORM_SIZE",
    "Arena",
    "platform_occludes",
    "platform_occludes_many",
    "segment_samples_in_square",
]


@dataclass(frozen=True)
class Arena:
    """Field, platform and charger of a world (defaults: the paper's arena).

    Examples
    --------
    >>> a = Arena(platform_center=(0.0, 0.0))
    >>> a.platform_gap([2.5, 0.0]), a.segment_crosses_platform([-2, 0.2], [2, 0.2])
    (2.0, True)
    """

    field_size: float = FIELD_SIZE
    """Side of the square walled field (m); 10 m gives the paper's 100 m^2."""
    platform_center: tuple[float, float] = PLATFORM_CENTER
    """Centre (x, y) of the platform, the target zone (m)."""
    platform_size: float = PLATFORM_SIZE
    """Side of the square platform (m)."""
    platform_height: float = PLATFORM_HEIGHT
    """Height of the platform's top (m)."""
    charger_center: tuple[float, float] = CHARGER_CENTER
    """Centre (x, y) of the charging spot (m)."""
    charger_radius: float = CHARGER_RADIUS
    """Radius of the charging spot (m)."""

    def __post_init__(self) -> None:
        for name in ("platform_center", "charger_center"):
            v = tuple(float(c) for c in getattr(self, name))
            if len(v) != 2 or not all(math.isfinite(c) for c in v):
                raise ValueError(f"{name} must be two finite numbers (x, y) in m; got {v}")
            object.__setattr__(self, name, v)
        for name in ("field_size", "platform_size", "platform_height", "charger_radius"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a finite number > 0 (m); got {v!r}")
        half = 0.5 * self.field_size
        for name, (x, y), r in (
            ("platform", self.platform_center, 0.5 * self.platform_size),
            ("charger", self.charger_center, self.charger_radius),
        ):
            if max(abs(x), abs(y)) + r > half:
                raise ValueError(
                    f"the {name} (centre ({x}, {y}), half extent {r} m) must lie inside the"
                    f" field (|x|, |y| <= {half} m)"
                )

    # ------------------------------------------------------------------ the platform
    def platform_gap(self, xy) -> float:
        """Distance (m) from a floor point (x, y) to the platform's footprint; 0 inside."""
        q = np.abs(np.asarray(xy, dtype=float) - self.platform_center) - 0.5 * self.platform_size
        return float(np.hypot(max(q[0], 0.0), max(q[1], 0.0)))

    def platform_gaps(self, xy: np.ndarray) -> np.ndarray:
        """:meth:`platform_gap` of points of shape (N, 2), shape (N,)."""
        q = np.maximum(
            np.abs(np.asarray(xy, dtype=float) - self.platform_center) - 0.5 * self.platform_size,
            0.0,
        )
        return np.hypot(q[:, 0], q[:, 1])

    def segment_crosses_platform(self, p, q, margin: float = 0.0) -> bool:
        """Whether the floor segment p-q meets the platform's open square grown by ``margin``.

        Exact (slab test on the two axes).
        """
        p = np.asarray(p, dtype=float)
        d = np.asarray(q, dtype=float) - p
        c = self.platform_center
        half = 0.5 * self.platform_size + margin
        t0, t1 = 0.0, 1.0
        for k in range(2):
            lo, hi = c[k] - half, c[k] + half
            if abs(d[k]) < 1e-12:
                if not lo < p[k] < hi:
                    return False
                continue
            ta, tb = (lo - p[k]) / d[k], (hi - p[k]) / d[k]
            t0, t1 = max(t0, min(ta, tb)), min(t1, max(ta, tb))
        return bool(t0 < t1)

    def path_samples_cross_platform(self, p, q, margin: float = 0.0) -> bool:
        """:func:`segment_samples_in_square` on the platform's square grown by ``margin``."""
        half = 0.5 * self.platform_size + margin
        return segment_samples_in_square(
            np.asarray(p, dtype=float), np.asarray(q, dtype=float),
            np.asarray(self.platform_center, dtype=float), half,
        )

    def platform_occludes(self, start, targets: np.ndarray) -> np.ndarray:
        """Whether the platform box hides each target from ``start``: :func:`platform_occludes`."""
        return platform_occludes(
            start, targets, self.platform_center, self.platform_size, self.platform_height
        )

    def sight_clear(self, frm, to, z: float) -> bool:
        """Whether a camera over floor point ``frm`` sees ``to`` at height ``z`` past the platform.

        The platform is the only obstacle considered.
        """
        cam = np.array([frm[0], frm[1], CAMERA_POS[2]])
        return not bool(self.platform_occludes(cam, np.array([[to[0], to[1], z]]))[0])

    # ------------------------------------------------------------------ the field
    def inside_field(self, xy, margin: float = 0.0) -> bool:
        """Whether a floor point is at least ``margin`` (m) inside the walls."""
        return bool(np.all(np.abs(np.asarray(xy, dtype=float)) <= 0.5 * self.field_size - margin))

    def on_charger(self, xy) -> bool:
        """Whether a floor point is on the charging spot."""
        c = self.charger_center
        return math.hypot(float(xy[0]) - c[0], float(xy[1]) - c[1]) <= self.charger_radius


def segment_samples_in_square(p: np.ndarray, q: np.ndarray, c: np.ndarray, half: float) -> bool:
    """Whether one of 41 evenly spaced points of the segment p-q lies in an open square.

    The square has centre ``c`` and half side ``half``. The handcrafted skills plan their
    detours round the platform with this sampled test (it misses a corner clipped between
    two samples); their recorded demonstrations were measured with it, so it is kept beside
    the exact :meth:`Arena.segment_crosses_platform`.
    """
    t = np.linspace(0.0, 1.0, 41)[:, None]
    pts = p[None, :] + t * (q - p)[None, :]
    return bool(np.any(np.all(np.abs(pts - c[None, :]) < half, axis=1)))


def platform_occludes(
    cam_pos: np.ndarray,
    targets: np.ndarray,
    platform_center: tuple[float, float] | np.ndarray,
    platform_size: float,
    platform_height: float,
) -> np.ndarray:
    """Whether the segment from ``cam_pos`` to each target crosses the platform box.

    The platform is the axis-aligned box ``|x - cx|, |y - cy| <= size / 2``,
    ``0 <= z <= height`` (slab test).

    Parameters
    ----------
    cam_pos : array-like of shape (3,)
        Start of the line of sight (the camera).
    targets : ndarray of shape (N, 3)
        Its ends (ball centres).
    platform_center : (2,)
        Centre (x, y) of the platform.
    platform_size : float
        Side of the square platform (m).
    platform_height : float
        Height of its top (m).

    Returns
    -------
    ndarray of shape (N,), dtype bool

    Examples
    --------
    >>> platform_occludes([0.0, 0.0, 0.27], np.array([[3.0, 0.0, 0.11], [0.0, 3.0, 0.11]]),
    ...                   (1.5, 0.0), 1.0, 0.3).tolist()
    [True, False]
    """
    p = np.asarray(cam_pos, dtype=float).reshape(3)
    q = np.asarray(targets, dtype=float).reshape(-1, 3)
    return platform_occludes_many(
        p[None, :], q[None], platform_center, platform_size, platform_height
    )[0]


def platform_occludes_many(p, q, platform_center, platform_size, platform_height):
    """:func:`platform_occludes` for many cameras at once: p (F, 3), q (F, N, 3) -> (F, N)."""
    h = 0.5 * float(platform_size)
    lo = np.array([platform_center[0] - h, platform_center[1] - h, 0.0])
    hi = np.array([platform_center[0] + h, platform_center[1] + h, float(platform_height)])
    p = p[:, None, :]
    d = q - p
    par = np.abs(d) < 1e-12
    inside = (p >= lo) & (p <= hi)
    with np.errstate(divide="ignore", invalid="ignore"):
        a = (lo - p) / d
        b = (hi - p) / d
    near = np.where(par, -np.inf, np.minimum(a, b))
    far = np.where(par, np.inf, np.maximum(a, b))
    t0 = np.maximum(near.max(axis=-1), 0.0)
    t1 = np.minimum(far.min(axis=-1), 1.0)
    hit = (~par | inside).all(axis=-1)
    return hit & (t0 <= t1)
