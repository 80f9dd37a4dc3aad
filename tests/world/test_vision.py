"""Colour-blob vision on synthetic images with known answers (shaded discs)."""

from __future__ import annotations

import numpy as np
import pytest

from sporadic.world.vision import BlobDetection, ball_mask, detect_ball, rgb_to_hsv

BALL_RGB = np.array([1.0, 0.45, 0.0])


def _background(h: int, w: int, rng: np.random.Generator) -> np.ndarray:
    """Grey floor, blue-ish sky, a red, a yellow and a green distractor patch, plus noise."""
    img = np.empty((h, w, 3))
    img[: h // 3] = (0.55, 0.65, 0.8)
    img[h // 3 :] = (0.45, 0.45, 0.43)
    img[h // 3 : h // 3 + 4, : w // 4] = (0.9, 0.05, 0.05)  # red
    img[h // 3 : h // 3 + 4, w // 4 : w // 2] = (0.95, 0.9, 0.1)  # yellow
    img[h // 3 : h // 3 + 4, w // 2 : 3 * w // 4] = (0.1, 0.7, 0.2)  # green
    img += rng.normal(0.0, 0.02, size=img.shape)
    return img


def _draw_ball(img: np.ndarray, cx: float, cy: float, radius: float, light=(-0.4, -0.5, 0.75),
               ambient: float = 0.25, specular: float = 0.35) -> None:
    """Lambert + Phong shaded sphere with its centre at continuous pixel coords (cx, cy)."""
    h, w, _ = img.shape
    rows, cols = np.mgrid[0:h, 0:w]
    dx = (cols + 0.5 - cx) / radius
    dy = (rows + 0.5 - cy) / radius
    r2 = dx**2 + dy**2
    inside = r2 <= 1.0
    nz = np.sqrt(np.clip(1.0 - r2, 0.0, 1.0))
    lvec = np.asarray(light) / np.linalg.norm(light)
    lam = np.clip(dx * lvec[0] + dy * lvec[1] + nz * lvec[2], 0.0, 1.0)
    spec = specular * lam**20
    shade = ambient + (1.0 - ambient) * lam
    colour = BALL_RGB[None, None, :] * shade[..., None] + spec[..., None]
    img[inside] = colour[inside]


def _to_uint8(img: np.ndarray) -> np.ndarray:
    return (255 * np.clip(img, 0.0, 1.0)).round().astype(np.uint8)


def test_hsv_matches_colorsys_on_random_pixels():
    import colorsys

    rng = np.random.default_rng(0)
    px = rng.integers(0, 256, size=(1, 500, 3), dtype=np.uint8)
    hsv = rgb_to_hsv(px)[0]
    for k in range(px.shape[1]):
        h, s, v = colorsys.rgb_to_hsv(*(px[0, k] / 255.0))
        assert hsv[k, 0] == pytest.approx((h * 360.0) % 360.0, abs=1e-3) or s == 0
        assert hsv[k, 1] == pytest.approx(s, abs=1e-5)
        assert hsv[k, 2] == pytest.approx(v, abs=1e-5)


@pytest.mark.parametrize("seed", range(25))
def test_shaded_disc_centre_and_width_are_recovered(seed):
    rng = np.random.default_rng(seed)
    h, w = 120, 160
    img = _background(h, w, rng)
    radius = rng.uniform(3.0, 25.0)
    cx = rng.uniform(radius + 1, w - radius - 1)
    cy = rng.uniform(radius + 1, h - radius - 1)
    _draw_ball(img, cx, cy, radius, light=(rng.uniform(-1, 1), rng.uniform(-1, 1), 0.6))
    d = detect_ball(_to_uint8(img))
    assert d.ball_in_view
    assert not d.touches_border
    # oracle: known disc centre and diameter, within one pixel
    assert d.x_b == pytest.approx((cx - w / 2) / (w / 2), abs=1.0 / (w / 2))
    assert d.y_b == pytest.approx((h / 2 - cy) / (h / 2), abs=1.0 / (h / 2))
    assert d.w_b == pytest.approx(2 * radius / w, abs=2.0 / w)


def test_deeply_shaded_half_of_the_ball_is_still_ball():
    img = np.full((60, 80, 3), 0.4)
    _draw_ball(img, 40.0, 30.0, 15.0, light=(1.0, 0.0, 0.05), ambient=0.15, specular=0.0)
    mask = ball_mask(_to_uint8(img))
    rows, cols = np.mgrid[0:60, 0:80]
    disc = (cols + 0.5 - 40.0) ** 2 + (rows + 0.5 - 30.0) ** 2 <= 15.0**2
    # nearly every disc pixel, including the shadow side, and nothing outside
    assert (mask & disc).sum() >= 0.97 * disc.sum()
    assert not (mask & ~disc).any()


def test_no_ball_gives_flag_false_and_zeros_not_nan():
    img = _to_uint8(_background(120, 160, np.random.default_rng(3)))
    d = detect_ball(img)
    assert d == BlobDetection(0.0, 0.0, 0.0, False, 0, False)
    assert np.array_equal(d.features(), np.zeros(3))


def test_largest_of_two_balls_is_chosen():
    img = _background(120, 160, np.random.default_rng(4))
    _draw_ball(img, 30.0, 80.0, 5.0)
    _draw_ball(img, 120.0, 70.0, 14.0)
    d = detect_ball(_to_uint8(img))
    assert d.x_b == pytest.approx((120.0 - 80) / 80, abs=1 / 80)
    assert d.w_b == pytest.approx(28.0 / 160, abs=2 / 160)


def test_ball_cut_by_the_border_is_flagged_and_completed():
    img = _background(120, 160, np.random.default_rng(5))
    _draw_ball(img, 152.0, 60.0, 14.0)
    d = detect_ball(_to_uint8(img))
    assert d.ball_in_view and d.touches_border
    # the circle through the visible outline gives back the whole ball
    assert d.x_b == pytest.approx((152.0 - 80) / 80, abs=1.5 / 80)
    assert d.w_b == pytest.approx(28.0 / 160, abs=2.0 / 160)
    raw = detect_ball(_to_uint8(img), complete=False)
    assert raw.x_b + raw.w_b <= 1.0 + 1e-9 and raw.w_b < d.w_b


def test_ball_with_centre_outside_the_frame_is_not_in_view():
    img = _background(120, 160, np.random.default_rng(6))
    _draw_ball(img, 166.0, 60.0, 14.0)  # centre beyond the right border, a sliver inside
    assert not detect_ball(_to_uint8(img)).ball_in_view
    assert detect_ball(_to_uint8(img), complete=False).ball_in_view


@pytest.mark.parametrize("seed", range(5))
def test_ball_cut_in_two_by_a_bar_and_hidden_below_is_reconstructed(seed):
    """The robot's gripper bar crosses a close ball and its chassis hides the bottom."""
    rng = np.random.default_rng(seed)
    img = _background(120, 160, rng)
    cx, cy, radius = rng.uniform(50, 110), rng.uniform(70, 85), rng.uniform(22, 35)
    _draw_ball(img, cx, cy, radius)
    bar = int(cy - rng.uniform(0, 8))
    img[bar : bar + 7] = (0.12, 0.12, 0.12)  # gripper bar
    img[int(cy + 0.6 * radius) :] = (0.2, 0.2, 0.25)  # chassis top plate
    d = detect_ball(_to_uint8(img))
    assert d.x_b == pytest.approx((cx - 80) / 80, abs=2.0 / 80)
    assert d.y_b == pytest.approx((60 - cy) / 60, abs=2.5 / 60)
    assert d.w_b == pytest.approx(2 * radius / 160, abs=3.0 / 160)


def test_centre_visible_rejects_a_ball_whose_centre_is_hidden():
    img = _background(120, 160, np.random.default_rng(7))
    _draw_ball(img, 60.0, 50.0, 12.0)
    img[44:80, 50:75] = (0.3, 0.3, 0.35)  # another robot in front of the lower part
    assert detect_ball(_to_uint8(img)).ball_in_view
    assert not detect_ball(_to_uint8(img), centre_visible=True).ball_in_view


def test_nearest_ball_is_the_widest_disc_not_the_most_pixels():
    img = _background(120, 160, np.random.default_rng(8))
    _draw_ball(img, 40.0, 60.0, 20.0)
    img[45:120, 20:60] = (0.3, 0.3, 0.35)  # most of the near ball hidden
    _draw_ball(img, 120.0, 50.0, 10.0)
    d = detect_ball(_to_uint8(img))
    assert d.x_b == pytest.approx((40.0 - 80) / 80, abs=2.0 / 80)
    assert d.w_b == pytest.approx(40.0 / 160, abs=3.0 / 160)


def test_single_noise_pixel_is_not_a_ball():
    img = np.zeros((40, 40, 3), dtype=np.uint8)
    img[10, 10] = (255, 115, 0)
    assert not detect_ball(img).ball_in_view
    assert detect_ball(img, min_pixels=1).ball_in_view


def test_rgba_image_is_accepted():
    img = np.zeros((20, 20, 4), dtype=np.uint8)
    img[5:9, 5:9] = (255, 115, 0, 255)
    assert detect_ball(img).ball_in_view


@pytest.mark.parametrize(
    ("image", "exc", "match"),
    [
        (np.zeros((10, 10), dtype=np.uint8), ValueError, "shape"),
        (np.zeros((10, 10, 3), dtype=np.float64), TypeError, "uint8"),
        ([[0, 0, 0]], TypeError, "ndarray"),
    ],
)
def test_bad_images_raise_clear_errors(image, exc, match):
    with pytest.raises(exc, match=match):
        detect_ball(image)


def test_bad_thresholds_raise_clear_errors():
    img = np.zeros((4, 4, 3), dtype=np.uint8)
    with pytest.raises(ValueError, match="hue_range"):
        ball_mask(img, hue_range=(50.0, 10.0))
    with pytest.raises(ValueError, match="min_saturation"):
        ball_mask(img, min_saturation=1.5)
    with pytest.raises(ValueError, match="min_pixels"):
        detect_ball(img, min_pixels=0)
