"""benchmarks/experiments/light_falloff.py: luma and dark pixels by distance from the lamp."""
from __future__ import annotations

import numpy as np
import pytest


@pytest.fixture
def falloff(repo_script):
    return repo_script("benchmarks/experiments/light_falloff.py")


def _lamp_frame(slope: float) -> np.ndarray:
    """A 480x640 frame: a white disc of radius 20 px at (240, 200), luma falling linearly with the
    distance from the disc's edge (200 at the edge, `slope` codes per pixel), grey."""
    yy, xx = np.mgrid[:480, :640]
    d = np.hypot(yy - 240, xx - 200)
    img = np.clip(200 - slope * (d - 20), 0, 255)
    img[d <= 20] = 255
    return np.repeat(img[..., None], 3, -1).round().astype(np.uint8)


def test_rings_measure_the_falloff(falloff):
    p = falloff.ring_profile(_lamp_frame(0.5))
    # ring 64-128 px from the disc: luma 200 - 0.5 d, median at d ~ 96 -> ~152
    assert p["median_y"][1] == pytest.approx(200 - 0.5 * 96, abs=3)
    # dark (Y < 25) from 350 px: none near the lamp, part of the 256-384 ring, all beyond
    assert p["dark"][0] == 0 and 0 < p["dark"][4] < 0.5 and p["dark"][5] == 1
    steep, flat = falloff.ring_profile(_lamp_frame(0.8)), falloff.ring_profile(_lamp_frame(0.2))
    assert steep["dark"][3] > flat["dark"][3] and flat["median_y"][4] > steep["median_y"][4]
    assert sum(p["share"]) == pytest.approx(1 - (np.pi * 20 ** 2 + 1) / (480 * 640), abs=2e-3)


def test_luma_bands_divide_the_frame(falloff):
    img = _lamp_frame(0.5)
    b = falloff.luma_bands(img)
    assert len(b) == len(falloff.BANDS) + 1 and sum(b) == pytest.approx(1.0)
    assert b[-1] == pytest.approx((np.pi * 20 ** 2) / (480 * 640), rel=0.05)   # the white disc
    # luma 200 - 0.5 (d - 20): 150-250 for d in (20, 120], the nearest band to the lamp
    d = np.hypot(*np.mgrid[:480, :640] - np.array([240, 200])[:, None, None])
    assert b[4] == pytest.approx(((d > 20) & (d < 120)).mean(), abs=0.01)
    assert falloff.luma_bands(np.full((8, 8, 3), 30, np.uint8)) == [0, 1, 0, 0, 0, 0]


def test_no_lamp_no_profile(falloff):
    assert falloff.ring_profile(np.full((48, 64, 3), 100, np.uint8)) is None


def test_summary_is_the_median_per_ring(falloff):
    a, b, c = (falloff.ring_profile(_lamp_frame(s)) for s in (0.2, 0.5, 0.8))
    s = falloff.summarise([a, b, c])
    assert s["median_y"] == pytest.approx(b["median_y"], nan_ok=True)


def test_a_user_mistake_is_one_line_and_writes_nothing(falloff, tmp_path):
    out = tmp_path / "r.json"
    with pytest.raises(SystemExit, match=r"^--protocol nosuch: unknown protocol 'nosuch'"):
        falloff.main(["--protocol", "nosuch", "--reference", str(tmp_path), "--out", str(out)])
    with pytest.raises(SystemExit, match=r"^--reference .*: no such folder"):
        falloff.main(["--reference", str(tmp_path / "missing"), "--out", str(out)])
    with pytest.raises(SystemExit, match=r"^--views 0: give at least 1"):
        falloff.main(["--views", "0", "--reference", str(tmp_path), "--out", str(out)])
    assert not out.exists()
