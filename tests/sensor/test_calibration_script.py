"""The calibration script's statistics and its hooks into the preset (the fit itself is a
benchmark run, see docs/sensor-model.md)."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture
def cal(repo_script):
    """benchmarks/calibration/calibrate.py, imported by path."""
    return repo_script("benchmarks/calibration/calibrate.py")


def test_image_statistics(cal):
    img = np.zeros((10, 10, 3), np.uint8)
    img[:2] = 255                       # 20 % clipped
    img[2:5] = (100, 100, 100)          # 30 % mid grey, the remaining 50 % black
    s = cal.image_stats(img)
    assert s["frac_clipped"] == pytest.approx(0.2) and s["frac_dark"] == pytest.approx(0.5)
    assert s["mean_y"] == pytest.approx(0.2 * 255 + 0.3 * 100)
    summary = cal.summarise([s, cal.image_stats(np.full((4, 4, 3), 30, np.uint8)), s])
    assert summary["frac_dark"] == pytest.approx(0.5) and summary["images"] == 3


def test_preset_block_is_what_the_script_rewrites():
    text = (REPO / "glowsim" / "sensor" / "presets.py").read_text()
    for name in ("D435_RADIOMETRIC_CONSTANT", "D435_GLARE_FRACTION", "D435_GLARE_EXPONENT",
                 "D435_GAMMA_REFERENCE", "D435_VIGNETTING_EXPONENT"):
        assert len(re.findall(rf"^{name} = .*$", text, flags=re.M)) == 1, name


def test_simulate_mixes_the_glare_components(cal, tmp_path):
    from glowsim.sensor.synthetic import backlit_hdr

    lit = [backlit_hdr(32, 48, seed=1)]
    dark = [backlit_hdr(32, 48, seed=1, lamp_radiance=0.0)]
    views = cal.split_views(lit, dark, 100.0, [None], beta=2.0)
    c = {"radiometric_constant": 5e4, "glare_fraction": 0.2, "gamma_reference": 3.0, "lamp_radiance": 100.0}
    a = cal.simulate(views, c)[0]
    b = cal.simulate(views, dict(c, glare_fraction=0.0))[0]
    assert a.shape == (32, 48, 3) and a.dtype == np.uint8
    assert cal.image_stats(a)["frac_dark"] < cal.image_stats(b)["frac_dark"]   # glare lifts shadows
    auto = cal.simulate(views, c, auto=True)[0]
    assert cal.image_stats(auto)["mean_y"] != cal.image_stats(a)["mean_y"]    # the AE moved
    cal.figure({"real": [a, b], "simulated": [b, a]}, tmp_path / "f.png")
    assert (tmp_path / "f.png").stat().st_size > 0


def test_the_wide_halo_mixes_in_only_with_its_share(cal):
    """Views split with a halo shape carry its convolutions; at η_h = 0 the captures are those of
    views without it, and with η_h the far field gets the lamp's light."""
    from glowsim.sensor.synthetic import backlit_hdr

    lit = [backlit_hdr(120, 160, seed=1)]
    dark = [backlit_hdr(120, 160, seed=1, lamp_radiance=0.0)]
    plain = cal.split_views(lit, dark, 100.0, [None], beta=3.0, core_px=3.0)
    wide = cal.split_views(lit, dark, 100.0, [None], beta=3.0, core_px=3.0, halo=(150.0, 3.0))
    assert plain[0].halo_a is None and wide[0].halo_b is not None
    c = {"radiometric_constant": 5e4, "glare_fraction": 0.2, "gamma_reference": 3.0, "lamp_radiance": 100.0}
    assert np.array_equal(cal.simulate(plain, c)[0], cal.simulate(wide, dict(c, halo_fraction=0.0))[0])
    a = cal.image_stats(cal.simulate(wide, dict(c, halo_fraction=0.0))[0])
    b = cal.image_stats(cal.simulate(wide, dict(c, halo_fraction=0.2))[0])
    assert b["frac_dark"] < a["frac_dark"]
    assert cal.halo_shape((150.0, 3.0)) == {"halo_px": 150.0, "halo_exponent": 3.0}


