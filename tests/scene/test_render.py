"""Rendering: ground truth against references, bit-identical re-render, the cache."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from glowsim.scene.dataset import load_render
from glowsim.scene.render import render_scene
from glowsim.scene.views import ViewPose

RES = (96, 72)

TOP = ViewPose(index=0, origin=(0.0, -0.05, 0.45), target=(0.0, 0.0, 0.0), up=(0.0, 1.0, 0.0),
               radius=0.45, elevation_deg=84.0, azimuth_deg=0.0, roll_deg=0.0)


def _render(scene, out, **kw):
    kw.setdefault("spp", 8)
    kw.setdefault("resolution", RES)
    return render_scene(scene, out, progress=False, **kw)


def test_layout_and_coco(simple_scene, tmp_path):
    out = _render(simple_scene, tmp_path / "r", views=3, seed=1)
    coco = json.loads((out / "annotations.json").read_text())
    assert [c["name"] for c in coco["categories"]][:2] == ["apple", "banana"]
    assert len(coco["images"]) == 3
    for i in range(3):
        v = out / f"view_{i:03d}"
        meta = json.loads((v / "meta.json").read_text())
        assert meta["spp"] == 8 and meta["resolution"] == list(RES)
        assert {"origin", "target", "to_world"} <= set(meta["pose"])
        assert meta["intrinsics"]["width"] == RES[0]
        assert meta["variant"]
    views = load_render(out)
    assert views[0].hdr.dtype == np.float32 and views[0].hdr.shape == (RES[1], RES[0], 3)
    assert views[0].instances.dtype == np.uint16


def test_masks_boxes_and_ids_match_references(simple_scene, tmp_path):
    out = _render(simple_scene, tmp_path / "r", views=[TOP])
    (view,) = load_render(out)
    by_shape = {a["shape_id"]: a for a in view.annotations}
    assert set(by_shape) == {"apple", "book__1"}
    for sid, colour_channel in (("apple", 0), ("book__1", 2)):
        ann = by_shape[sid]
        mask = view.instances == ann["instance_id"]
        # The id maps to the right shape: the mask's pixels have that object's colour.
        mean = view.hdr[mask].mean(axis=0)
        assert int(np.argmax(mean)) == colour_channel
        # The box is the tight box of the mask.
        ys, xs = np.nonzero(mask)
        assert ann["bbox"] == [xs.min(), ys.min(), xs.max() - xs.min() + 1, ys.max() - ys.min() + 1]
        assert ann["visible_pixels"] == mask.sum() and ann["ignore"] == 0
        assert ann["visible_fraction"] == pytest.approx(1.0)
    # Reference: the apple rendered alone in its own scene file gives the same mask.
    text = simple_scene.read_text()
    start = text.index('<shape type="sphere" id="apple">')
    end = text.index("</shape>", start) + len("</shape>")
    alone = tmp_path / "alone.xml"
    alone.write_text('<scene version="3.0.0">' + text[start:end] + "</scene>")
    (ref,) = load_render(_render(alone, tmp_path / "ref", views=[TOP]))
    assert np.array_equal(ref.instances == 1, view.instances == by_shape["apple"]["instance_id"])


def test_occlusion_lowers_visible_fraction_and_flags_ignore(tmp_path):
    # A big box hides most of a small sphere seen from above.
    scene = tmp_path / "occ.xml"
    scene.write_text("""<scene version="3.0.0">
      <emitter type="constant"/>
      <shape type="sphere" id="apple"><point name="center" x="0.055" y="0" z="0.02"/>
        <float name="radius" value="0.03"/></shape>
      <shape type="cube" id="book"><transform name="to_world"><scale x="0.06" y="0.06" z="0.01"/>
        <translate x="0" y="0" z="0.08"/></transform></shape>
    </scene>""")
    (view,) = load_render(_render(scene, tmp_path / "r", views=[TOP]))
    apple = next(a for a in view.annotations if a["shape_id"] == "apple")
    assert apple["visible_fraction"] < 0.25 and apple["ignore"] == 1 and apple["iscrowd"] == 1
    assert apple["unoccluded_pixels"] > apple["visible_pixels"]


def test_rerender_is_bit_identical(simple_scene, tmp_path):
    a = _render(simple_scene, tmp_path / "a", views=2, seed=5, use_cache=False, spp=16)
    b = _render(simple_scene, tmp_path / "b", views=2, seed=5, use_cache=False, spp=16)
    for name in ("view_000/hdr.exr", "view_001/hdr.exr", "view_000/instances.png",
                 "annotations.json"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    c = _render(simple_scene, tmp_path / "c", views=2, seed=6, use_cache=False, spp=16)
    assert (a / "view_000/hdr.exr").read_bytes() != (c / "view_000/hdr.exr").read_bytes()


def test_cache_hit_invalidation_and_damage(simple_scene, tmp_path):
    cache = tmp_path / "cache"
    _render(simple_scene, tmp_path / "a", views=2, cache_root=cache)
    info = json.loads((tmp_path / "a/render.json").read_text())
    assert info["rendered_now"] == 2
    _render(simple_scene, tmp_path / "b", views=2, cache_root=cache)
    assert json.loads((tmp_path / "b/render.json").read_text())["rendered_now"] == 0
    assert (tmp_path / "a/view_000/hdr.exr").read_bytes() == \
        (tmp_path / "b/view_000/hdr.exr").read_bytes()
    # A parameter, spp or a referenced file changing invalidates the entry.
    _render(simple_scene, tmp_path / "c", views=2, cache_root=cache, params={"lamp": 9})
    assert json.loads((tmp_path / "c/render.json").read_text())["rendered_now"] == 2
    _render(simple_scene, tmp_path / "d", views=2, cache_root=cache, spp=4)
    assert json.loads((tmp_path / "d/render.json").read_text())["rendered_now"] == 2
    simple_scene.write_text(simple_scene.read_text().replace('value="0.3"', 'value="0.31"'))
    _render(simple_scene, tmp_path / "e", views=2, cache_root=cache)
    assert json.loads((tmp_path / "e/render.json").read_text())["rendered_now"] == 2
    # A damaged entry is detected by its hash and re-rendered, never used.
    key = json.loads((tmp_path / "e/view_000/meta.json").read_text())["cache_key"]
    victim = cache / key[:2] / key / "hdr.exr"
    victim.write_bytes(victim.read_bytes()[:-50] + b"\0" * 50)
    _render(simple_scene, tmp_path / "f", views=2, cache_root=cache)
    assert json.loads((tmp_path / "f/render.json").read_text())["rendered_now"] == 1
    assert (tmp_path / "f/view_000/hdr.exr").read_bytes() == \
        (tmp_path / "e/view_000/hdr.exr").read_bytes()


def test_worker_recycling_gives_same_result(simple_scene, tmp_path):
    a = _render(simple_scene, tmp_path / "a", views=3, seed=2, use_cache=False, spp=4,
                cache_root=tmp_path / "c1")
    b = _render(simple_scene, tmp_path / "b", views=3, seed=2, use_cache=False, spp=4,
                cache_root=tmp_path / "c2", recycle_every=1)   # one worker process per view
    for i in range(3):
        assert (a / f"view_{i:03d}/hdr.exr").read_bytes() == (b / f"view_{i:03d}/hdr.exr").read_bytes()


def test_scalar_variant_ground_truth(simple_scene, tmp_path):
    """The scalar fallback maps shape_index (position + 1 there) to the same objects."""
    import subprocess
    import sys

    out = tmp_path / "scalar"
    code = ("import sys; from glowsim.cli import main; sys.exit(main(sys.argv[1:]))")
    proc = subprocess.run([sys.executable, "-c", code, "render", str(simple_scene), "--views", "1",
                           "--spp", "2", "--resolution", "64x48", "--variant", "scalar_rgb",
                           "--out", str(out)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    (view,) = load_render(out)
    assert view.meta["variant"] == "scalar_rgb"
    by_shape = {a["shape_id"]: a for a in view.annotations}
    assert set(by_shape) == {"apple", "book__1"}
    apple = view.instances == by_shape["apple"]["instance_id"]
    assert int(np.argmax(view.hdr[apple].mean(axis=0))) == 0      # the red object
    assert by_shape["apple"]["visible_fraction"] == pytest.approx(1.0)
