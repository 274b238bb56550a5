"""benchmarks/calibration/dark_pixels.py: the off-table mask of a view, the dark map's radial
bands, and the scaled-render ablation that writes a copy and never the source."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from glowsim.scene.views import ViewPose


@pytest.fixture()
def mod(repo_script):
    return repo_script("benchmarks/calibration/dark_pixels.py")


def straight_down(height: float) -> ViewPose:
    return ViewPose(index=0, origin=(0.0, 0.0, height), target=(0.0, 0.0, 0.0), up=(0.0, 1.0, 0.0),
                    radius=height, elevation_deg=90.0, azimuth_deg=0.0, roll_deg=0.0)


def test_a_camera_straight_down_sees_the_table_footprint_the_pinhole_gives(mod):
    # at height h with a horizontal field of view f, the frame covers 2 h tan(f/2) across; a
    # table narrower than that leaves exactly the rest of the frame off the table
    w, h_px, fov, height = 64, 48, 60.0, 1.0
    across = 2 * height * math.tan(math.radians(fov / 2))
    down = across * h_px / w
    half = (across / 4, down / 2 + 1.0)          # half the frame's width, all of its height
    m = mod.table_miss_mask(straight_down(height), w, h_px, fov, half)
    assert m[:, : w // 4].all() and m[:, -w // 4:].all() and not m[:, w // 4 + 1: -w // 4 - 1].any()
    assert m.mean() == pytest.approx(0.5, abs=2 / w)
    assert not mod.table_miss_mask(straight_down(height), w, h_px, fov, (10.0, 10.0)).any()


def test_a_camera_looking_at_the_horizon_misses_the_table_above_it(mod):
    pose = ViewPose(index=0, origin=(0.0, -2.0, 0.3), target=(0.0, 0.0, 0.3), up=(0.0, 0.0, 1.0),
                    radius=2.0, elevation_deg=0.0, azimuth_deg=0.0, roll_deg=0.0)
    m = mod.table_miss_mask(pose, 32, 24, 60.0, (5.0, 5.0))
    assert m[:12].all()                           # the upper half looks up: never the table
    assert not m[-1].all()                        # the bottom row lands on it


def test_band_shares_locate_dark_corners(mod):
    from glowsim.sensor.stats import centre_distance

    r = centre_distance((48, 64))
    dark = (r > 0.9).astype(float)
    bands = mod.band_shares(dark)
    assert [b["share_of_dark"] for b in bands][:3] == [0.0, 0.0, 0.0]
    assert bands[-1]["share_of_dark"] == pytest.approx(1.0)
    assert sum(b["share_of_dark"] for b in bands) == pytest.approx(1.0)


def test_lamp_distance_quantiles_follow_the_fall_off_from_the_blown_out_region(mod):
    """A blown-out square at the left edge and a grey level that steps down with the distance from
    it: each band's quantiles are its own level, its dark fraction whether that level is dark;
    a frame without a blown-out region is left out."""
    from glowsim.sensor.stats import distance_from_blown

    img = np.zeros((480, 640, 3), np.uint8)
    img[200:280, :20] = 255
    dist = distance_from_blown(img)
    levels = ((80, 160, 120), (160, 240, 60), (240, 320, 30), (320, 1e4, 10))
    for lo, hi, v in levels:
        img[(dist > lo) & (dist <= hi)] = v
    none = np.full((480, 640, 3), 40, np.uint8)                     # no lamp: not counted
    bands = mod.lamp_distance_quantiles([img, none])
    assert [b["band_px"] for b in bands] == [[lo, hi] for lo, hi, _ in levels]
    for b, (_, _, v) in zip(bands, levels):
        assert list(b["luma_quantiles"].values()) == pytest.approx([v] * 5, abs=0.5)
        assert b["dark_fraction"] == (1.0 if v < 25 else 0.0)
    assert bands[0]["pixels"] == int(((dist > 80) & (dist <= 160)).sum())
    assert mod.lamp_distance_quantiles([none])[0]["luma_quantiles"] is None


def test_scaled_renders_change_only_the_off_table_pixels_of_a_copy(mod, tmp_path):
    from glowsim.imageio import read_exr, write_exr

    src = tmp_path / "src"
    (src / "view_000").mkdir(parents=True)
    img = np.full((24, 32, 3), 2.0, np.float32)
    write_exr(src / "view_000" / "hdr.exr", img)
    pose = straight_down(1.5)     # 1.73 m across: wider than the 1.2 m table
    (src / "view_000" / "meta.json").write_text(json.dumps({"pose": pose.to_dict()}))
    (src / "manifest.json").write_text(json.dumps({"sha256": {"view_000/hdr.exr": "x"}}))
    before = (src / "view_000" / "hdr.exr").read_bytes()
    fr = mod.write_scaled_renders(src, tmp_path / "dst", 0.25, 60.0)
    out = read_exr(tmp_path / "dst" / "view_000" / "hdr.exr")
    off = mod.table_miss_mask(pose, 32, 24, 60.0)
    assert 0 < off.mean() < 1 and fr[0] == pytest.approx(off.mean())
    np.testing.assert_allclose(out[off], 0.5)
    np.testing.assert_allclose(out[~off], 2.0)
    assert (src / "view_000" / "hdr.exr").read_bytes() == before
    assert json.loads((tmp_path / "dst" / "manifest.json").read_text())["sha256"]["view_000/hdr.exr"] != "x"
    with pytest.raises(SystemExit, match="exists"):
        mod.write_scaled_renders(src, tmp_path / "dst", 0.25, 60.0)


def test_bad_arguments_are_one_line_errors(mod, tmp_path):
    with pytest.raises(SystemExit, match="go together"):
        mod.main(["--floor-factor", "0.5"])
    with pytest.raises(SystemExit, match="must be >= 0"):
        mod.main(["--floor-factor", "-1", "--write-renders", str(tmp_path / "x")])
    with pytest.raises(SystemExit, match="no JPEG captures"):
        mod.main(["--reference", str(tmp_path)])


def test_the_table_the_mask_assumes_is_the_benchmark_scene_s(mod):
    # TABLE_HALF is the half size of the `table` rectangle of the benchmark scene (a Mitsuba
    # rectangle spans [-1, 1]^2 before its scale): a resized table makes the mask wrong
    import xml.etree.ElementTree as ET

    from glowsim.paths import REPO_ROOT

    root = ET.parse(REPO_ROOT / "scenes" / "tabletop_backlit.xml").getroot()
    table = next(s for s in root.iter("shape") if s.get("id") == "table")
    scale = table.find("transform").find("scale")
    assert (float(scale.get("x")), float(scale.get("y"))) == mod.TABLE_HALF
    assert len(table.find("transform")) == 1        # scaled only: centred at the origin, at z = 0


def test_by_lamp_distance_uses_the_reference_and_names_a_missing_default_folder(mod, tmp_path, capsys):
    """--bench: the auto row's real frames are --reference's own captures; without the default
    captures beside them, a one-line exit that names the folder, and no JSON written."""
    from PIL import Image

    frame = np.full((480, 640, 3), 30, np.uint8)
    frame[200:280, 300:340] = 255                                    # a lamp: a blown-out region
    auto = tmp_path / "ref" / "my_auto"                              # not the default name
    auto.mkdir(parents=True)
    Image.fromarray(frame).save(auto / "a.jpg", quality=95)
    bench = tmp_path / "bench"
    for cond in ("default", "auto"):
        (bench / "images" / cond).mkdir(parents=True)
        for i in range(83):
            Image.fromarray(frame).save(bench / "images" / cond / f"view_{i:03d}.png")
    args = ["--reference", str(auto), "--bench", str(bench), "--json", str(tmp_path / "d.json")]
    with pytest.raises(SystemExit, match=r"no JPEG captures in .*default_options; put the default"):
        mod.main(args)
    assert not (tmp_path / "d.json").exists()
    (tmp_path / "ref" / "default_options").mkdir()
    Image.fromarray(frame).save(tmp_path / "ref" / "default_options" / "d.jpg", quality=95)
    assert mod.main(args) == 0
    out = json.loads((tmp_path / "d.json").read_text())["by_lamp_distance"]
    assert out["auto"]["real"][0]["pixels"] == out["auto"]["simulated"][0]["pixels"] // 83 > 0