@pytest.mark.parametrize("args,message", [
    (["--halo", "0", "3"], r"^calibrate: --halo 0 3: the halo's radius and exponent"),
    (["--colour-only"], r"^calibrate: --colour-only needs --start-from FILE --start-all"),
    (["--hold-camera", "--beta", "2"], r"^calibrate: --hold-camera holds the glare and the vignetting"),
    (["--apply", "earlier.json", "--no-fit"], r"^calibrate: --apply measures an earlier result's constants"),
    (["--sensor", "optics.halo_exponent=8"], r"^calibrate: --sensor changes the preset that --no-fit measures"),
    (["--no-fit", "--sensor", "pixel.read_noise=false"], r"^calibrate: --sensor pixel.read_noise: --no-fit measures only"),
    (["--no-fit", "--sensor", "optics.halo_exponent"], r"^calibrate: --sensor 'optics.halo_exponent' is not a sensor change"),
])
def test_a_bad_option_is_one_line_and_writes_nothing(cal, tmp_path, monkeypatch, args, message):
    """A bad --halo shape, or --colour-only without its constants: one line, nothing written."""
    out = tmp_path / "r.json"
    monkeypatch.setattr("sys.argv", ["calibrate.py", "--synthetic", "1", *args,
                                     "--out", str(out), "--figure", str(tmp_path / "f.png")])
    with pytest.raises(SystemExit, match=message):
        cal.main()
    assert not out.exists() and not (tmp_path / "f.png").exists()


def test_the_script_runs_end_to_end_on_a_stand_in(cal, tmp_path, monkeypatch):
    if not cal.REFERENCE.exists():
        pytest.skip("the reference captures (../shared/reference) are not on this machine")
    monkeypatch.setattr("sys.argv", ["calibrate.py", "--synthetic", "1", "--max-evals", "4", "--beta", "2.0",
                                     "--out", str(tmp_path / "r.json"), "--figure", str(tmp_path / "f.png")])
    cal.main()
    import json

    result = json.loads((tmp_path / "r.json").read_text())
    assert set(result["fitted"]) >= {"radiometric_constant", "glare_fraction", "glare_tint", "glare_exponent"}
    assert result["reference"]["images"] == 84 and (tmp_path / "f.png").exists()
    assert result["reference_auto"]["images"] == 83
    rows = {(r["condition"], r["statistic"]) for r in result["table"]}
    assert ("auto", "red_green") in rows and ("default", "halo 0-8 px") in rows


def test_lamp_rgb_scales_the_renders_own_lamp(cal):
    """The scene value the script prints: the render's lamp (grey, or the scene's own colour) times
    the fitted level, recoloured by the fitted raw factors; a raw factor of 1 keeps the colour."""
    own = (515.8, 111.3, 131.2)
    assert cal.lamp_rgb({"lamp_radiance": 1.1}, own) == pytest.approx(tuple(1.1 * v for v in own), rel=1e-6)
    assert cal.lamp_rgb({"lamp_radiance": 50.0}) == pytest.approx((50.0, 50.0, 50.0), rel=1e-6)
    m = np.asarray(cal.preset("d435").isp.camera_matrix)
    redder = cal.lamp_rgb({"lamp_radiance": 1.0, "lamp_colour_raw": (1.2, 1.0, 0.9)}, own)
    raw0, raw1 = m @ np.asarray(own), m @ np.asarray(redder)
    assert raw1 / raw0 == pytest.approx((1.2, 1.0, 0.9), rel=1e-6)


def test_detail_enters_the_loss_only_with_a_weight(cal):
    ref = {"mean_y": 80.0, "frac_clipped": 0.06, "frac_dark": 0.16, "median_y": 60.0, "std_y": 62.0,
           "detail": 3.2}
    sim = dict(ref, detail=1.6)                        # everything right but half the detail
    assert cal.loss_of(sim, ref) == pytest.approx(0.0)
    assert cal.loss_of(sim, ref, detail_weight=2.0) == pytest.approx(2.0 * np.log(2.0) ** 2)


