"""glowsim.sensor.stats.exposure_transfer (how code values move between two captures of one view)
and glowsim.sensor.reference.paired_files (the real captures of one pose in two conditions)."""
from __future__ import annotations

import numpy as np
import pytest

from glowsim.sensor.errors import SensorInputError
from glowsim.sensor.reference import capture_time, paired_files
from glowsim.sensor.stats import TRANSFER_BINS, exposure_transfer


def ramp_frame(h: int = 240, w: int = 320, lo: float = 8.0, hi: float = 130.0) -> np.ndarray:
    """Grey columns of constant luma from lo to hi (wide enough that the blur leaves their middles)."""
    levels = np.geomspace(lo, hi, 16)
    col = np.repeat(levels, w // 16)
    return np.repeat(np.repeat(col[None, :, None], h, 0), 3, 2)


def as_u8(x: np.ndarray) -> np.ndarray:
    return np.clip(np.round(x), 0, 255).astype(np.uint8)


def test_a_pure_gain_on_code_values_moves_every_level_alike():
    a = ramp_frame()
    out = exposure_transfer([(as_u8(a), as_u8(1.5 * a))] * 3)
    assert out["pairs"] == 3 and out["pairs_used"] == 3
    assert out["mid_ratio_quartiles"][1] == pytest.approx(1.5, rel=0.02)
    ratios = [r for r in out["relative_ratio"] if r is not None]
    assert len(ratios) >= 8
    assert all(abs(r - 1.0) < 0.07 for r in ratios)        # 8-bit rounding at the dark end


def test_a_toe_moves_the_dark_levels_further_and_a_clip_the_bright_ones_less():
    # code = 255 * x^p with a linear toe below x0; the second capture has 3x the light
    p, x0 = 1 / 3, 2e-3

    def curve(x):
        return np.where(x < x0, (x0 ** p) * x / x0, x ** p) * 255

    def inverse(y):
        v = y / 255
        return np.where(v < x0 ** p, v * x0 / x0 ** p, v ** (1 / p))

    a = ramp_frame(lo=6.0, hi=200.0)
    b = np.minimum(curve(3 * inverse(a)), 130)            # and a shoulder at 130
    out = exposure_transfer([(as_u8(a), as_u8(b))])
    rel = dict(zip([lo for lo, _ in out["bins"]], out["relative_ratio"]))
    assert rel[8.0] > 1.3                                   # in the toe: ×3 in code values
    assert rel[64.0] == pytest.approx(1.0, abs=0.05)
    assert rel[100.0] < 0.85                                # the shoulder holds the bright ones back
    assert out["mid_ratio_quartiles"][1] == pytest.approx(3 ** p, rel=0.03)


def test_pixels_near_a_blown_out_region_are_left_out_and_frames_without_mid_tones_skipped():
    a = ramp_frame()
    b = 1.5 * a
    # a blown-out square in the second frame over the mid-tone columns: those pixels do not count
    b_blown = b.copy()
    b_blown[60:180, 120:200] = 255
    out = exposure_transfer([(as_u8(a), as_u8(b_blown))])
    assert out["mid_ratio_quartiles"][1] == pytest.approx(1.5, rel=0.02)
    dark = np.full((240, 320, 3), 10.0)
    skipped = exposure_transfer([(as_u8(dark), as_u8(2 * dark))])
    assert skipped["pairs"] == 1 and skipped["pairs_used"] == 0
    assert skipped["mid_ratio_quartiles"] is None
    assert skipped["relative_ratio"] == [None] * (len(TRANSFER_BINS) - 1)


def write_jpg(path):
    from PIL import Image

    Image.fromarray(np.zeros((8, 8, 3), np.uint8)).save(path)


def test_paired_files_matches_captures_of_one_pose_by_time(tmp_path):
    for cond, names in {"default_options": ["2023-09-01_15_40_00.831859", "2023-09-01_15_44_56.694929",
                                            "2023-09-01_16_00_00.000000"],
                        "auto_exposure": ["2023-09-01_15_40_02.265204", "2023-09-01_15_44_58.132454"]}.items():
        (tmp_path / cond).mkdir()
        for n in names:
            write_jpg(tmp_path / cond / f"{n}.jpg")
    pairs = paired_files(root=tmp_path)
    assert [(a.stem[11:19], b.stem[11:19]) for a, b in pairs] == [("15_40_00", "15_40_02"),
                                                                   ("15_44_56", "15_44_58")]
    assert paired_files(root=tmp_path, window_s=1.0) == []
    assert capture_time(pairs[0][1]) - capture_time(pairs[0][0]) == pytest.approx(1.433345, abs=1e-5)


def test_a_capture_without_a_time_stamped_name_is_a_user_error(tmp_path):
    for cond in ("default_options", "auto_exposure"):
        (tmp_path / cond).mkdir()
        write_jpg(tmp_path / cond / "frame1.jpg")
    with pytest.raises(SensorInputError, match="time-stamped"):
        paired_files(root=tmp_path)


def test_the_script_exits_in_one_line_without_the_captures(repo_script, tmp_path):
    mod = repo_script("benchmarks/calibration/auto_transfer.py")
    with pytest.raises(SystemExit) as e:
        mod.main(["--reference", str(tmp_path / "nowhere")])
    assert "no reference JPEGs" in str(e.value) and "\n" not in str(e.value)
    with pytest.raises(SystemExit) as e:
        mod.main(["--sensor", "isp.no_such=1", "--reference", str(tmp_path)])
    assert "unknown sensor constant" in str(e.value)
    with pytest.raises(SystemExit) as e:
        mod.main(["--views", "0"])
    assert "at least 1 view" in str(e.value)


def test_low_shares_counts_the_default_frames_dark_levels(repo_script):
    mod = repo_script("benchmarks/calibration/auto_transfer.py")
    a = np.full((10, 10, 3), 40, np.uint8)
    a[:2] = 10                                   # 20 % below 13
    a[2:3] = 14                                  # 10 % more below 15
    b = a.copy()
    b[:5] = 5                                    # the second frame is not counted
    out = mod.low_shares([(a, b), (a, b), (np.full((10, 10, 3), 40, np.uint8), b)])
    assert out == {"13": pytest.approx(0.2), "15": pytest.approx(0.3), "25": pytest.approx(0.3)}
