"""benchmarks/calibration/room_light_scan.py: its points, the linear re-mix of a view's light
beyond the table, and the quantiles it reports."""
from __future__ import annotations

import numpy as np
import pytest
import torch


@pytest.fixture()
def mod(repo_script):
    return repo_script("benchmarks/calibration/room_light_scan.py")


def test_points_are_three_non_negative_factors(mod):
    assert mod.parse_point("1.1,0.7,0") == (1.1, 0.7, 0.0)
    for bad in ("1,1", "1,a,1", "1,-1,1"):
        with pytest.raises(SystemExit) as e:
            mod.parse_point(bad)
        assert "LAMP,ROOM,FLOOR" in str(e.value) and "\n" not in str(e.value)


def test_the_floor_factor_scales_only_the_light_beyond_the_table(mod):
    cal = mod.cal
    t = lambda v: torch.full((3, 4, 4), float(v))   # noqa: E731
    on = [cal.View(t(1), t(2), t(3), t(4), 500.0, t(5), t(6))]
    off = [cal.View(t(10), t(20), t(30), t(40), 500.0, t(50), t(60))]
    for f in (0.0, 0.5, 1.0):
        v = mod.mixed(on, off, f)[0]
        assert float(v.core_a[0, 0, 0]) == pytest.approx(1 + 10 * f)
        assert float(v.tail_b[0, 0, 0]) == pytest.approx(4 + 40 * f)
        assert float(v.halo_b[0, 0, 0]) == pytest.approx(6 + 60 * f)
        assert v.focal_px == 500.0
    no_halo = [cal.View(t(1), t(2), t(3), t(4), None)]
    assert mod.mixed(no_halo, no_halo, 0.5)[0].halo_a is None


def test_band_quantiles_read_the_far_band(mod):
    img = np.full((480, 640, 3), 30, np.uint8)
    img[:40, :40] = 255                               # the lamp in a corner
    img[300:, 400:] = 10                              # a dark patch far from it (a fifth of the band)
    p10, p50, p90 = mod.band_quantiles([img])[-1]
    assert p10 == 10 and p50 == 30 and p90 == 30
    assert all(np.isnan(mod.band_quantiles([np.full((48, 64, 3), 30, np.uint8)])[-1]))


def test_only_the_glares_shares_and_shapes_may_be_changed(mod, tmp_path):
    for args, said in ((["--sensor", "optics.vignetting_exponent=2"], "only optics.halo_fraction"),
                       (["--sensor", "optics.halo_fraction=1.5"], "between 0 and 1"),
                       (["--sensor", "optics.halo_exponent=0"], "positive"),
                       (["--sensor", "halo_fraction"], "not a sensor change"),
                       (["--fit", "0"], "at least 1")):
        with pytest.raises(SystemExit) as e:
            mod.main(args + ["--reference", str(tmp_path)])
        assert said in str(e.value) and "\n" not in str(e.value)


def test_the_fit_loss_adds_the_band_quantiles_to_calibrates_loss(mod):
    cal = mod.cal
    stats = {"mean_y": 80.0, "frac_clipped": 0.06, "frac_dark": 0.16, "median_y": 60.0, "std_y": 40.0,
             "edges": 0.04, "noise": 1.3, "far_p50": 40.0, "far_p90": 87.0, "frac_dark_outer": 0.4,
             "detail": 3.0, "halo": None}
    bands = [[[10.0, 20.0, 30.0], [9.0, 17.0, 25.0]]] * 2
    assert mod.fit_loss(stats, stats, stats, stats, bands, bands) == pytest.approx(0.0)
    off = [[[20.0, 20.0, 30.0], [9.0, 17.0, 25.0]], bands[1]]       # one p10 twice the real
    assert mod.fit_loss(stats, stats, stats, stats, off, bands) == pytest.approx(
        mod.BAND_WEIGHT * cal._log_err2(20.0, 10.0))
    nan = [[[float("nan")] * 3, [9.0, 17.0, 25.0]], bands[1]]         # a band no frame reaches
    assert mod.fit_loss(stats, stats, stats, stats, nan, bands) == pytest.approx(0.0)
