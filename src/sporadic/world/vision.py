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

from collections.abc import Callable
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


def _fit_circle(px: np.ndarray, py: np.ndarray) -> tuple[float, float, float]:
    """Algebraic (Kasa) least-squares circle through points; returns (cx, cy, R)."""
    a = np.column_stack([px, py, np.ones_like(px)])
    b = -(px * px + py * py)
    (d, e, f), *_ = np.linalg.lstsq(a, b, rcond=None)
    cx, cy = -d / 2.0, -e / 2.0
    r2 = cx * cx + cy * cy - f
    return float(cx), float(cy), float(np.sqrt(max(r2, 0.0)))


def _outline_points(sub: np.ndarray, r_off: int, c_off: int, height: int,
                    width: int) -> tuple[np.ndarray, np.ndarray]:
    """Points of a blob's outline that lie on the ball's true outline if anything does.

    Occluders only remove ball pixels. Rows are hidden whole by the robot's own gripper
    bar and chassis (which cover the image from below), so each row's left and right
    extremes are true outline points, and so is each column's topmost pixel. Column
    bottoms are left out (that is where the occluders are), and so is anything on the
    image border. Coordinates are continuous pixels: pixel k spans [k, k + 1).
    """
    xs: list[np.ndarray] = []
    ys: list[np.ndarray] = []
    rows = np.flatnonzero(sub.any(axis=1))
    left = sub[rows].argmax(axis=1)
    right = sub.shape[1] - 1 - sub[rows, ::-1].argmax(axis=1)
    r_abs = rows + r_off
    keep = left + c_off > 0
    xs.append((left + c_off)[keep].astype(float))
    ys.append(r_abs[keep] + 0.5)
    keep = right + c_off < width - 1
    xs.append((right + c_off + 1)[keep].astype(float))
    ys.append(r_abs[keep] + 0.5)
    cols = np.flatnonzero(sub.any(axis=0))
    top = sub[:, cols].argmax(axis=0)
    keep = top + r_off > 0
    xs.append(cols[keep] + c_off + 0.5)
    ys.append((top + r_off)[keep].astype(float))
    del height
    return np.concatenate(xs), np.concatenate(ys)


def _complete_disc(
    outline_x: np.ndarray,
    outline_y: np.ndarray,
    aspect: Callable[[float, float, float], float] | None = None,
) -> tuple[float, float, float, float] | None:
    """Whole ball from outline points, ignoring points cut inward.

    Returns ``(cx, cy, r, rho)``: centre, vertical radius and horizontal/vertical axis
    ratio of an axis-aligned ellipse (a circle, ``rho = 1``, when ``aspect`` is None).
    ``aspect(cx, cy, r)`` gives the ratio of a ball's image extents at that place; the fit
    is a circle fit after dividing x by it.
    """
    if outline_x.size < 6:
        return None
    keep = np.ones(outline_x.size, dtype=bool)
    cx = cy = rad = 0.0
    rho = 1.0
    for _ in range(5):
        if keep.sum() < 6:
            return None
        sx = outline_x / rho
        cxs, cy, rad = _fit_circle(sx[keep], outline_y[keep])
        cx = cxs * rho
        resid = np.hypot(sx - cxs, outline_y - cy) - rad
        # a side occluder (paddle, other robot) pulls outline points inward, never out
        new_keep = resid > -1.0
        new_rho = 1.0 if aspect is None else aspect(cx, cy, rad)
        if np.array_equal(new_keep, keep) and abs(new_rho - rho) < 1e-3:
            break
        keep, rho = new_keep, new_rho
    return cx, cy, rad, rho


def _pinhole_aspect(width: int, height: int, fovx: float) -> Callable[[float, float, float], float]:
    """Ratio of horizontal to vertical image extent of a sphere seen by a pinhole camera.

    For a sphere at camera-frame direction (a, b) = (X/Z, Y/Z) with s = r/Z the extents are
    2 s sqrt(1 + a^2 - s^2) and 2 s sqrt(1 + b^2 - s^2) (over 1 - s^2, in tan units): the
    image of a ball off the axis is stretched radially, up to 1/cos 30 deg at the side
    borders of a 60 deg camera.
    """
    tx = float(np.tan(np.radians(fovx) / 2.0))
    half_w, half_h = width / 2.0, height / 2.0
    ty = tx * height / width

    def aspect(cx: float, cy: float, r: float) -> float:
        a = (cx - half_w) / half_w * tx
        b = (half_h - cy) / half_h * ty
        s2 = min((r / half_w * tx) ** 2, 0.5)
        return float(np.sqrt((1.0 + a * a - s2) / (1.0 + b * b - s2)))

    return aspect


