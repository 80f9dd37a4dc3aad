"""Videos of episodes (mp4, H.264 through imageio-ffmpeg), rendered headless.

Two ways to make one:

* live: :class:`VideoRecorder` -- call :meth:`VideoRecorder.capture` after each control
  step of a running world;
* replay: :func:`render_episode_video` -- write each recorded ``qpos`` into a private
  ``MjData`` (``mj_forward``, kinematics only) and render it. The world's own state is
  never touched, and the frames are the same as live ones for the same states.

What a person can see: by default the camera is a :class:`FollowCamera` that follows the
acting robot at 2.5-4.5 m, framing it and the ball nearest to it, so that robot and ball
are large enough to see the grip and the lift (a Pioneer is 60-110 px long on a 640 x 480
frame; ``tests/world/test_video.py`` holds it to at least 40 px); a camera of the model
(``"overview"``, a robot's ``"robot0_cam"``) can be named instead. A :class:`FieldOfView`
draws a robot's camera cone on the floor (who sees what in a recognition video), and a
caption bar over the top of each frame can say what is going on (the skill being run,
true and recognised).

Rendering uses :class:`mujoco.Renderer`; on a machine without a display set
``MUJOCO_GL=egl`` (Mesa renders on the CPU) before MuJoCo is first imported -- the
`make` targets do.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

if TYPE_CHECKING:
    from sporadic.world.recording import Episode

__all__ = [
    "FieldOfView",
    "FollowCamera",
    "VideoRecorder",
    "caption_frame",
    "read_video_frames",
    "render_episode_video",
]

Caption = str | tuple[str, str] | None
"""A caption bar's text: one line, two lines (first, second), or None for no bar."""


@dataclass(frozen=True)
class FollowCamera:
    """A camera that follows a robot and frames the ball nearest to it.

    The camera looks at a point between the robot and that ball (at most ``reach`` m ahead
    of the robot), from a distance that grows with their separation within ``distance``,
    both smoothed from frame to frame; its azimuth is fixed at the first frame, from the
    side of the robot's heading, so the picture does not spin.

    Parameters
    ----------
    robot : int
        The robot to follow.
    distance : (float, float)
        Nearest and farthest distance (m) of the camera from the point it looks at.
    elevation : float
        Degrees below the horizon.
    side : float
        Degrees between the robot's first heading and the camera's azimuth (from
        behind and to the side: the gripper stays in view).
    reach : float
        Farthest (m) the look-at point moves from the robot toward the ball.
    smoothing : float
        Weight of the previous frame's look-at point and distance, in [0, 1).
    """

    robot: int = 0
    distance: tuple[float, float] = (2.5, 4.5)
    elevation: float = 35.0
    side: float = 60.0
    reach: float = 1.5
    smoothing: float = 0.85

    def __post_init__(self) -> None:
        lo, hi = self.distance
        rules = ((0.3 <= lo <= hi, "distance must be (near, far) with 0.3 <= near <= far",
                  self.distance),
                 (0.0 <= self.smoothing < 1.0, "smoothing must be in [0, 1)", self.smoothing),
                 (0.0 < self.elevation < 90.0, "elevation must be in (0, 90) degrees",
                  self.elevation))
        _check_rules(rules)


@dataclass(frozen=True)
class FieldOfView:
    """A robot's field of view drawn on the floor: a translucent wedge from its camera.

    Parameters
    ----------
    robot : int
        Whose field of view.
    fov : float
        Full opening angle (rad); the observer's camera has 60 degrees.
    range : float
        Length (m) of the wedge.
    """

    robot: int = 1
    fov: float = math.radians(60.0)
    range: float = 8.0
    rgba: tuple[float, float, float, float] = (1.0, 0.85, 0.2, 0.16)
    """Colour and opacity of the wedge; its two edges are drawn opaque."""

    def __post_init__(self) -> None:
        _check_rules(((0.0 < self.fov < math.pi, "fov must be in (0, pi) rad", self.fov),
                      (self.range > 0.0, "range must be > 0 m", self.range)))


