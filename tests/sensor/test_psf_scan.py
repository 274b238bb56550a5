"""benchmarks/calibration/psf_scan.py: the shape grammar, the brightness solve and the table (the
scan itself is a benchmark run on the `paper` renders, docs/sensor-model.md)."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
SCRIPT = REPO / "benchmarks" / "calibration" / "psf_scan.py"


@pytest.fixture
def scan(calibration_script):
    return calibration_script("psf_scan")


def test_shape_grammar(scan):
    assert scan.parse_shape("3,10,0.4") == {"glare_exponent": 3.0, "glare_core_px": 10.0,
                                            "glare_fraction": 0.4, "halo_fraction": 0.0}
    c = scan.parse_shape("4,10,0.3,0.15,100,8")
    assert (c["halo_fraction"], c["halo_px"], c["halo_exponent"]) == (0.15, 100.0, 8.0)
    for bad in ("3,10", "a,b,c", "3,0,0.4", "3,10,0.6,0.6,100,8", "3,10,-0.1"):
        with pytest.raises(SystemExit) as e:
            scan.parse_shape(bad)
        assert "psf_scan: --shape" in str(e.value)


def test_a_bad_shape_is_one_line_without_traceback():
    r = subprocess.run([sys.executable, str(SCRIPT), "--shape", "3,10"], capture_output=True,
                       text=True, cwd=REPO)
    assert r.returncode != 0
    assert r.stderr.strip().count("\n") == 0 and "Traceback" not in r.stderr
    assert "beta,r0,eta" in r.stderr


def test_a_missing_render_folder_is_one_line(tmp_path):
    r = subprocess.run([sys.executable, str(SCRIPT), "--renders", str(tmp_path / "nope")],
                       capture_output=True, text=True, cwd=REPO)
    assert r.returncode != 0 and "Traceback" not in r.stderr
    assert r.stderr.strip().count("\n") == 0 and "--renders" in r.stderr


def test_the_solve_meets_the_target_brightness(scan, repo_script):
    """K bisected until the default frames' median mean Y is the target: on two small synthetic
    views, for a target above and one below the start's brightness."""
    cal = sys.modules.get("calibrate") or repo_script("benchmarks/calibration/calibrate.py")
    from glowsim.sensor.synthetic import backlit_hdr

    hdrs = [backlit_hdr(120, 160, seed=i, lamp_radiance=50.0) for i in range(2)]
    c = {"radiometric_constant": 1000.0, "gamma_reference": 3.0, "lamp_radiance": 1.0,
         "glare_tint": (1.0, 1.0, 1.0), "vignetting_exponent": 1.5, **scan.parse_shape("3,10,0.2")}
    start = scan.measure_shape(cal, hdrs, [None, None], c, solve=None)["default"]["mean_y"]
    for target in (start * 1.3, start * 0.7):
        out = scan.measure_shape(cal, hdrs, [None, None], c, solve=target)
        assert out["default"]["mean_y"] == pytest.approx(target, abs=scan.MEAN_Y_TOL)
        assert (out["radiometric_constant"] > 1000.0) == (target > start)
        assert set(out["auto"]) >= {"mean_y", "frac_dark", "far_p90", "lamp_width"}


def test_the_table_marks_the_bars(scan):
    ref = {"mean_y": 80.0, "frac_clipped": 0.065, "frac_dark": 0.16, "frac_dark_outer": 0.4,
           "edges": 0.04, "far_p50": 40.0, "far_p90": 87.0, "lamp_length": 225.0, "lamp_width": 112.0}
    near = dict(ref, frac_clipped=0.07)                 # +8 %: within its 20 % bar
    far = dict(ref, far_p90=50.0)                       # −43 %: outside its 30 % bar
    row = {"shape": "3,10,0.4", "radiometric_constant": 1000.0, "default": near, "auto": far}
    text = scan.markdown([row], ref, ref)
    default_line = next(line for line in text.splitlines() if "| 3,10,0.4 |" in line and "default" in line)
    auto_line = next(line for line in text.splitlines() if "| 3,10,0.4 |" in line and "auto" in line)
    assert "0.07 ✓" in default_line and "87 ✓" in default_line
    assert "50 ✓" not in auto_line and "| 50 |" in auto_line


def test_the_room_scale_grammar(scan):
    assert scan.parse_shape("3,10,0.4@2.5")["ambient_scale"] == 2.5
    assert "ambient_scale" not in scan.parse_shape("3,10,0.4")
    assert scan.parse_shape("3,10,0.05,0.2,150,5@3")["halo_px"] == 150.0
    for bad in ("3,10,0.4@0", "3,10,0.4@x", "3,10,0.4@-1", "3,10,0.4@nan"):
        with pytest.raises(SystemExit) as e:
            scan.parse_shape(bad)
        assert "psf_scan: --shape" in str(e.value)


def _synthetic(scan, repo_script):
    cal = sys.modules.get("calibrate") or repo_script("benchmarks/calibration/calibrate.py")
    from glowsim.sensor.synthetic import backlit_hdr

    hdrs = [backlit_hdr(120, 160, seed=i, lamp_radiance=50.0) for i in range(2)]
    ambients = [backlit_hdr(120, 160, seed=i, lamp_radiance=0.0) for i in range(2)]
    base = {"radiometric_constant": 1000.0, "gamma_reference": 3.0, "lamp_radiance": 1.0,
            "glare_tint": (1.0, 1.0, 1.0), "vignetting_exponent": 1.5}
    return cal, hdrs, ambients, base


def test_the_far_fields_veil_share(scan, repo_script):
    """No glare puts no veil on the far field; more glare puts more there (synthetic views)."""
    cal, hdrs, _, base = _synthetic(scan, repo_script)
    shares = []
    for eta in (0.0, 0.1, 0.4):
        c = dict(base, **scan.parse_shape(f"3,10,{eta}"))
        views = cal.split_views(hdrs, None, 1.0, [None, None], 3.0, 10.0)
        shares.append(scan.far_veil_share(views, c, cal.simulate(views, c), far_px=20.0))
    assert shares[0] == pytest.approx(0.0, abs=1e-6)
    assert 0.0 < shares[1] < shares[2] < 1.0
    out = scan.measure_shape(cal, hdrs, [None, None], dict(base, **scan.parse_shape("3,10,0.2")), solve=None)
    assert 0.0 <= out["far_veil_share"] <= 1.0


def test_the_room_scale_brightens_the_room_only(scan, repo_script):
    """With the lamp-off views, `@S` scales the room's part: at a fixed K the far field brightens
    with S, and S = 1 is the render as it is."""
    cal, hdrs, ambients, base = _synthetic(scan, repo_script)
    rows = {s: scan.measure_shape(cal, hdrs, [None, None], dict(base, **scan.parse_shape(f"3,10,0.2@{s}")),
                                  solve=None, ambients=ambients)["default"] for s in (1, 4)}
    plain = scan.measure_shape(cal, hdrs, [None, None], dict(base, **scan.parse_shape("3,10,0.2")),
                               solve=None)["default"]
    assert rows[4]["far_p50"] > rows[1]["far_p50"]
    assert rows[1]["mean_y"] == pytest.approx(plain["mean_y"], abs=0.05)


def test_a_room_scale_on_other_renders_needs_their_lamp_off_views(tmp_path):
    r = subprocess.run([sys.executable, str(SCRIPT), "--renders", str(tmp_path), "--shape", "3,10,0.4@2"],
                       capture_output=True, text=True, cwd=REPO)
    assert r.returncode != 0 and "Traceback" not in r.stderr
    assert r.stderr.strip().count("\n") == 0 and "--ambient-renders" in r.stderr
