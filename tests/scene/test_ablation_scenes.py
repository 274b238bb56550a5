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
    assert set(room) == set(bench) | ROOM
    # every shape of the benchmark but the floor (resized to the room) is the same XML
    assert [k for k in bench if k != "floor" and room[k] != bench[k]] == []
    root = ET.parse(room_path).getroot()
    assert not [e for e in root.iter("emitter") if e.get("type") == "constant"]   # a closed room blocks it
    walls = [s for s in root.iter("shape") if s.get("id") in ROOM]
    assert all(s.find("emitter/rgb").get("value") == "$ambient" for s in walls)
    spec = read_spec(room_path)
    assert set(spec.defaults) == set(read_spec(REPO / "scenes" / "tabletop_backlit.xml").defaults)


OBJECTS = ("apple", "mouse", "cup", "banana", "book", "fork", "spoon", "scissors")


def test_the_novel_instances_ablation_changes_only_the_objects_proportions():
    bench_path = REPO / "scenes" / "tabletop_backlit.xml"
    path = REPO / "scenes" / "ablations" / "novel_instances.xml"
    bench, novel = _shapes(bench_path), _shapes(path)
    assert set(novel) == set(bench)
    assert [k for k in bench if k not in OBJECTS and novel[k] != bench[k]] == []
    root = ET.parse(path).getroot()
    bench_root = ET.parse(bench_path).getroot()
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
    assert read_spec(path).defaults == read_spec(bench_path).defaults
