"""Videos of episodes (mp4, H.264 through imageio-ffmpeg), rendered headless.

Two ways to make one:

* live: :class:`VideoRecorder` -- call :meth:`VideoRecorder.capture` after each control
  step of a running world;
* replay: :func:`render_episode_video` -- write each recorded ``qpos`` into a private
  ``MjData`` (``mj_forward``, kinematics only) and render it. The world's own state is
  never touched, and the frames are the same as live ones for the same states.

Rendering uses :class:`mujoco.Renderer`; on a machine without a display set
``MUJOCO_GL=egl`` (Mesa renders on the CPU) before MuJoCo is first imported -- the
`make` targets do. Frames come from the ``overview`` camera by default.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

if TYPE_CHECKING:
    from sporadic.world.recording import Episode

__all__ = ["VideoRecorder", "read_video_frames", "render_episode_video"]


def _check_size(width: int, height: int) -> None:
    for name, val in (("width", width), ("height", height)):
        if isinstance(val, bool) or not isinstance(val, (int, np.integer)):
            raise TypeError(f"{name} must be an int number of pixels, got {type(val)!r}")
        if val < 16 or val % 2:
            raise ValueError(
                f"{name} must be an even number of pixels >= 16 (H.264 needs even sizes), "
                f"got {val}"
            )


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
    if not (np.isfinite(value) and value > 0):
        raise ValueError(f"fps must be a positive number of frames per second, got {fps}")
    return value


class VideoRecorder:
    """Render a running world after each control step and write an mp4.

    Parameters
    ----------
    world : World
        The world to film (its ``model`` and ``data`` are read, never written).
    path : str or PathLike
        Output ``.mp4`` file.
    camera : str or int
        Camera name or id; ``"overview"`` by default.
    width, height : int
        Frame size in pixels, even.
    fps : float, optional
        Frames per second; default ``1 / CONTROL_DT`` (real time).

    Examples
    --------
    ::

        with VideoRecorder(world, "run.mp4") as video:
            for _ in range(100):
                world.step(commands)
                video.capture()
    """

    def __init__(
        self,
        world: Any,
        path: str | os.PathLike[str],
        *,
        camera: str | int = "overview",
        width: int = 640,
        height: int = 480,
        fps: float | None = None,
    ) -> None:
        _check_size(width, height)
        self.world = world
        self.path = Path(path)
        self.camera = _camera_id(world.model, camera)
        self.fps = _fps_or_default(fps, float(world.config.control_dt))
        self._renderer = _make_renderer(world.model, width, height)
        self._writer = _open_writer(self.path, self.fps)
        self.n_frames = 0

    def capture(self) -> np.ndarray:
        """Render the world's current state, append it to the video, return the frame."""
        if self._writer is None:
            raise ValueError(f"VideoRecorder for {self.path} is closed; open a new one")
        self._renderer.update_scene(self.world.data, camera=self.camera)
        frame = self._renderer.render()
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
    camera: str | int = "overview",
    width: int = 640,
    height: int = 480,
    fps: float | None = None,
    stride: int = 1,
) -> Path:
    """Replay a recorded episode's ``qpos`` and write it as an mp4.

    Parameters
    ----------
    episode : Episode
        A recording with ``qpos`` of shape (T, nq).
    model : World or mujoco.MjModel
        The model the episode was recorded with (a :class:`World` built from the
        episode's config, or its ``model``).
    path : str or PathLike
        Output ``.mp4`` file.
    camera : str or int
        Camera name or id.
    width, height : int
        Frame size in pixels, even.
    fps : float, optional
        Frames per second; default real time, ``1 / (stride * control_dt)``.
    stride : int
        Render every ``stride``-th step.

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
    dt = float(episode.header.get("control_dt", 0.1)) * stride
    fps_value = _fps_or_default(fps, dt)
    cam = _camera_id(mj_model, camera)
    data = mujoco.MjData(mj_model)
    out = Path(path)
    renderer = _make_renderer(mj_model, width, height)
    writer = _open_writer(out, fps_value)
    try:
        for k in range(0, len(episode), stride):
            data.qpos[:] = episode.qpos[k]
            data.qvel[:] = episode.qvel[k]
            mujoco.mj_forward(mj_model, data)
            renderer.update_scene(data, camera=cam)
            writer.append_data(renderer.render())
    finally:
        writer.close()
        renderer.close()
    return out


def read_video_frames(path: str | os.PathLike[str]) -> np.ndarray:
    """Decode a video into an array of frames, shape (n_frames, H, W, 3) uint8.

    Runs the ffmpeg bundled with imageio-ffmpeg in one subprocess (its frame generator
    leaves pipes open, which ``filterwarnings = error`` turns into failures).
    """
    import re
    import subprocess

    import imageio_ffmpeg

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"video file {path} does not exist")
    cmd = [imageio_ffmpeg.get_ffmpeg_exe(), "-nostdin", "-i", str(path),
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
