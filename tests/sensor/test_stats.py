"""Image statistics for calibration (glowsim.sensor.stats), on synthetic images with known answers."""
from __future__ import annotations

import math

import numpy as np
import pytest

from glowsim.sensor.stats import HALO_RINGS_PX, halo_profile, image_stats, summarise_halo


def _disc_with_halo(amplitude: float, scale: float, background: float = 10.0) -> np.ndarray:
    """A blown-out disc of radius 20 px at the centre of a 200×240 grey frame, with a halo of luma
    background + amplitude·exp(−d / scale) at distance d from the disc's edge."""
    h, w, r = 200, 240, 20.0
    yy, xx = np.mgrid[:h, :w]
    rad = np.hypot(yy - h / 2, xx - w / 2)
    d = np.clip(rad - r, 0, None)
    y = background + amplitude * np.exp(-d / scale)
    img = np.repeat(np.clip(np.round(y), 0, 249)[..., None], 3, -1).astype(np.uint8)
    img[rad <= r] = 255
    return img


def test_halo_profile_follows_a_known_halo():
    img = _disc_with_halo(200.0, 20.0)
    prof = halo_profile(img)
    assert len(prof) == len(HALO_RINGS_PX)
    for (lo, hi), got in zip(HALO_RINGS_PX, prof):
        # the ring's median distance is near the middle of the ring (area grows with distance)
        expect = 10 + 200 * math.exp(-0.5 * (lo + hi) / 20.0)
        assert got == pytest.approx(expect, rel=0.15, abs=2.0)
    assert all(a > b for a, b in zip(prof, prof[1:]))          # falls off with distance


def test_a_wider_halo_gives_a_brighter_profile_and_no_halo_a_flat_one():
    narrow, wide = halo_profile(_disc_with_halo(200, 10)), halo_profile(_disc_with_halo(200, 40))
    assert all(w > n for w, n in zip(wide[1:], narrow[1:]))
    flat = halo_profile(_disc_with_halo(0.0, 10.0, background=30))
    assert flat == [30.0] * len(HALO_RINGS_PX)


def test_no_blown_out_region_no_profile():
    img = np.full((50, 60, 3), 100, np.uint8)
    img[:5, :5] = 255                      # 25 px: a glint, below the minimum
    assert halo_profile(img) is None
    assert summarise_halo([img])["images"] == 0


def test_image_stats_on_a_known_image():
    img = np.zeros((10, 10, 3), np.uint8)
    img[:2] = 255                          # 20 % blown out
    img[2:6] = (180, 100, 110)             # 40 % mid-tones, R/G 1.8, B/G 1.1
    s = image_stats(img)                   # the rest (40 %) dark
    assert s["frac_clipped"] == pytest.approx(0.2) and s["frac_dark"] == pytest.approx(0.4)
    assert s["red_green"] == pytest.approx(1.8) and s["blue_green"] == pytest.approx(1.1)


def test_dark_by_radius_counts_the_dark_pixels_of_each_ring_from_the_centre():
    from glowsim.sensor.stats import OUTER_RADIUS, RADIUS_BINS, centre_distance, dark_by_radius

    h, w = 120, 160
    r = centre_distance((h, w))
    assert r.min() < 0.01 and 0.98 < r.max() <= 1.0           # the corner pixels' centres
    img = np.full((h, w, 3), 120, np.uint8)
    img[r >= 0.75] = 5                                          # dark edges and corners only
    rings = dark_by_radius(img)
    assert len(rings) == len(RADIUS_BINS) - 1
    assert rings[:3] == [0.0, 0.0, 0.0] and rings[3:] == [1.0, 1.0]
    s = image_stats(img)
    assert OUTER_RADIUS == 0.75 and s["frac_dark_outer"] == 1.0
    assert s["frac_dark"] == pytest.approx(float((r >= 0.75).mean()))
    assert dark_by_radius(img, (0.0, 1.0)) == [pytest.approx(s["frac_dark"])]   # the whole frame
    img[(r >= 0.9)] = 120                                       # light the corners: half the band
    assert dark_by_radius(img)[3:] == [1.0, 0.0]
    assert 0.0 < image_stats(img)["frac_dark_outer"] < 1.0


def test_blown_axes_are_the_full_axes_of_a_blown_ellipse():
    """blown_axes: a filled, tilted ellipse of axes 200 x 60 px measures 200 x 60 (within 2 %);
    a smaller blown glint beside it is ignored, and a frame with only a glint has no lamp."""
    from glowsim.sensor.stats import blown_axes

    h, w = 480, 640
    yy, xx = np.mgrid[0:h, 0:w].astype(float)
    th = np.deg2rad(30)
    u = (xx - 300) * np.cos(th) + (yy - 240) * np.sin(th)
    v = -(xx - 300) * np.sin(th) + (yy - 240) * np.cos(th)
    img = np.full((h, w, 3), 40, np.uint8)
    img[(u / 100) ** 2 + (v / 30) ** 2 <= 1] = (255, 200, 200)     # red channel blown: counts
    img[10:18, 600:608] = 255                                        # a glint
    length, width = blown_axes(img)
    assert length == pytest.approx(200, rel=0.02) and width == pytest.approx(60, rel=0.02)
    glint = np.full((h, w, 3), 40, np.uint8)
    glint[10:15, 10:15] = 255
    assert blown_axes(glint) is None


def test_a_ring_no_frame_reaches_summarises_to_nan_without_a_warning():
    import warnings

    img = np.full((480, 640, 3), 40, np.uint8)
    img[:, :] = 255                        # blown out everywhere but a strip: no far ring exists
    img[:, -20:] = 40
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        med = summarise_halo([img, img])["median_luma"]
    assert med[0] == 40.0 and np.isnan(med[-1])
