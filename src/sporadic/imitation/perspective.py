r"""The perspective transform (Alg. 1, line 1): another robot's episode seen through one's own eyes.

The imitator observes the demonstrator from outside (:class:`~sporadic.world.ObservedEpisode`):
its pose, the balls' positions and its well-being, with noise and with gaps where it was out
of sight. RECOGNIZE needs the *subjective* observations :math:`o_1 .. o_T`, what the imitator's
own sensors would have read in the demonstrator's place. :func:`perspective_transform`
computes them with the imitator's own perception model, the functions of
:mod:`sporadic.world.perception`:

* ``x_b, y_b, w_b`` -- the imitator's :class:`~sporadic.world.PinholeCamera`, mounted as on its
  own body (:func:`~sporadic.world.robot_camera_pose` of the demonstrator's pose), applied to
  the observed balls (:func:`~sporadic.world.perception.nearest_visible_ball`). Occlusion: the
  imitator knows the map, so a ball whose line of sight from the camera crosses the platform
  (an axis-aligned box, taller than the camera) is hidden, as ``mj_ray`` hides it in the
  world. Other robots are not modelled as occluders (the imitator does not know their
  shape as seen from there); this is the only systematic difference from the
  demonstrator's own perception.
* ``h_b`` -- :func:`~sporadic.world.perception.gripper_height`: the bottom height of the ball
  horizontally nearest the grip point (computable from pose and ball positions alone).
* ``d_z, theta_z`` -- :func:`~sporadic.world.perception.range_bearing` of the platform
  centre from the pose.

Gaps (frames where the demonstrator was not seen) are handled explicitly:

* A gap of at most ``max_gap`` frames between two seen frames is *bridged*: pose (with the
  yaw unwrapped), balls and well-being are interpolated linearly in time, and the frames
  count as valid (``valid[t]`` True, ``observed[t]`` False).
* A longer gap, or frames before the first / after the last seen frame, are *invalid*:
  they are filled by the same interpolation (or by holding the nearest seen frame) only so
  that every array is finite, and ``valid[t]`` is False.
  :func:`sporadic.imitation.build.build_recognition_model` gives invalid frames an
  uninformative emission (the same for every region) and the
  steps touching them neutral votes (the same for every skill, at least theta), so that
  the imitator neither guesses a region from what it did not see nor declares a missing
  link where it was not looking.

Observation noise: the observed pose and balls carry Gaussian noise (``ObserverConfig``),
which per-step error changes amplify (a 2 cm jitter on the pose is a 3 cm jitter on a
step's change of ``d_z``, as large as the progress of a slow drive). Two smoothers of the
track are available (``smoother``), both the imitator's own estimate of the demonstrator's
track, not extra knowledge:

* ``"rts"`` -- the smoother that knows the sensor (:mod:`sporadic.imitation.smoothing`): a
  Rauch-Tung-Striebel smoother of a constant-velocity motion model (``motion``) with the
  observer's own noise (``observed.config``) over the pose (unwrapped yaw) and every ball.
  It bridges every gap between two seen frames with the posterior mean, whose variance
  grows into the gap; a frame is valid when the posterior standard deviation of the
  demonstrator's position (``track_std``) is at most ``max_std`` (``max_gap`` is not used).
  A badly seen stretch is thus *unknown* (invalid), not unexplained. With ``rng`` the
  transform uses one draw of the track from its joint posterior instead of the mean
  (:func:`sporadic.imitation.build.change_noise` propagates the track's uncertainty
  into the votes that way).
* ``"average"`` -- the earlier fixed rule: a centred moving average of ``smooth`` frames
  over each run of valid frames (shrinking at the run's ends; 1: none), gaps of at most
  ``max_gap`` frames bridged by linear interpolation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sporadic.imitation.segments import true_runs
from sporadic.imitation.smoothing import MotionModel, rts_smooth
from sporadic.world import BALL_RADIUS, ObservedEpisode, PinholeCamera, WorldConfig
from sporadic.world.arena import platform_occludes
from sporadic.world.arena import platform_occludes_many as _occluded
from sporadic.world.perception import (
    OBS_FIELDS,
    gripper_height,
    nearest_visible_ball,
    range_bearing,
    robot_camera_pose,
)

__all__ = ["SMOOTHERS", "SubjectiveEpisode", "perspective_transform", "platform_occludes"]

SMOOTHERS = ("rts", "average")
"""Track smoothers of :func:`perspective_transform` (see the module docstring)."""
MAX_TRACK_STD = 0.15
"""Default ``max_std`` (m): posterior standard deviation of the demonstrator's position
above which a frame counts as unknown (``"rts"``)."""


@dataclass(frozen=True, eq=False)
class SubjectiveEpisode:
    """The demonstrator's episode as the imitator's own perception.

    Attributes
    ----------
    times : ndarray of shape (T,)
        Simulated time (s) of each frame.
    obs : ndarray of shape (T, 6)
        Subjective observations in :data:`~sporadic.world.OBS_FIELDS` order; finite
        everywhere (invalid frames hold interpolated or held values, see ``valid``).
    ball_in_view : ndarray of shape (T,), dtype bool
        Whether the imitator's camera would see a ball there (when False, x_b = y_b = w_b = 0).
    observed : ndarray of shape (T,), dtype bool
        Whether the demonstrator was actually seen at that frame.
    valid : ndarray of shape (T,), dtype bool
        Seen, or inside a bridged short gap; invalid frames carry no information.
    wellbeing : ndarray of shape (T,)
        The demonstrator's observed well-being :math:`e_t` (gaps interpolated).
    charger : ndarray of shape (T, 2)
        ``d_c`` (m) and ``theta_c`` (rad) of the charging spot from the pose (the imitator
        knows the map). The battery is not observable from outside.
    track_std : ndarray of shape (T,) or None
        Posterior standard deviation (m) of the demonstrator's position (``"rts"``), None
        for the moving average.
    wellbeing_noise : float
        Standard deviation of the noise on each seen well-being (the observer's own).
    """

    times: np.ndarray
    obs: np.ndarray
    ball_in_view: np.ndarray
    observed: np.ndarray
    valid: np.ndarray
    wellbeing: np.ndarray
    charger: np.ndarray
    track_std: np.ndarray | None = None
    wellbeing_noise: float = 0.0

    def __len__(self) -> int:
        return int(self.times.shape[0])

    @property
    def step_valid(self) -> np.ndarray:
        """(T-1,) bool: step t -> t+1 has valid frames at both ends."""
        return self.valid[:-1] & self.valid[1:]

    def window(self, start: int, stop: int) -> SubjectiveEpisode:
        """Frames ``start:stop`` as a new episode."""
        sl = slice(start, stop)
        return SubjectiveEpisode(
            self.times[sl], self.obs[sl], self.ball_in_view[sl], self.observed[sl],
            self.valid[sl], self.wellbeing[sl], self.charger[sl],
            None if self.track_std is None else self.track_std[sl], self.wellbeing_noise,
        )

    def field(self, name: str) -> np.ndarray:
        """One perception field over the episode, shape (T,).

        ``name`` is one of :data:`~sporadic.world.OBS_FIELDS`, ``"ball_in_view"`` (0.0 / 1.0),
        ``"d_c"`` or ``"theta_c"``. The battery is not observable: asking for it raises.
        """
        if name in OBS_FIELDS:
            return self.obs[:, OBS_FIELDS.index(name)]
        if name == "ball_in_view":
            return self.ball_in_view.astype(float)
        if name == "d_c":
            return self.charger[:, 0]
        if name == "theta_c":
            return self.charger[:, 1]
        raise ValueError(
            f"field {name!r} cannot be seen from outside; observable fields are "
            f"{OBS_FIELDS + ('ball_in_view', 'd_c', 'theta_c')}"
        )


def _moving_average(x: np.ndarray, window: int) -> np.ndarray:
    """Centred moving average along axis 0, the window shrinking symmetrically at the ends."""
    n = x.shape[0]
    if window <= 1 or n < 3:
        return x.copy()
    half = window // 2
    c = np.concatenate([np.zeros((1,) + x.shape[1:]), np.cumsum(x, axis=0)])
    out = np.empty_like(x)
    for t in range(n):
        r = min(half, t, n - 1 - t)
        out[t] = (c[t + r + 1] - c[t - r]) / (2 * r + 1)
    return out


def _fill(times: np.ndarray, known: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Interpolate ``values`` (T, ...) linearly in time from the ``known`` frames.

    Outside the known frames the first / last known value is held.
    """
    flat = values.reshape(values.shape[0], -1)
    out = np.empty_like(flat)
    tk = times[known]
    for j in range(flat.shape[1]):
        out[:, j] = np.interp(times, tk, flat[known, j])
    return out.reshape(values.shape)


def _rts_track(times, seen, pose, balls, ocfg, motion, max_std, rng):
    """RTS-smoothed pose and balls, the valid frames and the position's posterior std."""
    n, nb = balls.shape[0], balls.shape[1]
    values = np.concatenate([pose, balls.reshape(n, 3 * nb)], axis=1)
    r = np.r_[ocfg.pose_noise_xy, ocfg.pose_noise_xy, ocfg.pose_noise_yaw,
              np.full(3 * nb, ocfg.ball_noise)]
    q = np.r_[motion.xy, motion.xy, motion.yaw, np.full(3 * nb, motion.ball)]
    est = rts_smooth(times, values, seen, r, q, draws=0 if rng is None else 1, rng=rng)
    track = est.mean if rng is None else est.samples[0]
    idx = np.flatnonzero(seen)
    first, last = int(idx[0]), int(idx[-1])
    # outside the seen range the track is held (as the moving average does), never extrapolated
    track[:first] = track[first]
    track[last + 1:] = track[last]
    std = np.hypot(est.std[:, 0], est.std[:, 1])
    valid = std <= max_std
    valid[:first] = False
    valid[last + 1:] = False
    return track[:, :3].copy(), track[:, 3:].reshape(n, nb, 3), valid, std


def perspective_transform(
    observed: ObservedEpisode,
    world_config: WorldConfig | None = None,
    *,
    camera: PinholeCamera | None = None,
    radius: float = BALL_RADIUS,
    max_gap: int = 5,
    smooth: int = 1,
    occlusion: bool = True,
    floor_tolerance: float | None = None,
    smoother: str = "average",
    motion: MotionModel | None = None,
    max_std: float = MAX_TRACK_STD,
    rng: np.random.Generator | None = None,
) -> SubjectiveEpisode:
    r"""What the imitator's own sensors would have read in the demonstrator's place.

    Parameters
    ----------
    observed : ObservedEpisode
        What the imitator saw of the demonstrator (pose, balls, well-being, visible mask).
    world_config : WorldConfig, optional
        The map the imitator knows (platform centre, size, height); default ``WorldConfig()``.
    camera : PinholeCamera, optional
        The imitator's own camera; default ``PinholeCamera()`` (the robots' camera).
    radius : float
        Ball radius (m).
    max_gap : int >= 0
        Longest run of unseen frames that is bridged by interpolation (see the module
        docstring); longer gaps are invalid frames (``"average"`` only).
    smooth : int >= 1
        Width (frames) of the centred moving average applied to the seen track; 1: none
        (``"average"`` only).
    occlusion : bool
        Hide balls behind the platform (see the module docstring).
    floor_tolerance : float or None
        A ball seen less than this (m) above its resting height ``radius`` is taken to lie
        on the floor (its height set to ``radius``): balls do not float, and the noise on
        an observed ball's height would otherwise move it up and down in the image. None:
        the heights are used as seen.
    smoother : {"average", "rts"}
        Which smoother estimates the track (see the module docstring).
    motion : MotionModel, optional
        The motion model of ``"rts"``; default ``MotionModel()``.
    max_std : float > 0
        ``"rts"``: frames whose posterior position standard deviation (m) exceeds this are
        invalid.
    rng : numpy Generator, optional
        ``"rts"``: use one joint posterior draw of the track instead of its mean.

    Returns
    -------
    SubjectiveEpisode

    Raises
    ------
    ValueError
        If the episode has fewer than 2 frames, or the demonstrator was never seen.

    Examples
    --------
    A demonstrator 2 m in front of a ball, seen by a perfect tracker:

    >>> from sporadic.world import ObservedEpisode
    >>> ep = ObservedEpisode(times=[0.1, 0.2], visible=np.array([True, True]),
    ...     pose=[[0.0, 0.0, 0.0], [0.1, 0.0, 0.0]], balls=[[[2.0, 0.0, 0.11]]] * 2,
    ...     wellbeing=[0.5, 0.5])
    >>> sub = perspective_transform(ep)
    >>> sub.obs.shape, sub.ball_in_view.tolist(), round(float(sub.obs[0, 0]), 6)
    ((2, 6), [True, True], 0.0)
    """
    if not isinstance(observed, ObservedEpisode):
        raise TypeError(
            f"observed must be an ObservedEpisode (sporadic.world.observe_episode or "
            f"Observer.episode()); got {type(observed).__name__}"
        )
    n = len(observed)
    if n < 2:
        raise ValueError(
            f"observed episode has {n} frame(s); the perspective transform (and RECOGNIZE) "
            "needs at least 2"
        )
    for name, v in (("max_gap", max_gap), ("smooth", smooth)):
        if isinstance(v, bool) or not isinstance(v, int | np.integer):
            raise TypeError(f"{name} must be an int; got {type(v).__name__}")
    if max_gap < 0:
        raise ValueError(f"max_gap must be >= 0 frames; got {max_gap}")
    if smooth < 1:
        raise ValueError(f"smooth must be >= 1 frame (1 = no smoothing); got {smooth}")
    if smoother not in SMOOTHERS:
        raise ValueError(f"smoother must be one of {SMOOTHERS}; got {smoother!r}")
    if not (math.isfinite(max_std) and max_std > 0):
        raise ValueError(f"max_std must be a finite number of metres > 0; got {max_std!r}")
    if rng is not None and smoother != "rts":
        raise ValueError("rng (a posterior draw of the track) needs smoother='rts'")
    cfg = world_config or WorldConfig()
    camera = camera or PinholeCamera()
    seen = np.asarray(observed.visible, dtype=bool)
    if not seen.any():
        raise ValueError(
            "the demonstrator was never seen in this episode (visible is all False); there "
            "is nothing to recognise"
        )
    times = np.asarray(observed.times, dtype=float)
    pose = np.array(observed.pose, dtype=float)
    # unwrap over seen frames only: the zeros of unseen frames must not create jumps
    idx = np.flatnonzero(seen)
    pose[idx, 2] = np.unwrap(pose[idx, 2])
    balls = np.array(observed.balls, dtype=float)
    wb = np.array(observed.wellbeing, dtype=float)

    pose = _fill(times, seen, pose)
    balls = _fill(times, seen, balls)
    if floor_tolerance is not None:
        if not (math.isfinite(floor_tolerance) and floor_tolerance >= 0):
            raise ValueError(f"floor_tolerance must be >= 0 m or None; got {floor_tolerance!r}")
        low = balls[..., 2] < radius + floor_tolerance
        balls[..., 2] = np.where(low, radius, balls[..., 2])
    wb = np.clip(_fill(times, seen, wb), 0.0, 1.0)
    track_std = None
    if smoother == "rts":
        pose, balls, valid, track_std = _rts_track(
            times, seen, pose, balls, observed.config, motion or MotionModel(), max_std, rng)
    else:
        valid = seen.copy()
        for a, b in true_runs(~seen):
            if a > 0 and b < n and b - a <= max_gap:
                valid[a:b] = True
        if smooth > 1:
            for a, b in true_runs(valid):
                pose[a:b] = _moving_average(pose[a:b], smooth)
                balls[a:b] = _moving_average(balls[a:b], smooth)

    platform = np.asarray(cfg.platform_center, dtype=float)
    charger_xy = np.asarray(cfg.charger_center, dtype=float)
    obs = np.zeros((n, len(OBS_FIELDS)))
    charger = np.zeros((n, 2))
    in_view = np.zeros(n, dtype=bool)
    cams = [robot_camera_pose(np.r_[pose[t, :2], math.remainder(pose[t, 2], 2.0 * math.pi)])
            for t in range(n)]
    hidden_all = None
    if occlusion and balls.shape[1]:
        hidden_all = _occluded(np.array([c[0] for c in cams]), balls, cfg.platform_center,
                               cfg.platform_size, cfg.platform_height)
    for t in range(n):
        p = pose[t].copy()
        p[2] = math.remainder(p[2], 2.0 * math.pi)
        cam_pose = cams[t]
        bt = balls[t]
        visible = None
        if hidden_all is not None:
            visible = lambda j, hidden=hidden_all[t]: not bool(hidden[j])  # noqa: E731
        seen_ball = nearest_visible_ball(camera, cam_pose, bt, radius, visible)
        d_z, th_z = range_bearing(p, platform)
        obs[t, 3] = gripper_height(p, bt, radius)
        obs[t, 4] = d_z
        obs[t, 5] = th_z
        charger[t] = range_bearing(p, charger_xy)
        if seen_ball is not None:
            obs[t, :3] = seen_ball[1]
            in_view[t] = True
    return SubjectiveEpisode(
        times=times,
        obs=obs,
        ball_in_view=in_view,
        observed=seen,
        valid=valid,
        wellbeing=wb,
        charger=charger,
        track_std=track_std,
        wellbeing_noise=float(observed.config.wellbeing_noise),
    )
