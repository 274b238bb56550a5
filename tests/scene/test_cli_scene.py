from __future__ import annotations

import json

from glowsim.cli import main
from glowsim.paths import SCENES_DIR


def test_family_list_and_render_by_seed(capsys, tmp_path):
    assert main(["scene", "family", "--count", "2", "--seed0", "5"]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert len(out) == 2 and out[0].startswith("train seed 5")
    assert main(["render", "family:5", "--views", "1", "--spp", "2", "--resolution", "64x48",
                 "--out", str(tmp_path / "r")]) == 0
    coco = json.loads((tmp_path / "r/annotations.json").read_text())
    placed = out[0].split("(")[1].split(")")[0].split(", ")
    assert {a["shape_id"] for a in coco["annotations"]} <= set(placed)


def test_family_command_offers_every_variant(capsys):
    from glowsim.scene.family import VARIANTS
    from glowsim.scene.load import FAMILY_PREFIXES

    assert set(FAMILY_PREFIXES.values()) == set(VARIANTS)
    for variant in VARIANTS:
        assert main(["scene", "family", "--count", "1", "--variant", variant]) == 0
        assert capsys.readouterr().out.startswith(f"{variant} seed 0")


def test_benchmark_scene_check(capsys):
    assert main(["scene", "check", str(SCENES_DIR / "tabletop_backlit.xml")]) == 0
    out = capsys.readouterr().out
    for cls in ("apple", "banana", "book", "cup", "fork", "mouse", "scissors", "spoon"):
        assert f"    {cls}" in out
    assert "area emitter on shape 'lamp'" in out


def test_user_scene_with_shipped_meshes(tmp_path, capsys):
    """A scene written elsewhere to the documented convention renders with the right classes."""
    scene = tmp_path / "mine.xml"
    scene.write_text("""<scene version="3.0.0">
  <emitter type="constant"><rgb name="radiance" value="0.5"/></emitter>
  <shape type="rectangle" id="table"><transform name="to_world"><scale x="0.4" y="0.3"/></transform></shape>
  <shape type="ply" id="cup__a"><string name="filename" value="meshes/cup.ply"/>
    <transform name="to_world"><translate x="0.07" y="0"/></transform></shape>
  <shape type="ply" id="banana"><string name="filename" value="meshes/banana.ply"/>
    <transform name="to_world"><rotate z="1" angle="30"/><translate x="-0.08" y="0.02"/></transform></shape>
</scene>""")
    out = tmp_path / "r"
    assert main(["render", str(scene), "--views", "2", "--spp", "2", "--resolution", "96x72",
                 "--out", str(out)]) == 0
    coco = json.loads((out / "annotations.json").read_text())
    names = {c["id"]: c["name"] for c in coco["categories"]}
    for img in coco["images"]:
        got = sorted((names[a["category_id"]], a["shape_id"]) for a in coco["annotations"]
                     if a["image_id"] == img["id"])
        assert got == [("banana", "banana"), ("cup", "cup__a")]
    # The cup (right, +x) and banana (left) boxes do not coincide.
    boxes = {a["shape_id"]: a["bbox"] for a in coco["annotations"] if a["image_id"] == 0}
    assert boxes["cup__a"] != boxes["banana"]
