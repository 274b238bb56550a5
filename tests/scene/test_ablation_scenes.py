"""The ablation scenes (scenes/ablations/) are the benchmark scene with one component changed; the
documented ablation (docs/sensor-model.md, "What still disagrees") holds only while that is so."""
from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from glowsim.scene.load import read_spec

REPO = Path(__file__).resolve().parents[2]
ROOM = {"ceiling", "wall_east", "wall_west", "wall_north", "wall_south"}


def _shapes(path: Path) -> dict[str, str]:
    root = ET.parse(path).getroot()
    out = {}
    for s in root.iter("shape"):
        s.tail = None                  # the whitespace and comments after it are not the shape
        out[s.get("id")] = ET.tostring(s, encoding="unicode")
    return out


def test_the_room_ablation_is_the_benchmark_scene_in_a_closed_room():
    bench = _shapes(REPO / "scenes" / "tabletop_backlit.xml")
    room_path = REPO / "scenes" / "ablations" / "backlit_room.xml"
    room = _shapes(room_path)
    # the closed room replaces the benchmark's room light (its ceiling patch) with walls and a
    # ceiling that return the lamp's light; every other shape of the benchmark but the floor
    # (resized to the room) is the same XML
    assert set(room) == (set(bench) - {"ceiling_light"}) | ROOM
    assert [k for k in bench if k not in ("floor", "ceiling_light") and room[k] != bench[k]] == []
    root = ET.parse(room_path).getroot()
    assert not [e for e in root.iter("emitter") if e.get("type") == "constant"]   # a closed room blocks it
    walls = [s for s in root.iter("shape") if s.get("id") in ROOM]
    assert all(s.find("emitter/rgb").get("value") == "$ambient" for s in walls)
    spec = read_spec(room_path)
    assert set(spec.defaults) == set(read_spec(REPO / "scenes" / "tabletop_backlit.xml").defaults)


OBJECTS = ("apple", "mouse", "cup", "banana", "book", "fork", "spoon", "scissors")
BENCH = REPO / "scenes" / "tabletop_backlit.xml"


def _differs_only_in(path: Path, changed) -> ET.Element:
    """Assert that the ablation scene `path` has the benchmark's shapes and parameters, each shape
    outside `changed` as the benchmark's XML; returns the ablation's root."""
    bench, ablation = _shapes(BENCH), _shapes(path)
    assert set(ablation) == set(bench)
    assert [k for k in bench if k not in changed and ablation[k] != bench[k]] == []
    assert read_spec(path).defaults == read_spec(BENCH).defaults
    return ET.parse(path).getroot()


def test_the_novel_instances_ablation_changes_only_the_objects_proportions():
    root = _differs_only_in(REPO / "scenes" / "ablations" / "novel_instances.xml", OBJECTS)
    bench_root = ET.parse(BENCH).getroot()
    for cid in OBJECTS:
        shape = next(s for s in root.iter("shape") if s.get("id") == cid)
        ref = next(s for s in bench_root.iter("shape") if s.get("id") == cid)
        first, *rest = list(shape.find("transform"))
        # one per-axis scale, first (in the object's own frame), then the benchmark's turn and place
        assert first.tag == "scale" and set(first.attrib) == {"x", "y", "z"}
        factors = [float(first.get(a)) for a in "xyz"]
        assert all(0.8 <= f <= 1.5 for f in factors) and factors != [1.0, 1.0, 1.0]
        assert [ET.tostring(e) for e in rest] == [ET.tostring(e) for e in ref.find("transform")]
        shape.remove(shape.find("transform"))
        ref.remove(ref.find("transform"))
        shape.tail = ref.tail = None
        assert ET.tostring(shape) == ET.tostring(ref)      # material and mesh unchanged


TEXTURED = {"apple": "apple", "banana": "banana", "book": "book_cover", "cup": "cup"}


def test_the_plain_objects_ablation_replaces_only_the_four_textures_by_their_mean():
    import numpy as np
    from PIL import Image

    path = REPO / "scenes" / "ablations" / "plain_objects.xml"
    root = _differs_only_in(path, TEXTURED)
    plain = _shapes(path)
    for cid, tex in TEXTURED.items():
        shape = next(s for s in root.iter("shape") if s.get("id") == cid)
        assert shape.find(".//texture") is None
        rgb = [float(v) for v in shape.find(".//rgb[@name='diffuse_reflectance']").get("value").split(",")]
        c = np.asarray(Image.open(REPO / "assets" / "textures" / f"{tex}.png").convert("RGB")) / 255.0
        mean = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4).reshape(-1, 3).mean(0)
        assert np.allclose(rgb, mean, atol=1e-4)
        # the rest of the shape (mesh, transform, the BSDF's other parameters) is the benchmark's
        ref = _shapes(BENCH)[cid]
        assert ref.replace(ref[ref.index("<texture"):ref.index("</texture>") + len("</texture>")], "") \
            .split() == [w for w in plain[cid].replace(
                plain[cid][plain[cid].index("<rgb"):plain[cid].index("/>", plain[cid].index("<rgb")) + 2], "")
                .split()]