#: Blobs at most this many pixels across (both ways) are measured by their bounding box
#: only; a circle fit on so few outline pixels is noisier than the box.
SMALL_BLOB_PX = 7


def _measure_blob(
    labels: np.ndarray,
    boxes: list,
    sizes: np.ndarray,
    seed: int,
    taken: set[int],
    min_pixels: int,
    complete: bool,
    fovx: float | None,
) -> tuple[float, float, float, list[int], bool] | None:
    """Centre (cx, cy), horizontal extent (px), member blobs and border flag of one ball.

    Returns None when the reconstructed centre lies outside the image.
    """
    height, width = labels.shape
    members = [seed]
    rows_sl, cols_sl = boxes[seed - 1]
    r0, r1, c0, c1 = rows_sl.start, rows_sl.stop, cols_sl.start, cols_sl.stop
    touches = r0 == 0 or c0 == 0 or r1 == height or c1 == width
    cx, cy, w_px = (c0 + c1) / 2.0, (r0 + r1) / 2.0, float(c1 - c0)
    big = (r1 - r0) > SMALL_BLOB_PX or (c1 - c0) > SMALL_BLOB_PX
    if not (complete and (big or touches)):
        if complete:
            # a small ball cut from the side keeps its height: the disc is as wide
            w_px = float(max(c1 - c0, r1 - r0))
        return cx, cy, w_px, members, touches
    disc = None
    aspect = None if fovx is None else _pinhole_aspect(width, height, fovx)
    for _ in range(3):
        sel = np.isin(labels[r0:r1, c0:c1], members)
        ox, oy = _outline_points(sel, r0, c0, height, width)
        disc = _complete_disc(ox, oy, aspect)
        if disc is None:
            break
        dx, dy, dr, _rho = disc
        # other blobs whose centre is inside the disc are the same ball, cut by an occluder
        more = [
            k + 1
            for k, box in enumerate(boxes)
            if box is not None
            and k + 1 not in members
            and k + 1 not in taken
            and sizes[k + 1] >= min_pixels
            and np.hypot((box[1].start + box[1].stop) / 2 - dx,
                         (box[0].start + box[0].stop) / 2 - dy) < dr
        ]
        if not more:
            break
        members += more
        r0 = min(r0, *(boxes[k - 1][0].start for k in more))
        r1 = max(r1, *(boxes[k - 1][0].stop for k in more))
        c0 = min(c0, *(boxes[k - 1][1].start for k in more))
        c1 = max(c1, *(boxes[k - 1][1].stop for k in more))
    touches = r0 == 0 or c0 == 0 or r1 == height or c1 == width
    if disc is None:
        # too few outline pixels for a fit: a sliver at the border; complete it as a
        # circle as wide as the sliver is long along the border
        cx, cy, w_px = (c0 + c1) / 2.0, (r0 + r1) / 2.0, float(c1 - c0)
        d = float(max(r1 - r0, c1 - c0))
        if c0 == 0 and c1 < width:
            cx, w_px = c1 - d / 2.0, d
        elif c1 == width and c0 > 0:
            cx, w_px = c0 + d / 2.0, d
        if r0 == 0 and r1 < height:
            cy = r1 - d / 2.0
        elif r1 == height and r0 > 0:
            cy = r0 + d / 2.0
        if not (0.0 < cx < width and 0.0 < cy < height):
            return None
        return cx, cy, w_px, members, touches
    dx, dy, dr, rho = disc
    full_x, full_y = 2.0 * dr * rho, 2.0 * dr
    # per axis: where the blob is as long as the disc the ball is whole along it, and the
    # box is exact; where it is shorter, something cut it and the disc is the estimate
    if (c1 - c0) < full_x - 1.5:
        cx, w_px = dx, full_x
    else:
        cx, w_px = (c0 + c1) / 2.0, float(c1 - c0)
    cy = dy if (r1 - r0) < full_y - 1.5 else (r0 + r1) / 2.0
    if not (0.0 < cx < width and 0.0 < cy < height):
        return None
    return cx, cy, w_px, members, touches


