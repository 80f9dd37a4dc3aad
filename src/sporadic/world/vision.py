"""Colour-blob vision: find the ball in a camera image (the paper's Fig. 3).

The balls are the only saturated orange objects in the scene (rgba 1 0.45 0 1, hue
about 27°). Shading scales the three channels together, which leaves hue and saturation
unchanged and lowers the value; specular highlights and light clipped at 1 push the hue
toward yellow and lower the saturation. So the mask is a hue band around orange with a
saturation and a value floor, all in HSV. Connected components of the mask
(:func:`scipy.ndimage.label`, 8-connected) are the candidate balls; the largest one is the
nearest ball, and its bounding box gives the paper's image features:

* ``x_b`` -- horizontal centre of the blob, in [-1, 1], 0 at the image centre, +1 at the
  right edge of the image;
* ``y_b`` -- vertical centre of the blob, in [-1, 1], 0 at the image centre, +1 at the
  top edge (image rows grow downward, ``y_b`` grows upward);
* ``w_b`` -- blob width as a fraction of the image width.

Both centres are normalised by the half *width* and half *height* respectively, so that
the corners of the image are (±1, ±1) whatever the aspect ratio.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

__all__ = [
    "BALL_HUE_RANGE",
    "BALL_MIN_SATURATION",
    "BALL_MIN_VALUE",
    "BlobDetection",
    "ball_mask",
    "detect_ball",
    "rgb_to_hsv",
]

#: Hue band (degrees) accepted as "ball orange". The ball's own hue is 27°; highlights push
#: it toward yellow, so the band is wider on that side. Red (0°) and yellow (60°) are out.
BALL_HUE_RANGE: tuple[float, float] = (12.0, 45.0)
#: Saturation floor in [0, 1]; grey, white and pastel surfaces fall below it.
BALL_MIN_SATURATION: float = 0.55
#: Value floor in [0, 1]; the ball in deep shadow is still above it, black noise is not.
BALL_MIN_VALUE: float = 0.12

_EIGHT_CONNECTED = np.ones((3, 3), dtype=bool)


@dataclass(frozen=True)
class BlobDetection:
    """The ball found in one image, in the convention of :class:`Observation`.

    Attributes
    ----------
    x_b, y_b : float
        Blob centre in [-1, 1] (0 = image centre; +x right, +y up). 0.0 when no ball.
    w_b : float
        Blob width / image width, in (0, 1]. 0.0 when no ball.
    ball_in_view : bool
        Whether a blob of at least ``min_pixels`` pixels was found.
    n_pixels : int
        Pixel count of the chosen blob (0 when no ball).
    touches_border : bool
        Whether the chosen blob touches the image border (the ball is cut off, so its
        centre and width are biased toward the inside of the image).
    """

    x_b: float
    y_b: float
    w_b: float
    ball_in_view: bool
    n_pixels: int = 0
    touches_border: bool = False

    def features(self) -> np.ndarray:
        """Return ``(x_b, y_b, w_b)`` as an ndarray of shape (3,)."""
        return np.array([self.x_b, self.y_b, self.w_b], dtype=float)


_NO_BALL = BlobDetection(0.0, 0.0, 0.0, False, 0, False)


def _validate_image(image: np.ndarray) -> np.ndarray:
    if not isinstance(image, np.ndarray):
        raise TypeError(f"image must be a numpy ndarray of shape (H, W, 3), got {type(image)!r}")
    if image.ndim != 3 or image.shape[2] not in (3, 4) or image.shape[0] < 1 or image.shape[1] < 1:
        raise ValueError(
            f"image must have shape (H, W, 3) (or (H, W, 4) with alpha), got {image.shape}"
        )
    if image.dtype != np.uint8:
        raise TypeError(
            f"image must have dtype uint8 (values 0..255), got {image.dtype}; "
            "convert with (255 * np.clip(img, 0, 1)).astype(np.uint8)"
        )
    return image[:, :, :3]


def rgb_to_hsv(image: np.ndarray) -> np.ndarray:
    """Convert an RGB uint8 image to HSV.

    Parameters
    ----------
    image : ndarray of shape (H, W, 3), dtype uint8
        RGB image (an alpha channel, if any, is ignored).

    Returns
    -------
    hsv : ndarray of shape (H, W, 3), dtype float32
        Hue in degrees [0, 360), saturation and value in [0, 1].

    Examples
    --------
    >>> px = np.array([[[255, 115, 0]]], dtype=np.uint8)   # the ball's orange
    >>> [round(float(v), 2) for v in rgb_to_hsv(px)[0, 0]]
    [27.06, 1.0, 1.0]
    """
    rgb = _validate_image(image).astype(np.float32) / np.float32(255.0)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    vmax = rgb.max(axis=-1)
    vmin = rgb.min(axis=-1)
    delta = vmax - vmin
    safe = np.where(delta > 0, delta, np.float32(1.0))
    hue = np.where(
        vmax == r,
        np.mod((g - b) / safe, np.float32(6.0)),
        np.where(vmax == g, (b - r) / safe + np.float32(2.0), (r - g) / safe + np.float32(4.0)),
    )
    hue = np.where(delta > 0, hue * np.float32(60.0), np.float32(0.0))
    sat = np.where(vmax > 0, delta / np.where(vmax > 0, vmax, np.float32(1.0)), np.float32(0.0))
    return np.stack([hue, sat, vmax], axis=-1).astype(np.float32)


def ball_mask(
    image: np.ndarray,
    *,
    hue_range: tuple[float, float] = BALL_HUE_RANGE,
    min_saturation: float = BALL_MIN_SATURATION,
    min_value: float = BALL_MIN_VALUE,
) -> np.ndarray:
    """Pixels whose colour is ball orange.

    Parameters
    ----------
    image : ndarray of shape (H, W, 3), dtype uint8
        RGB image.
    hue_range : (float, float)
        Accepted hue band in degrees, ``lo <= hue <= hi``.
    min_saturation, min_value : float
        Floors in [0, 1].

    Returns
    -------
    mask : ndarray of shape (H, W), dtype bool
    """
    lo, hi = float(hue_range[0]), float(hue_range[1])
    if not 0.0 <= lo < hi <= 360.0:
        raise ValueError(f"hue_range must satisfy 0 <= lo < hi <= 360 degrees, got {hue_range}")
    for name, val in (("min_saturation", min_saturation), ("min_value", min_value)):
        if not 0.0 <= float(val) <= 1.0:
            raise ValueError(f"{name} must be in [0, 1], got {val}")
    hsv = rgb_to_hsv(image)
    hue, sat, val = hsv[..., 0], hsv[..., 1], hsv[..., 2]
    return (hue >= lo) & (hue <= hi) & (sat >= min_saturation) & (val >= min_value)


def detect_ball(
    image: np.ndarray,
    *,
    min_pixels: int = 2,
    hue_range: tuple[float, float] = BALL_HUE_RANGE,
    min_saturation: float = BALL_MIN_SATURATION,
    min_value: float = BALL_MIN_VALUE,
) -> BlobDetection:
    """Find the nearest (largest) orange blob and return its image features.

    Parameters
    ----------
    image : ndarray of shape (H, W, 3), dtype uint8
        RGB image, row 0 at the top (as :class:`mujoco.Renderer` returns it).
    min_pixels : int
        Blobs smaller than this are noise; with none left, ``ball_in_view`` is False.
    hue_range, min_saturation, min_value
        Colour thresholds, see :func:`ball_mask`.

    Returns
    -------
    BlobDetection
        ``x_b = (c - W/2) / (W/2)`` and ``y_b = (H/2 - r) / (H/2)`` for the bounding-box
        centre ``(r, c)`` in continuous pixel coordinates (pixel ``k`` spans ``[k, k+1)``),
        ``w_b = (c_max - c_min + 1) / W``.

    Examples
    --------
    >>> img = np.zeros((20, 40, 3), dtype=np.uint8)
    >>> img[4:8, 30:34] = (255, 115, 0)          # a 4x4 orange square, upper right
    >>> d = detect_ball(img)
    >>> d.ball_in_view, d.x_b, d.y_b, d.w_b
    (True, 0.6, 0.4, 0.1)
    >>> detect_ball(np.zeros((20, 40, 3), dtype=np.uint8)).ball_in_view
    False
    """
    if isinstance(min_pixels, bool) or not isinstance(min_pixels, (int, np.integer)):
        raise TypeError(f"min_pixels must be an int, got {type(min_pixels)!r}")
    if min_pixels < 1:
        raise ValueError(f"min_pixels must be >= 1, got {min_pixels}")
    mask = ball_mask(
        image, hue_range=hue_range, min_saturation=min_saturation, min_value=min_value
    )
    if not mask.any():
        return _NO_BALL
    labels, n = ndimage.label(mask, structure=_EIGHT_CONNECTED)
    sizes = np.bincount(labels.ravel(), minlength=n + 1)
    sizes[0] = 0
    best = int(np.argmax(sizes))
    if sizes[best] < min_pixels:
        return _NO_BALL
    rows_sl, cols_sl = ndimage.find_objects(labels)[best - 1]
    height, width = mask.shape
    r0, r1 = rows_sl.start, rows_sl.stop
    c0, c1 = cols_sl.start, cols_sl.stop
    half_w, half_h = width / 2.0, height / 2.0
    x_b = ((c0 + c1) / 2.0 - half_w) / half_w
    y_b = (half_h - (r0 + r1) / 2.0) / half_h
    w_b = (c1 - c0) / width
    touches = r0 == 0 or c0 == 0 or r1 == height or c1 == width
    return BlobDetection(
        x_b=float(x_b),
        y_b=float(y_b),
        w_b=float(w_b),
        ball_in_view=True,
        n_pixels=int(sizes[best]),
        touches_border=bool(touches),
    )