def test_where_profile_finds_structure_in_the_band_that_has_it(repo_script):
    mod = repo_script("benchmarks/calibration/detail_vs_glare.py")
    img = np.full((240, 480, 3), 60, np.uint8)
    img[100:140, 40:80] = 255                          # the blown-out lamp
    yy, xx = np.mgrid[0:240, 0:480]
    checker = ((yy // 6 + xx // 6) % 2).astype(bool) & (xx >= 360)   # texture > 280 px away
    img[checker] = 100
    near, _, mid, _, far, far_share, far_median = mod.where_profile(img)
    assert far > 2.0 and mid < 0.5 and far > 10 * mid
    assert 0.3 < far_share < 0.7 and far_median == 60.0
    assert mod.where_profile(np.full((64, 64, 3), 60, np.uint8)) is None   # no lamp, no bands


def test_the_vignetting_exponent_darkens_the_border_and_enters_the_fit(cal):
    """simulate applies the constants' cos^n θ (n = 0: none); with fit_vignetting the exponent is
    fitted (within its bounds) and the border's dark fraction is in the loss."""
    from glowsim.sensor.synthetic import backlit_hdr

    lit = [backlit_hdr(96, 128, seed=1)]
    dark = [backlit_hdr(96, 128, seed=1, lamp_radiance=0.0)]
    views = cal.split_views(lit, dark, 100.0, [40.0], beta=2.0)     # a wide lens: strong cos^n
    c = {"radiometric_constant": 3e4, "glare_fraction": 0.05, "gamma_reference": 3.0,
         "lamp_radiance": 100.0}
    flat, strong = (cal.image_stats(cal.simulate(views, dict(c, vignetting_exponent=n))[0])
                    for n in (0.0, 4.0))
    assert strong["frac_dark_outer"] > flat["frac_dark_outer"]
    assert strong["mean_y"] < flat["mean_y"]
    ref = dict(cal.measure(cal.simulate(views, dict(c, vignetting_exponent=4.0))))
    assert ref["frac_dark_outer"] > 0                              # a dark border to fit
    assert cal.loss_of(dict(ref, frac_dark_outer=2 * ref["frac_dark_outer"]), ref) == pytest.approx(
        cal.loss_of(ref, ref))                                     # not in the loss by default
    assert cal.loss_of(dict(ref, frac_dark_outer=2 * ref["frac_dark_outer"]), ref,
                       outer_dark=True) == pytest.approx(cal.loss_of(ref, ref) + np.log(2) ** 2)
    values, _, _ = cal.fit(views, ref, 100.0, False, False, dict(c, vignetting_exponent=3.0), 12,
                           fit_vignetting=True)
    lo, hi = cal.VIGNETTING_BOUNDS
    assert lo <= values["vignetting_exponent"] <= hi and values["vignetting_exponent"] != 3.0


def test_write_scene_holds_the_camera_constant_and_moves_the_light(cal, tmp_path):
    """K·L is what a fit determines: --write-scene puts K_fit / K_camera into the scene's lamp and
    ambient, so the product (what the camera sees) is unchanged and K stays the preset's."""
    scene = tmp_path / "s.xml"
    scene.write_text('<scene version="3.0.0">\n    <default name="ambient" value="0.02"/>\n'
                     '    <default name="lamp_radiance" value="1, 1, 1"/>\n</scene>\n')
    values = {"radiometric_constant": 4000.0, "lamp_radiance": 100.0, "ambient_scale": 2.0,
              "lamp_colour_raw": (1.0, 1.0, 1.0)}
    assert cal.scene_ambient(scene) == (0.02, 0.02, 0.02)              # a grey value
    lamp, amb = cal.write_scene(values, scene, (1.0, 1.0, 1.0), cal.scene_ambient(scene), 1000.0)
    assert values["radiometric_constant"] == 1000.0 and values["ambient_scale"] == 1.0
    assert lamp == pytest.approx((400.0, 400.0, 400.0), rel=1e-6)       # 100 × 4000 / 1000
    assert amb == pytest.approx((0.16, 0.16, 0.16))                     # 0.02 × 2 × 4
    text = scene.read_text()
    assert 'name="ambient" value="0.16, 0.16, 0.16"' in text and 'value="400, 400, 400"' in text
    assert cal.scene_ambient(scene) == pytest.approx((0.16, 0.16, 0.16))
    # a coloured room light (the benchmark scene's: the lamp's colour) keeps its colour
    values = {"radiometric_constant": 2000.0, "lamp_radiance": 100.0, "ambient_scale": 0.5,
              "lamp_colour_raw": (1.0, 1.0, 1.0)}
    _, amb = cal.write_scene(values, scene, (1.0, 1.0, 1.0), (0.5, 0.1, 0.1), 1000.0)
    assert amb == pytest.approx((0.5, 0.1, 0.1))
    assert cal.scene_ambient(scene) == pytest.approx((0.5, 0.1, 0.1))


def test_a_statistic_out_of_reach_costs_a_bounded_amount(cal):
    """A fraction the model leaves at 0 must not rule the fit: each log-error is capped."""
    assert cal._log_err2(0.0, 0.036) == pytest.approx(cal.LOG_ERR_CAP ** 2)
    assert cal._log_err2(1.2, 1.0) == pytest.approx(np.log(1.2) ** 2)
    ref = {"mean_y": 80.0, "frac_clipped": 0.06, "frac_dark": 0.16, "median_y": 60.0, "std_y": 62.0}
    far = dict(ref, frac_dark=0.0)
    assert cal.loss_of(far, ref) == pytest.approx(cal.LOG_ERR_CAP ** 2)


def test_the_table_reports_the_blown_out_region_s_length_and_width(cal):
    """measure() carries the median blown-out length and width (blown_axes), and the comparison
    reports them against the real ones without making them a bar."""
    img = np.full((96, 128, 3), 40, np.uint8)
    img[40:56, 24:104] = 255                                    # an 80 x 16 px bar
    m = cal.measure([img, img])
    assert m["lamp_length"] == pytest.approx(80 * 4 / np.sqrt(12), rel=0.02)
    assert m["lamp_width"] == pytest.approx(16 * 4 / np.sqrt(12), rel=0.05)
    m = {k: (v if not isinstance(v, float) or v > 0 else 1.0) for k, v in m.items()}  # no 0 to divide by
    rows = cal.comparison(m, dict(m, lamp_length=2 * m["lamp_length"]), m, m)
    row = next(r for r in rows if r["condition"] == "default" and r["statistic"] == "lamp_length")
    assert row["error"] == pytest.approx(1.0) and not row["ok"] and not row["bar"]


def test_lamp_shape_summarises_the_blown_out_region(repo_script):
    """benchmarks/calibration/lamp_shape.py: medians over images of the blown-out fraction and of
    the largest blown-out region's length and width; a frame without a lamp counts in the fraction
    only."""
    mod = repo_script("benchmarks/calibration/lamp_shape.py")
    bar = np.full((96, 128, 3), 40, np.uint8)
    bar[40:56, 24:104] = 255                                    # 80 x 16 px
    empty = np.full((96, 128, 3), 40, np.uint8)
    s = mod.summary([bar, bar, empty])
    assert s["images"] == 3 and s["with_lamp"] == 2
    assert s["blown_out"] == pytest.approx(80 * 16 / (96 * 128))
    assert s["length_px"] == pytest.approx(80 * 4 / np.sqrt(12), rel=0.02)
    assert s["width_px"] == pytest.approx(16 * 4 / np.sqrt(12), rel=0.05)


def test_table_reflectance_inverts_the_tone_curve(repo_script):
    """benchmarks/calibration/table_reflectance.py: patch lumas, and the reflectance a code ratio
    implies through y = x^(1/3): a table of 1/8 the board's radiance reads at half its code."""
    mod = repo_script("benchmarks/calibration/table_reflectance.py")
    img = np.zeros((480, 640, 3), np.uint8)
    img[:, 320:] = 200
    assert mod.patch_luma(img, (330, 10)) == pytest.approx(200.0)
    assert mod.patch_luma(img, (100, 10)) == 0.0
    assert mod.reflectance_bound(50.0, 100.0, 0.8) == pytest.approx(0.1)
    with pytest.raises(ValueError, match="leaves"):
        mod.patch_luma(img, (635, 10))
    board, table = mod.PATCHES["board"], mod.PATCHES["table"]
    frame = np.full((480, 640, 3), 40, np.uint8)
    for x, y in board:
        frame[y:y + 12, x:x + 12] = 80
    r = mod.measure(frame)
    assert r["board_luma"] == pytest.approx(80.0) and r["code_ratio"] == [0.5] * len(table)
    assert r["reflectance_bound"] == [pytest.approx(0.1)] * len(table)


def test_veil_ablation_summarises_dark_and_far_field(repo_script):
    """benchmarks/calibration/veil_ablation.py: medians over frames of the dark fractions and of
    the far field's percentiles; a dark frame with a small lamp has its dark pixels counted."""
    mod = repo_script("benchmarks/calibration/veil_ablation.py")
    frame = np.full((240, 320, 3), 10, np.uint8)
    frame[:, 160:] = 100
    frame[110:130, 150:170] = 255                         # the lamp
    s = mod.summary([frame, frame, frame])
    assert s["frac_dark"] == pytest.approx((160 * 240 - 10 * 20) / (240 * 320), rel=1e-6)
    from scipy import ndimage
    far = ndimage.distance_transform_edt(frame.max(axis=2) < 250) > 80
    y = (frame.astype(float) @ [0.299, 0.587, 0.114])[far]
    assert s["far_p50"] == pytest.approx(np.percentile(y, 50), abs=0.6)
    assert s["far_p90"] == pytest.approx(np.percentile(y, 90), abs=0.6)
    assert 0.0 < s["frac_dark_outer"] < 1.0 and s["mean_y"] > 10.0


def test_colour_only_moves_the_lamp_colour_and_keeps_the_constants(cal, tmp_path, monkeypatch):
    """--colour-only: the start's K, η and room light as they were, the lamp's raw colour fitted."""
    if not cal.REFERENCE.exists():
        pytest.skip("the reference captures (../shared/reference) are not on this machine")
    import json

    start = tmp_path / "start.json"
    fitted = {"radiometric_constant": 5000.0, "glare_fraction": 0.3, "halo_fraction": 0.0,
              "ambient_scale": 1.0, "vignetting_exponent": 1.5, "lamp_radiance": 100.0,
              "lamp_colour_raw": [1.0, 1.0, 1.0], "glare_exponent": 3.0, "glare_core_px": 10.0,
              "halo_px": 150.0, "halo_exponent": 3.0}
    start.write_text(json.dumps({"fitted": fitted}))
    monkeypatch.setattr("sys.argv", ["calibrate.py", "--synthetic", "1", "--colour-only", "--max-evals", "4",
                                     "--start-from", str(start), "--start-all",
                                     "--out", str(tmp_path / "r.json"), "--figure", str(tmp_path / "f.png")])
    cal.main()
    got = json.loads((tmp_path / "r.json").read_text())["fitted"]
    assert got["radiometric_constant"] == 5000.0 and got["glare_fraction"] == 0.3
    assert got["glare_exponent"] == 3.0 and got["lamp_colour_raw"] != [1.0, 1.0, 1.0]


def test_hold_camera_moves_only_the_scene_s_light(cal, tmp_path, monkeypatch):
    """--hold-camera: the glare's share and shape and the vignetting stay the preset's (so the data
    set and the detector trained through the camera stay valid); K, which --write-scene puts into
    the scene's light, is fitted."""
    if not cal.REFERENCE.exists():
        pytest.skip("the reference captures (../shared/reference) are not on this machine")
    import json

    from glowsim.sensor.presets import preset

    monkeypatch.setattr("sys.argv", ["calibrate.py", "--synthetic", "1", "--hold-camera", "--no-tint",
                                     "--max-evals", "5", "--out", str(tmp_path / "r.json"),
                                     "--figure", str(tmp_path / "f.png")])
    cal.main()
    got = json.loads((tmp_path / "r.json").read_text())["fitted"]
    o = preset("d435").optics
    assert got["glare_fraction"] == o.glare_fraction and got["halo_fraction"] == o.halo_fraction
    assert got["glare_exponent"] == o.glare_exponent and got["glare_core_px"] == o.glare_core_px
    assert got["vignetting_exponent"] == o.vignetting_exponent
    assert got["radiometric_constant"] != preset("d435").pixel.radiometric_constant


def test_far_colour_script_takes_the_median_over_frames(repo_script, tmp_path, monkeypatch):
    """benchmarks/calibration/far_colour.py: the median of each frame's far-field colour; a frame
    with no lamp counts as NaN and is left out; a missing reference folder is one line."""
    mod = repo_script("benchmarks/calibration/far_colour.py")

    def frame(rg: float) -> np.ndarray:
        img = np.zeros((240, 320, 3), np.uint8)
        img[...] = (round(40 * rg), 40, 40)
        img[:20, :20] = 255
        return img

    got = mod.median_colour([frame(1.0), frame(2.0), frame(1.5), np.full((60, 80, 3), 40, np.uint8)])
    assert got["red_green"] == pytest.approx(1.5) and got["blue_green"] == pytest.approx(1.0)
    assert got["frames"] == 4
    monkeypatch.setattr("sys.argv", ["far_colour.py", "--reference", str(tmp_path / "nowhere")])
    with pytest.raises(SystemExit, match="^far_colour: no reference folder"):
        mod.main()
    monkeypatch.setattr("sys.argv", ["far_colour.py", "--reference", str(tmp_path),
                                     "--scene", str(tmp_path / "none.xml")])
    with pytest.raises(SystemExit, match="^far_colour: no scene file"):
        mod.main()


def test_apply_measures_an_earlier_results_constants(cal, tmp_path, monkeypatch):
    """--apply: no fit; the table is measured at the file's constants (its glare's shape too), and
    nothing is written into the preset or the scene without --write-preset."""
    if not cal.REFERENCE.exists():
        pytest.skip("the reference captures (../shared/reference) are not on this machine")
    import json

    fitted = {"radiometric_constant": 4.0e4, "glare_fraction": 0.1, "halo_fraction": 0.2,
              "halo_px": 40.0, "halo_exponent": 6.0, "glare_exponent": 3.0, "glare_core_px": 10.0,
              "gamma_reference": 3.0, "lamp_radiance": 100.0, "glare_tint": [1, 1, 1],
              "lamp_colour_raw": [1, 1, 1], "vignetting_exponent": 1.5, "ambient_scale": 1.0}
    (tmp_path / "earlier.json").write_text(json.dumps({"fitted": fitted}))
    presets = (cal.REPO / "glowsim" / "sensor" / "presets.py").read_text()
    monkeypatch.setattr("sys.argv", ["calibrate.py", "--synthetic", "1", "--apply", str(tmp_path / "earlier.json"),
                                     "--out", str(tmp_path / "r.json"), "--figure", str(tmp_path / "f.png")])
    cal.main()
    result = json.loads((tmp_path / "r.json").read_text())
    assert result["fitted"]["radiometric_constant"] == 4.0e4
    assert result["fitted"]["halo_fraction"] == 0.2 and result["fitted"]["halo_px"] == 40.0
    assert np.isfinite(result["loss"])
    assert (cal.REPO / "glowsim" / "sensor" / "presets.py").read_text() == presets


@pytest.mark.parametrize("content, message", [
    ("not json", "not a calibrate.py result.json"),
    ('{"other": 1}', "not a calibrate.py result.json"),
])
def test_apply_refuses_a_file_that_is_not_a_result_in_one_line(cal, tmp_path, monkeypatch, content, message):
    bad = tmp_path / "bad.json"
    bad.write_text(content)
    out = tmp_path / "r.json"
    monkeypatch.setattr("sys.argv", ["calibrate.py", "--synthetic", "1", "--apply", str(bad),
                                     "--out", str(out), "--figure", str(tmp_path / "f.png")])
    with pytest.raises(SystemExit, match=message):
        cal.main()
    assert not out.exists()


def test_no_fit_measures_the_preset_with_a_sensor_change(cal, tmp_path, monkeypatch):
    """--no-fit --sensor optics.FIELD=VALUE: the measurement is of the changed preset (an ablation of
    the glare), recorded in the result; without the haze the stand-in's frame is darker."""
    if not cal.REFERENCE.exists():
        pytest.skip("the reference captures (../shared/reference) are not on this machine")
    import json

    def run(name, *changes):
        monkeypatch.setattr("sys.argv", ["calibrate.py", "--synthetic", "1", "--no-fit", *changes,
                                         "--out", str(tmp_path / f"{name}.json"),
                                         "--figure", str(tmp_path / f"{name}.png")])
        cal.main()
        return json.loads((tmp_path / f"{name}.json").read_text())

    plain = run("plain")
    changed = run("nohaze", "--sensor", "optics.halo_fraction=0")
    assert plain["fitted"]["halo_fraction"] == cal.preset("d435").optics.halo_fraction > 0
    assert changed["fitted"]["halo_fraction"] == 0.0
    assert changed["simulated"]["mean_y"] < plain["simulated"]["mean_y"]