def detect_ball(
    image: np.ndarray,
    *,
    min_pixels: int = 2,
    complete: bool = True,
    centre_visible: bool = False,
    fovx: float | None = None,
    hue_range: tuple[float, float] = BALL_HUE_RANGE,
    min_saturation: float = BALL_MIN_SATURATION,
    min_value: float = BALL_MIN_VALUE,
) -> BlobDetection:
    """Find the nearest ball in an image and return its image features.

    Every orange blob of at least ``min_pixels`` pixels is a candidate; the nearest ball is
    the one with the widest (reconstructed) disc.

    Parameters
    ----------
    image : ndarray of shape (H, W, 3), dtype uint8
        RGB image, row 0 at the top (as :class:`mujoco.Renderer` returns it).
    min_pixels : int
        Blobs smaller than this are noise; with none left, ``ball_in_view`` is False.
    complete : bool
        Reconstruct a ball that is partly hidden (by the robot's own gripper bar and
        chassis, which cover the lower image, by a side occluder or by the image border):
        a circle is fitted to the blob's trustworthy outline (:func:`_outline_points`),
        further blobs of the same ball (a gripper bar can cut it in two) are merged, and
        along each axis on which the blob is shorter than the fitted disc the disc's
        centre and diameter replace the bounding box's. A ball whose reconstructed centre
        lies outside the image is not in view -- as for the analytic camera, which sees a
        ball when its centre is inside the field of view. With ``complete=False`` the
        bounding box of each blob is taken as is.
    centre_visible : bool
        Count a ball as seen only if a pixel next to its (reconstructed) centre is ball
        coloured: the image analogue of the analytic camera's ray to the ball centre.
        Use it when the robot's own body is not in the picture (it would hide the centre
        of a ball in the gripper).
    fovx : float, optional
        Horizontal field of view (deg) of the pinhole camera that took the image. When
        given, a reconstructed ball is an ellipse stretched as a pinhole camera stretches
        a sphere off its axis (:func:`_pinhole_aspect`), not a circle.
    hue_range, min_saturation, min_value
        Colour thresholds, see :func:`ball_mask`.

    Returns
    -------
    BlobDetection
        ``x_b = (c - W/2) / (W/2)`` and ``y_b = (H/2 - r) / (H/2)`` for the ball's centre
        ``(r, c)`` in continuous pixel coordinates (pixel ``k`` spans ``[k, k+1)``),
        ``w_b`` = its horizontal extent in pixels / W. For a ball seen whole that is the
        bounding box of its blob.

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
    boxes = ndimage.find_objects(labels)
    height, width = mask.shape
    taken: set[int] = set()
    balls = []
    for seed in np.argsort(-sizes, kind="stable"):
        seed = int(seed)
        if sizes[seed] < min_pixels:
            break
        if seed in taken:
            continue
        found = _measure_blob(labels, boxes, sizes, seed, taken, min_pixels, complete, fovx)
        if found is None:
            taken.add(seed)
            continue
        cx, cy, w_px, members, touches = found
        taken.update(members)
        if centre_visible:
            rc, cc = int(min(cy, height - 1)), int(min(cx, width - 1))
            if not mask[max(rc - 1, 0) : rc + 2, max(cc - 1, 0) : cc + 2].any():
                continue
        balls.append((w_px, cx, cy, int(sizes[members].sum()), touches))
    if not balls:
        return _NO_BALL
    w_px, cx, cy, n_px, touches = max(balls, key=lambda b: b[0])
    half_w, half_h = width / 2.0, height / 2.0
    return BlobDetection(
        x_b=float((cx - half_w) / half_w),
        y_b=float((half_h - cy) / half_h),
        w_b=float(w_px / width),
        ball_in_view=True,
        n_pixels=n_px,
        touches_border=bool(touches),
    )
