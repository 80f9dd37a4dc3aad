"""The rendered robot camera: a MuJoCo image of ``robot{i}_cam`` fed to the blob vision.

This is the second of the two cameras of DESIGN.md §2: instead of projecting the balls
analytically (``World.perceive``), it renders what the robot's camera sees and runs
:func:`sporadic.world.vision.detect_ball` on the picture, as the paper's robot did (Fig. 3).
It is slower (a few tens of ms per image on a CPU through Mesa), and it is the check that
the analytic camera's conventions are right: the tests hold the two to agree.

MuJoCo's camera angle ``fovy`` is *vertical*; the paper's 60° is *horizontal*. The scene
sets ``fovy`` for the default 160 x 120 image; for another aspect ratio this class sets the
vertical angle that keeps the horizontal one at 60°, fovy = 2 atan(tan(fovx / 2) H / W),
for the duration of its own render only.

Rendering needs an OpenGL context: on a machine without a display set ``MUJOCO_GL=egl``
before MuJoCo is first imported.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import mujoco
import numpy as np

from sporadic.world.vision import BlobDetection, detect_ball

__all__ = ["RenderedCamera"]


class RenderedCamera:
    """Render robot cameras and find the ball in the images.

    Parameters
    ----------
    world : World
        The world whose ``model``/``data`` are rendered (read only).
    width, height : int
        Image size in pixels.
    fovx : float, optional
        Horizontal field of view in degrees; default the scene's ``CAMERA_FOVX`` (60°).
    min_pixels : int
        Smallest blob counted as a ball, see :func:`detect_ball`.
    hide_own_body : bool
        Render as if the observing robot's own geoms were transparent, and count a ball
        only when its centre is visible -- the analytic camera's convention (its occlusion
        ray skips the robot's own geoms and goes to the ball centre). With False the
        image shows the gripper and chassis as the real robot's camera would, and vision
        reconstructs the balls they cut.

    Examples
    --------
    ::

        cam = RenderedCamera(world, 160, 120)
        seen = cam.detect(0)               # BlobDetection: x_b, y_b, w_b, ball_in_view
        obs = cam.observation(0)           # world.perceive(0) with vision's x_b, y_b, w_b
        cam.close()
    """

    def __init__(
        self,
        world: Any,
        width: int = 160,
        height: int = 120,
        *,
        fovx: float | None = None,
        min_pixels: int = 2,
        hide_own_body: bool = True,
    ) -> None:
        from sporadic.world import _mjcf

        for name, val in (("width", width), ("height", height)):
            if isinstance(val, bool) or not isinstance(val, (int, np.integer)) or val < 8:
                raise ValueError(f"{name} must be an int number of pixels >= 8, got {val!r}")
        self.world = world
        self.width = int(width)
        self.height = int(height)
        self.fovx = float(_mjcf.CAMERA_FOVX if fovx is None else fovx)
        if not 0.0 < self.fovx < 180.0:
            raise ValueError(f"fovx must be in (0, 180) degrees, got {fovx}")
        self.min_pixels = min_pixels
        self.hide_own_body = bool(hide_own_body)
        half = math.radians(self.fovx) / 2.0
        #: Vertical field of view (deg) used for rendering, from fovx and the aspect ratio.
        self.fovy = math.degrees(2.0 * math.atan(math.tan(half) * self.height / self.width))
        model = world.model
        roots = model.body_rootid[model.geom_bodyid]
        self._own_geoms = [
            np.flatnonzero(roots == mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"robot{i}"))
            for i in range(int(world.n_robots))
        ]
        # The offscreen buffer must hold the image; a visual-only model field.
        model.vis.global_.offwidth = max(int(model.vis.global_.offwidth), self.width)
        model.vis.global_.offheight = max(int(model.vis.global_.offheight), self.height)
        self._renderer: mujoco.Renderer | None = mujoco.Renderer(
            model, height=self.height, width=self.width
        )

    def _camera_id(self, i: int) -> int:
        cid = mujoco.mj_name2id(self.world.model, mujoco.mjtObj.mjOBJ_CAMERA, f"robot{i}_cam")
        if cid < 0:
            raise ValueError(f"robot index {i} has no camera robot{i}_cam in the world")
        return int(cid)

    def render(self, i: int) -> np.ndarray:
        """The image of robot ``i``'s camera, ndarray of shape (height, width, 3) uint8."""
        if self._renderer is None:
            raise ValueError("this RenderedCamera is closed; make a new one")
        model = self.world.model
        cid = self._camera_id(i)
        saved = float(model.cam_fovy[cid])
        own = self._own_geoms[i] if self.hide_own_body else np.zeros(0, dtype=int)
        alpha = model.geom_rgba[own, 3].copy()
        model.cam_fovy[cid] = self.fovy
        model.geom_rgba[own, 3] = 0.0  # alpha 0: MuJoCo does not draw the geom
        try:
            self._renderer.update_scene(self.world.data, camera=cid)
            return self._renderer.render().copy()
        finally:
            model.cam_fovy[cid] = saved
            model.geom_rgba[own, 3] = alpha

    def detect(self, i: int) -> BlobDetection:
        """Render robot ``i``'s camera and find the nearest ball in it."""
        return detect_ball(
            self.render(i),
            min_pixels=self.min_pixels,
            centre_visible=self.hide_own_body,
            fovx=self.fovx,
        )

    def observation(self, i: int) -> Any:
        """``world.perceive(i)`` with ``x_b, y_b, w_b, ball_in_view`` from the rendered image."""
        seen = self.detect(i)
        return dataclasses.replace(
            self.world.perceive(i),
            x_b=seen.x_b,
            y_b=seen.y_b,
            w_b=seen.w_b,
            ball_in_view=seen.ball_in_view,
        )

    def close(self) -> None:
        """Free the renderer (its OpenGL context)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __enter__(self) -> RenderedCamera:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