_FAN = 16  # triangles of the wedge


def _body(model: mujoco.MjModel, name: str) -> int:
    return int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name))


class _Rig:
    """Points the camera and adds the decorations, frame by frame (live and replay alike)."""

    def __init__(self, model: mujoco.MjModel, camera: str | int | FollowCamera,
                 fov: FieldOfView | None) -> None:
        self.follow = camera if isinstance(camera, FollowCamera) else None
        self.camera: int | mujoco.MjvCamera
        for r in [*([self.follow.robot] if self.follow else []), *([fov.robot] if fov else [])]:
            if _body(model, f"robot{r}") < 0:
                raise ValueError(f"robot {r} is not in the model (no body 'robot{r}')")
        if self.follow is None:
            self.camera = _camera_id(model, camera)  # type: ignore[arg-type]
        else:
            cam = mujoco.MjvCamera()
            cam.type = mujoco.mjtCamera.mjCAMERA_FREE
            cam.elevation = -self.follow.elevation
            self.camera = cam
            self._robot = _body(model, f"robot{self.follow.robot}")
            self._balls = [b for j in range(model.nbody) if (b := _body(model, f"ball{j}")) >= 0]
        self.fov = fov
        self._fov_body = _body(model, f"robot{fov.robot}") if fov else -1
        self._state: tuple[np.ndarray, float] | None = None

    def aim(self, data: mujoco.MjData) -> None:
        f = self.follow
        if f is None:
            return
        me = data.xpos[self._robot, :2].copy()
        target, dist = me, f.distance[0]
        if self._balls:
            balls = data.xpos[self._balls, :2]
            gap = balls[np.argmin(np.linalg.norm(balls - me, axis=1))] - me
            norm = float(np.linalg.norm(gap))
            target = me + gap * min(1.0, f.reach / norm) * 0.5 if norm > 1e-9 else me
            dist = float(np.clip(f.distance[0] + 0.5 * norm, *f.distance))
        cam = self.camera
        assert isinstance(cam, mujoco.MjvCamera)
        if self._state is None:
            xmat = data.xmat[self._robot]
            cam.azimuth = math.degrees(math.atan2(xmat[3], xmat[0])) + f.side
            look = target
        else:
            a = f.smoothing
            look = a * self._state[0] + (1.0 - a) * target
            dist = a * self._state[1] + (1.0 - a) * dist
        self._state = (look, dist)
        cam.lookat[:] = [look[0], look[1], 0.2]
        cam.distance = dist

    def decorate(self, scene: mujoco.MjvScene, data: mujoco.MjData) -> None:
        fov = self.fov
        if fov is None:
            return
        xmat = data.xmat[self._fov_body]
        yaw = math.atan2(xmat[3], xmat[0])
        apex = np.array([*data.xpos[self._fov_body, :2], 0.004])
        angles = np.linspace(yaw - fov.fov / 2, yaw + fov.fov / 2, _FAN + 1)
        rgba = np.asarray(fov.rgba, dtype=np.float32)
        for a0, a1 in zip(angles[:-1], angles[1:], strict=True):
            if scene.ngeom >= scene.maxgeom:
                break
            e1 = np.array([math.cos(a0), math.sin(a0), 0.0])
            e2 = np.array([math.cos(a1), math.sin(a1), 0.0])
            # a triangle geom spans size[0] along its frame's x axis and size[1] along y
            mat = np.column_stack([e1, e2, [0.0, 0.0, 1.0]]).ravel()
            mujoco.mjv_initGeom(scene.geoms[scene.ngeom], mujoco.mjtGeom.mjGEOM_TRIANGLE,
                                np.array([fov.range, fov.range, 0.0]), apex, mat, rgba)
            scene.ngeom += 1
        edge = np.array([*fov.rgba[:3], 0.9], dtype=np.float32)
        for a in (angles[0], angles[-1]):
            if scene.ngeom >= scene.maxgeom:
                break
            g = scene.geoms[scene.ngeom]
            mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_CAPSULE, np.zeros(3), np.zeros(3),
                                np.eye(3).ravel(), edge)
            end = apex + fov.range * np.array([math.cos(a), math.sin(a), 0.0])
            mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_CAPSULE, 0.02, apex, end)
            scene.ngeom += 1

    def render(self, renderer: mujoco.Renderer, data: mujoco.MjData,
               caption: Caption = None) -> np.ndarray:
        self.aim(data)
        renderer.update_scene(data, camera=self.camera)
        self.decorate(renderer.scene, data)
        frame = renderer.render()
        return frame if caption is None else caption_frame(frame, caption)


