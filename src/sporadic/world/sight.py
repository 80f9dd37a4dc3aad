"""Who sees whom: line of sight between robots, one pair or all pairs at once.

Robot ``i`` sees robot ``j`` when the centre of mass of ``j``'s body is

* within ``max_range`` (m, horizontal distance) of ``i``'s camera,
* within +-``fov``/2 of ``i``'s heading (horizontal bearing), and
* not occluded: the segment from ``i``'s camera to that point crosses no geom but ``i``'s
  own and ``j``'s (walls, the platform, balls and third robots occlude; ``mujoco.mj_ray``).

:func:`sight_matrix` answers this for every ordered pair of robots in one call: the range
and bearing tests for all n (n - 1) pairs are one array expression, and only the pairs
that pass them cost a ray. The society checks every pair every control step
(``benchmarks/world_speed.py`` measures the cost at 10 and 20 robots).
"""

from __future__ import annotations

import mujoco
import numpy as np

from sporadic.world.perception import wrap_angle

__all__ = ["segment_clear", "sight_matrix"]


def segment_clear(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    start: np.ndarray,
    end: np.ndarray,
    own_root: int,
    target_root: int = -1,
) -> bool:
    """Whether the segment ``start -> end`` meets no geom but ``own_root``'s and ``target_root``'s.

    Parameters
    ----------
    model : mujoco.MjModel
        The world's model.
    data : mujoco.MjData
        Its data, kinematics up to date.
    start, end : ndarray of shape (3,)
        The segment's ends (m).
    own_root : int
        Root body of the looking robot; its geoms never block. The root body itself is
        excluded from the ray, its child bodies (paddles, lift, wheels) are stepped past.
    target_root : int
        Root body whose geoms end the test as "clear" (the seen robot); -1 for none.

    Returns
    -------
    bool
    """
    return _walk(model, data, np.array(start, dtype=float), np.asarray(end, dtype=float),
                 own_root, target_root, model.body_rootid[model.geom_bodyid].tolist())


def _walk(model, data, pnt, end, own_root, target_root, geom_root, first=None) -> bool:
    """:func:`segment_clear`'s loop; ``first``: (dist, geom) of its first ray if known."""
    geomid = np.zeros(1, dtype=np.int32)
    # each own geom on the way costs two hits (entering, leaving)
    for _ in range(2 * int(model.ngeom) + 1):
        vec = end - pnt
        if first is None:
            dist = mujoco.mj_ray(model, data, pnt, vec, None, 1, own_root, geomid)
            g = int(geomid[0])
        else:
            (dist, g), first = first, None
        if g < 0 or dist < 0 or dist >= 1.0:
            return True
        root = geom_root[g]
        if root == target_root:
            return True
        if root != own_root:
            return False
        pnt = pnt + vec * (dist + 1e-6)
    return False


def sight_matrix(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    cameras: np.ndarray,
    bodies: np.ndarray,
    yaws: np.ndarray,
    *,
    fov: float,
    max_range: float,
    occlusion: bool = True,
    observers: np.ndarray | None = None,
) -> np.ndarray:
    """Which robots each robot sees (see the module docstring).

    Parameters
    ----------
    model : mujoco.MjModel
        The world's model.
    data : mujoco.MjData
        Its data, kinematics and cameras up to date.
    cameras : ndarray of shape (n,) of int
        Camera id of each robot.
    bodies : ndarray of shape (n,) of int
        Root body id of each robot.
    yaws : ndarray of shape (n,)
        Heading (rad) of each robot.
    fov : float
        Horizontal field of view (rad).
    max_range : float
        Farthest horizontal distance (m) at which a robot is seen.
    occlusion : bool
        Whether to test occlusion with rays.
    observers : ndarray of int or None
        Rows to compute (robot indices); None: every robot.

    Returns
    -------
    ndarray of shape (len(observers), n) of bool
        ``out[k, j]``: robot ``observers[k]`` sees robot ``j`` (never itself).
    """
    n = len(bodies)
    obs = np.arange(n) if observers is None else np.asarray(observers, dtype=int)
    cam = data.cam_xpos[cameras[obs]]
    tgt = data.xipos[bodies]
    dx = tgt[None, :, 0] - cam[:, None, 0]
    dy = tgt[None, :, 1] - cam[:, None, 1]
    bearing = wrap_angle(np.arctan2(dy, dx) - np.asarray(yaws, dtype=float)[obs, None])
    seen = (np.hypot(dx, dy) <= max_range) & (np.abs(bearing) <= 0.5 * fov)
    seen[np.arange(len(obs)), obs] = False
    if occlusion:
        for k in np.flatnonzero(seen.any(axis=1)).tolist():
            seen[k] = _clear_from(model, data, cam[k], tgt, int(bodies[obs[k]]), bodies, seen[k])
    return seen


def _clear_from(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    start: np.ndarray,
    targets: np.ndarray,
    own_root: int,
    roots: np.ndarray,
    candidates: np.ndarray,
) -> np.ndarray:
    """:func:`segment_clear` from one start to several targets: one ``mj_multiRay`` call.

    ``mj_multiRay`` gives every ray the answer of ``mj_ray`` (same geom, same distance);
    only a ray whose first hit is one of the looker's own child geoms (a raised paddle)
    needs :func:`segment_clear`'s step past it.
    """
    idx = np.flatnonzero(candidates)
    vec = targets[idx] - start
    geomid = np.zeros(idx.size, dtype=np.int32)
    dist = np.zeros(idx.size)
    mujoco.mj_multiRay(
        model, data, start, vec.ravel(), None, 1, own_root, geomid, dist, None, idx.size, _FAR
    )
    geom_root = model.body_rootid[model.geom_bodyid]
    hit_root = geom_root[np.maximum(geomid, 0)]
    tgt_root = roots[idx]
    clear = (geomid < 0) | (dist < 0) | (dist >= 1.0) | (hit_root == tgt_root)
    out = np.zeros(candidates.shape, dtype=bool)
    out[idx] = clear
    own = np.flatnonzero(~clear & (hit_root == own_root)).tolist()
    if own:
        roots_list = geom_root.tolist()
        for k in own:
            out[idx[k]] = _walk(model, data, np.array(start, dtype=float), targets[idx[k]],
                                own_root, int(tgt_root[k]), roots_list,
                                first=(float(dist[k]), int(geomid[k])))
    return out


_FAR = 1e9
"""Cutoff (m) for ``mj_multiRay``: none (the range test came before)."""
