"""benchmarks/calibration/blown_sources.py: the split of the blown-out pixels by what the render
shows there, and the housing ablation's scene (the measurement itself is a benchmark run on the
`paper` renders, docs/sensor-model.md)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture
def bs(calibration_script):
    return calibration_script("blown_sources")


def test_classes_split_the_blown_out_pixels(bs):
    h, w = 60, 80
    hdr = np.full((h, w, 3), 0.1, np.float32)
    hdr[10:20, 10:40, 1] = 400.0                    # the emitter (lamp G 400)
    hdr[20:24, 10:40, 1] = 50.0                     # the housing beside it: bright, not emitter-level
    inst = np.zeros((h, w), np.uint8)
    inst[30:35, 50:60] = 3                          # an object
    frame = np.zeros((h, w, 3), np.uint8)
    frame[10:24, 10:40] = 255                       # emitter and housing saturate
    frame[30:35, 50:55, 0] = 252                    # half the object saturates (one channel)
    frame[40:45, 60:70] = 200                       # bright, not blown
    m = bs.classify(hdr, inst, frame, lamp_g=400.0)
    assert m["emitter"].sum() == 300 and m["rest"].sum() == 120 and m["objects"].sum() == 25
    assert not (m["emitter"] & m["rest"]).any() and not (m["objects"] & m["emitter"]).any()
    # a rim pixel at a quarter of the lamp's radiance counts as the emitter, below it not
    hdr[20, 10, 1], hdr[20, 11, 1] = 100.0, 99.0
    m = bs.classify(hdr, inst, frame, lamp_g=400.0)
    assert m["emitter"][20, 10] and m["rest"][20, 11]


def test_axes_of_a_bar(bs):
    mask = np.zeros((100, 200), bool)
    mask[40:50, 20:120] = True                      # 100 × 10 px: a uniform bar gives 1.15 L
    length, width = bs.axes_of(mask)
    assert length == pytest.approx(1.155 * 100, rel=0.02) and width == pytest.approx(1.155 * 10, rel=0.1)
    assert np.isnan(bs.axes_of(np.zeros((10, 10), bool))[0])


def test_housing_variant_replaces_only_the_housing(bs, tmp_path):
    from glowsim.scene.load import read_spec

    src = REPO / "scenes" / "tabletop_backlit.xml"
    path = bs.scene_variant(src, tmp_path, housing=0.05)
    try:
        assert path.parent == tmp_path and not list(src.parent.glob(".ablation_*"))
        new, old = path.read_text(), src.read_text()
        read_spec(path)                            # its meshes and textures resolve from there
        assert old.count(bs.HOUSING_RGB) >= 1 and new.count('value="0.05, 0.05, 0.05"') == 1
        assert len(new.splitlines()) == len(old.splitlines())
        diff = [(a, b) for a, b in zip(old.splitlines(), new.splitlines()) if a != b]
        assert len(diff) == 1 and "diffuse_reflectance" in diff[0][0]
    finally:
        path.unlink()
    other = tmp_path / "scene.xml"
    other.write_text("<scene/>")
    with pytest.raises(SystemExit) as e:
        bs.scene_variant(other, tmp_path, housing=0.1)
    assert "HOUSING_RGB" in str(e.value)


def test_diffuser_variant_points_at_a_wider_mesh(bs, tmp_path):
    from glowsim.scene.meshes_scenery import LAMP_DIFFUSER, lamp_diffuser
    from glowsim.scene.load import read_spec

    src = REPO / "scenes" / "tabletop_backlit.xml"
    path = bs.scene_variant(src, tmp_path / "m", diffuser_cm=8.0)
    try:
        mesh = tmp_path / "m" / "lamp_diffuser_8cm.ply"
        assert f'value="{mesh.resolve()}"' in path.read_text() and mesh.exists()
        assert read_spec(path).content_hash != read_spec(src).content_hash
    finally:
        path.unlink()
    m, ref = bs.stretched_diffuser(0.08), lamp_diffuser()
    ext, ext0 = np.ptp(m.vertices, 0), np.ptp(ref.vertices, 0)
    assert ext[1] == pytest.approx(0.08, abs=1e-3) and ext[0] == pytest.approx(ext0[0])
    assert ext[2] == pytest.approx(LAMP_DIFFUSER[2], abs=2e-3)
    if m.normals is not None:
        assert np.allclose(np.linalg.norm(m.normals, axis=1), 1.0)
    with pytest.raises(SystemExit):
        bs.stretched_diffuser(0.2)                 # wider than the housing
