"""Structure statistics (glowsim.sensor.stats.structure_stats, issue 27): each on synthetic frames
with known answers, and the real captures' medians against the reference README's."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter

from glowsim.sensor.errors import SensorInputError
from glowsim.sensor.reference import capture_files, read_capture
from glowsim.sensor.stats import (StructureStats, jpeg_round_trip, structure_stats,
                                  summarise_structure)

# The reference README's structure statistics: medians over all captures of each condition
README = {
    "default_options": {"edges": 0.038, "noise": 1.30, "far_p50": 39.7, "far_p90": 87.4, "lamp_off": 0.28},
    "auto_exposure": {"edges": 0.069, "noise": 0.87, "far_p50": 65.1, "far_p90": 123.0, "lamp_off": 0.28},
}


def _grey(y: np.ndarray) -> np.ndarray:
    """An (H, W, 3) uint8 grey frame of luma y (rounded, clipped to 0–255)."""
    return np.repeat(np.clip(np.round(y), 0, 255)[..., None], 3, -1).astype(np.uint8)


def _disc(shape: tuple[int, int], row: float, col: float, radius: float) -> np.ndarray:
    yy, xx = np.mgrid[:shape[0], :shape[1]]
    return np.hypot(yy - row, xx - col) <= radius


# ----------------------------------------------------------------------------------------- noise
@pytest.mark.parametrize("sigma", [0.87, 1.30, 3.0])
def test_noise_of_a_flat_frame_is_its_noise_sigma(sigma):
    # independent noise in each channel, of a size that gives luma noise `sigma` (an 8-bit grey
    # frame with noise in Y alone is too coarse a lattice for a median at sigma ~ 1)
    norm = math.sqrt(sum(c * c for c in (0.299, 0.587, 0.114)))
    rng = np.random.default_rng(1)
    img = np.clip(np.round(45.0 + rng.normal(0.0, sigma / norm, (240, 320, 3))), 0, 255).astype(np.uint8)
    # what Y − blur(Y, 2 px) keeps of white noise: the kernel (δ − Gaussian)'s norm (≈ 0.97)
    delta = np.zeros((41, 41))
    delta[20, 20] = 1.0
    keep = math.sqrt(float(((delta - gaussian_filter(delta, 2.0)) ** 2).sum()))
    expect = keep * math.sqrt(sigma ** 2 + norm ** 2 / 12)   # plus each channel's rounding
    assert structure_stats(img).noise == pytest.approx(expect, rel=0.03)


def test_noise_counts_only_flat_dark_mid_pixels_away_from_the_lamp():
    flat = np.full((120, 160), 40.0)
    assert structure_stats(_grey(flat)).noise == pytest.approx(0.0, abs=1e-9)
    rng = np.random.default_rng(2)
    bright = _grey(120.0 + rng.normal(0.0, 2.0, (120, 160)))     # Y > 80: no pixel qualifies
    assert math.isnan(structure_stats(bright).noise)
    # noise only within 40 px of a lamp (a blown-out disc), flat beyond: the noise is not counted
    y = np.full((200, 240), 40.0)
    near = _disc(y.shape, 100, 120, 55)
    y[near] += rng.normal(0.0, 3.0, int(near.sum()))
    img = _grey(y)
    img[_disc(y.shape, 100, 120, 15)] = 255
    assert structure_stats(img).noise == pytest.approx(0.0, abs=1e-9)


# ----------------------------------------------------------------------------------------- edges
def _step(h: int, w: int, col: int, lo: float = 30.0, hi: float = 80.0) -> np.ndarray:
    """Luma lo left of column `col`, hi from it on (the edge between col − 1 and col)."""
    y = np.full((h, w), lo)
    y[:, col:] = hi
    return y


def test_edges_of_a_step_is_its_known_band():
    # a 50-code step blurred with σ = 3: the central difference at the pixel centres 0.5, 1.5, …
    # from the edge is 6.4, 5.8, 4.7, 3.4, 2.2, then 1.3 < 1.5: five columns on each side
    h, w = 240, 320
    s = structure_stats(_grey(_step(h, w, 200)))
    assert s.edges == pytest.approx(10 / w)               # no lamp: every pixel counts
    # a lamp far from the edge: its own edge is within 40 px, so only the pixels beyond count
    img = _grey(_step(h, w, 200))
    img[28:33, 28:33] = 255
    rows, cols = np.mgrid[:h, :w]
    blown = [(r, c) for r in range(28, 33) for c in range(28, 33)]
    dist = np.min([np.hypot(rows - r, cols - c) for r, c in blown], axis=0)
    away = int((dist > 40).sum())
    assert structure_stats(img).edges == pytest.approx(10 * h / away)
    flat = structure_stats(_grey(np.full((h, w), 30.0)))
    assert flat.edges == 0.0


def test_edges_next_to_the_lamp_do_not_count():
    h, w = 200, 240
    img = _grey(_step(h, w, 150))
    img[:, 130:] = 255                                    # the step's bright side blown out
    s = structure_stats(img)
    assert s.edges == 0.0                                 # the edge is within 40 px of the lamp
    img[:] = 255                                          # all blown out: no pixel is away from it
    assert math.isnan(structure_stats(img).edges)


# ----------------------------------------------------------------------------------- percentiles
def test_far_percentiles_of_a_known_ramp():
    h = 30
    y = np.tile(np.arange(256, dtype=np.float64), (h, 1))[:, :250]     # Y = column, 0–249
    s = structure_stats(_grey(y))                        # no lamp: every pixel is far
    assert s.far_p50 == pytest.approx(np.percentile(np.arange(250), 50))   # 124.5
    assert s.far_p90 == pytest.approx(np.percentile(np.arange(250), 90))
    img = _grey(y)
    img[:, :10] = 255                                    # a lamp band: distance = column − 9
    s = structure_stats(img)
    # far: distance > 80, columns 90–249 (column 89 is at exactly 80 and does not count)
    assert s.far_p50 == pytest.approx(169.5) and s.far_p90 == pytest.approx(233.1)
    img[:, :200] = 255                                   # nothing farther than 80 px
    s = structure_stats(img)
    assert math.isnan(s.far_p50) and math.isnan(s.far_p90)


# -------------------------------------------------------------------------------------- lamp_off
def test_lamp_off_of_a_disc_at_a_known_position():
    h, w = 480, 640
    img = _grey(np.full((h, w), 40.0))
    img[_disc((h, w), 100, 150, 20)] = 255
    expect = math.hypot(100 - 239.5, 150 - 319.5) / math.hypot(240, 320)
    assert structure_stats(img).lamp_off == pytest.approx(expect, rel=1e-12)
    centred = _grey(np.full((h, w), 40.0))
    centred[_disc((h, w), 239.5, 319.5, 30)] = 255
    assert structure_stats(centred).lamp_off == pytest.approx(0.0, abs=1e-12)
    corner = _grey(np.full((h, w), 40.0))
    corner[0, 0] = 255                                   # one blown pixel is a lamp here (no glint threshold)
    assert structure_stats(corner).lamp_off == pytest.approx(math.hypot(239.5, 319.5) / 400.0)
    assert math.isnan(structure_stats(_grey(np.full((h, w), 40.0))).lamp_off)   # no lamp


def test_a_blown_channel_alone_is_blown_out():
    img = _grey(np.full((120, 160), 40.0))
    img[10:20, 10:20, 0] = 250                           # red alone at 250: blown out
    assert not math.isnan(structure_stats(img).lamp_off)
    img[10:20, 10:20, 0] = 249
    assert math.isnan(structure_stats(img).lamp_off)


# ------------------------------------------------------------------------- the result, the JPEG
def test_structure_stats_is_a_frozen_record_of_five():
    s = structure_stats(_grey(np.full((60, 80), 40.0)))
    assert isinstance(s, StructureStats)
    assert list(s.as_dict()) == ["edges", "noise", "far_p50", "far_p90", "lamp_off"]
    with pytest.raises(AttributeError):
        s.edges = 1.0                                    # type: ignore[misc]
    out = summarise_structure([_grey(np.full((60, 80), v)) for v in (30.0, 40.0, 50.0)])
    assert out["images"] == 3 and out["far_p50"] == pytest.approx(40.0)
    assert math.isnan(out["lamp_off"])                   # NaN in every frame: NaN


def test_jpeg_round_trip_keeps_the_frame_and_its_statistics():
    rng = np.random.default_rng(3)
    y = _step(240, 320, 200) + rng.normal(0.0, 2.0, (240, 320))
    img = _grey(y)
    img[_disc(y.shape, 60, 60, 12)] = 255
    out = jpeg_round_trip(img)
    assert out.shape == img.shape and out.dtype == np.uint8
    assert np.abs(out.astype(float) - img).mean() < 2.0
    a, b = structure_stats(img), structure_stats(out)
    assert b.edges == pytest.approx(a.edges, rel=0.1) and b.noise == pytest.approx(a.noise, rel=0.15)
    assert b.lamp_off == pytest.approx(a.lamp_off, abs=0.01)


# --------------------------------------------------------------------------- the real captures
@pytest.mark.parametrize("folder", ["default_options", "auto_exposure"])
def test_the_real_captures_reproduce_the_reference_medians(folder):
    try:
        files = capture_files(folder)
    except SensorInputError:
        pytest.skip(f"the reference captures (../shared/reference/d435-backlit/{folder}) are not on "
                    "this machine")
    got = summarise_structure(read_capture(f) for f in files)
    assert got["images"] == len(files)
    for k, v in README[folder].items():
        assert got[k] == pytest.approx(v, rel=0.05), k


def test_far_colour_is_the_far_field_s_colour():
    """A blown-out disc in one corner, a pink band near it and a field of known colour far from
    it: far_colour sees only the far field (more than 80 px out, luma >= 10, nothing blown)."""
    from glowsim.sensor.stats import far_colour

    img = np.zeros((240, 320, 3), np.uint8)
    img[...] = (60, 30, 45)                       # the far field: R/G 2.0, B/G 1.5
    yy, xx = np.mgrid[:240, :320]
    r = np.hypot(yy - 20, xx - 20)
    img[r < 50] = (200, 60, 60)                   # a reddish ring near the lamp (within 80 px)
    img[r < 20] = 255                             # the blown-out lamp
    img[200:, 280:] = 3                           # dark pixels (luma < 10) are left out
    rg, bg = far_colour(img)
    assert rg == pytest.approx(2.0) and bg == pytest.approx(1.5)
    assert all(np.isnan(v) for v in far_colour(np.full((60, 80, 3), 40, np.uint8)))   # no lamp