_FONTS: dict[int, Any] = {}


def caption_frame(frame: np.ndarray, caption: Caption) -> np.ndarray:
    """``frame`` with a dark caption bar over its top: one line, or two for (first, second).

    Examples
    --------
    >>> out = caption_frame(np.full((120, 160, 3), 200, np.uint8), ("true: lift", "seen: link"))
    >>> out.shape, bool(out[2, 80].max() < 60), bool(out[100, 80].min() == 200)
    ((120, 160, 3), True, True)
    """
    from PIL import Image, ImageDraw, ImageFont

    if caption is None:
        return frame
    rows = [caption] if isinstance(caption, str) else [c for c in caption if c]
    h, w = frame.shape[:2]
    line = max(12, h // 20)
    size = max(9, int(line * 0.8))
    if size not in _FONTS:
        _FONTS[size] = ImageFont.load_default(size=size)
    font = _FONTS[size]
    img = Image.fromarray(np.ascontiguousarray(frame))
    draw = ImageDraw.Draw(img, "RGBA")
    pad = max(2, line // 5)
    draw.rectangle([0, 0, w, len(rows) * line + 2 * pad], fill=(20, 24, 32, 215))
    colours = [(255, 255, 255), (255, 214, 102)]
    for k, text in enumerate(rows):
        draw.text((2 * pad, pad + (k + 0.5) * line), text, fill=colours[min(k, 1)], font=font,
                  anchor="lm")
    return np.asarray(img)


def _check_size(width: int, height: int) -> None:
    for name, val in (("width", width), ("height", height)):
        if isinstance(val, bool) or not isinstance(val, (int, np.integer)):
            raise TypeError(f"{name} must be an int number of pixels, got {type(val)!r}")
        if val < 16 or val % 2:
            raise ValueError(
                f"{name} must be an even number of pixels >= 16 (H.264 needs even sizes), "
                f"got {val}"
            )


def _check_rules(rules: Sequence[tuple[bool, str, object]]) -> None:
    """Raise ``ValueError`` naming the first broken rule of ``(holds, rule, value got)``."""
    for ok, rule, got in rules:
        if not ok:
            raise ValueError(f"{rule}, got {got}")


def _camera_id(model: mujoco.MjModel, camera: str | int) -> int:
    if isinstance(camera, str):
        cid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
        if cid < 0:
            names = [model.camera(k).name for k in range(model.ncam)]
            raise ValueError(f"camera {camera!r} not in the model; cameras: {names}")
        return int(cid)
    if not -1 <= int(camera) < model.ncam:
        raise ValueError(f"camera index must be in [-1, {model.ncam}), got {camera}")
    return int(camera)


def _make_renderer(model: mujoco.MjModel, width: int, height: int) -> mujoco.Renderer:
    # The offscreen buffer must hold the frame; it is a visual-only model field.
    model.vis.global_.offwidth = max(int(model.vis.global_.offwidth), int(width))
    model.vis.global_.offheight = max(int(model.vis.global_.offheight), int(height))
    return mujoco.Renderer(model, height=int(height), width=int(width))


def _open_writer(path: Path, fps: float) -> Any:
    import imageio.v2 as imageio

    path.parent.mkdir(parents=True, exist_ok=True)
    return imageio.get_writer(
        str(path),
        format="FFMPEG",  # type: ignore[arg-type]
        mode="I",
        fps=float(fps),
        codec="libx264",
        pixelformat="yuv420p",
        macro_block_size=2,
        ffmpeg_log_level="error",
    )


def _fps_or_default(fps: float | None, dt: float) -> float:
    value = 1.0 / dt if fps is None else float(fps)
    if np.isfinite(value) and value > 0:
        return value
    raise ValueError(f"fps must be a positive number of frames per second, got {fps}")


class VideoRecorder:
    """Render a running world after each control step and write an mp4.

    Parameters
    ----------
    world : World
        The world to film (its ``model`` and ``data`` are read, never written).
    path : str or PathLike
        Output ``.mp4`` file.
    camera : FollowCamera, str or int
        A :class:`FollowCamera` (default: following robot 0), or a camera of the model by
        name or id (``"overview"``).
    width, height : int
        Frame size in pixels, even.
    fps : float, optional
        Frames per second; default ``1 / CONTROL_DT`` (real time).
    fov : FieldOfView, optional
        A robot's field of view to draw on the floor.
    caption : callable, optional
        ``caption(world)`` -> the caption bar's text (a string or (left, right)) of each
        frame; :meth:`capture`'s own ``caption`` wins.

    Examples
    --------
    ::

        with VideoRecorder(world, "run.mp4") as video:
            for _ in range(100):
                world.step(commands)
                video.capture(caption=f"t = {world.time:.1f} s")
    """

    def __init__(
        self,
        world: Any,
        path: str | os.PathLike[str],
        *,
        camera: str | int | FollowCamera | None = None,
        width: int = 640,
        height: int = 480,
        fps: float | None = None,
        fov: FieldOfView | None = None,
        caption: Callable[[Any], Caption] | None = None,
    ) -> None:
        _check_size(width, height)
        self.world = world
        self.path = Path(path)
        self._rig = _Rig(world.model, FollowCamera() if camera is None else camera, fov)
        self.fps = _fps_or_default(fps, float(world.config.control_dt) if fps is None else 1.0)
        self.caption = caption
        self._renderer = _make_renderer(world.model, width, height)
        self._writer = _open_writer(self.path, self.fps)
        self.n_frames = 0

    def capture(self, caption: Caption = None) -> np.ndarray:
        """Render the world's current state, append it to the video, return the frame."""
        if self._writer is None:
            raise ValueError(f"VideoRecorder for {self.path} is closed; open a new one")
        if caption is None and self.caption is not None:
            caption = self.caption(self.world)
        frame = self._rig.render(self._renderer, self.world.data, caption)
        self._writer.append_data(frame)
        self.n_frames += 1
        return frame

    def close(self) -> Path:
        """Finish the file and free the renderer; returns the video's path."""
        if self._writer is not None:
            self._writer.close()
            self._writer = None
            self._renderer.close()
        return self.path

    def __enter__(self) -> VideoRecorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def render_episode_video(
    episode: Episode,
    model: Any,
    path: str | os.PathLike[str],
    *,
    stride: int = 1,
    captions: Sequence[Caption] | Callable[[int], Caption] | None = None,
    camera: str | int | FollowCamera | None = None,
    width: int = 640,
    height: int = 480,
    fps: float | None = None,
    fov: FieldOfView | None = None,
) -> Path:
    """Replay a recorded episode's ``qpos`` and write it as an mp4.

    A :class:`VideoRecorder` films the replayed state of every ``stride``-th step.

    Parameters
    ----------
    episode : Episode
        A recording with ``qpos`` of shape (T, nq).
    model : World or mujoco.MjModel
        The model the episode was recorded with (a :class:`World` built from the
        episode's config, or its ``model``).
    path : str or PathLike
        Output ``.mp4`` file.
    stride : int
        Render every ``stride``-th step.
    captions : sequence or callable, optional
        The caption bar of step ``k``: ``captions[k]`` or ``captions(k)`` (text or
        (left, right); None: no bar).
    camera, width, height, fov
        As for :class:`VideoRecorder`.
    fps : float, optional
        Frames per second; default real time, ``1 / (stride * control_dt)``.

    Returns
    -------
    Path
        The video written; it has ``ceil(T / stride)`` frames.
    """
    mj_model = model if isinstance(model, mujoco.MjModel) else model.model
    _check_size(width, height)
    if isinstance(stride, bool) or not isinstance(stride, (int, np.integer)) or stride < 1:
        raise ValueError(f"stride must be an int >= 1, got {stride!r}")
    if len(episode) == 0:
        raise ValueError("episode has 0 steps; a video needs at least 1")
    if episode.qpos.shape[1] != mj_model.nq:
        raise ValueError(
            f"episode qpos has {episode.qpos.shape[1]} columns but the model has nq={mj_model.nq}; "
            "pass the model the episode was recorded with"
        )
    if captions is not None and not callable(captions) and len(captions) != len(episode):
        raise ValueError(f"captions has {len(captions)} entries for an episode of "
                         f"{len(episode)} steps; give one per step")
    dt = float(episode.header.get("control_dt", 0.1)) * stride
    replay = SimpleNamespace(model=mj_model, data=mujoco.MjData(mj_model))
    with VideoRecorder(replay, path, camera=camera, width=width, height=height,
                       fps=_fps_or_default(fps, dt), fov=fov) as video:
        for k in range(0, len(episode), stride):
            replay.data.qpos[:] = episode.qpos[k]
            replay.data.qvel[:] = episode.qvel[k]
            mujoco.mj_forward(mj_model, replay.data)
            video.capture(None if captions is None else (
                captions(k) if callable(captions) else captions[k]))
    return Path(path)


def read_video_frames(path: str | os.PathLike[str], max_frames: int | None = None
                      ) -> np.ndarray:
    """Decode a video into an array of frames, shape (n_frames, H, W, 3) uint8.

    Runs the ffmpeg bundled with imageio-ffmpeg in one subprocess (its frame generator
    leaves pipes open, which ``filterwarnings = error`` turns into failures).
    ``max_frames`` decodes only the first frames (a poster needs a few, not minutes).
    """
    import re
    import subprocess

    import imageio_ffmpeg

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"video file {path} does not exist")
    if max_frames is not None and (isinstance(max_frames, bool) or max_frames < 1):
        raise ValueError(f"max_frames must be an int >= 1 or None, got {max_frames!r}")
    first = [] if max_frames is None else ["-frames:v", str(int(max_frames))]
    cmd = [imageio_ffmpeg.get_ffmpeg_exe(), "-nostdin", "-i", str(path), *first,
           "-f", "rawvideo", "-pix_fmt", "rgb24", "-"]
    proc = subprocess.run(cmd, capture_output=True, check=False)
    log = proc.stderr.decode("utf-8", errors="replace")
    if proc.returncode != 0:
        raise ValueError(f"ffmpeg could not decode {path}:\n{log[-2000:]}")
    match = re.search(r"Stream #0:\d+.*?: Video: .*?(\d{2,5})x(\d{2,5})", log)
    if match is None:
        raise ValueError(f"no video stream found in {path}")
    width, height = int(match.group(1)), int(match.group(2))
    frame_bytes = width * height * 3
    if len(proc.stdout) % frame_bytes:
        raise ValueError(
            f"{path}: decoded {len(proc.stdout)} bytes, not whole {width}x{height} frames"
        )
    return np.frombuffer(proc.stdout, dtype=np.uint8).reshape(-1, height, width, 3).copy()
