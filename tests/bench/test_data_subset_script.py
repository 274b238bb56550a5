"""The training-distribution ablation's subset: the images of the dropped kinds of lighting gone
from both splits, with their annotations, the rest untouched and loadable."""
from __future__ import annotations

import json

import pytest

SCRIPT = "benchmarks/experiments/data_subset.py"


def _fake_set(root):
    (root / "images").mkdir(parents=True)
    kinds = ["room", "dim", "window", "dim", "lamp_dark"]
    for split, ids in (("train", [1, 2, 3, 4]), ("val", [5])):
        images = [{"id": i, "file_name": f"images/{i}.png", "width": 32, "height": 24,
                   "lighting": kinds[i - 1]} for i in ids]
        anns = [{"id": 10 * i + k, "image_id": i, "category_id": 1, "bbox": [1, 1, 4, 4]}
                for i in ids for k in range(2)]
        (root / f"{split}.json").write_text(json.dumps(
            {"info": {}, "images": images, "annotations": anns, "categories": [{"id": 1, "name": "apple"}]}))
    (root / "dataset.json").write_text(json.dumps({"kind": "rendered", "seed": 4, "hash": "sha256:abc",
                                                   "counts": {}, "command": "glowsim data make ..."}))


def test_subset_drops_the_named_lighting_from_both_splits(tmp_path, repo_script):
    from glowsim.perception.dataset import load_split, read_info

    mod = repo_script(SCRIPT)
    src, out = tmp_path / "src", tmp_path / "sub"
    _fake_set(src)
    entry = mod.subset(src, out, {"dim", "lamp_dark"})
    train, coco = load_split(out, "train")
    assert [s.image_id for s in train] == [1, 3]
    assert {a["image_id"] for a in coco["annotations"]} == {1, 3}
    assert load_split(out, "val")[0] == []                    # its one image was lamp_dark
    assert entry["counts"]["train"] == {"images": 2, "annotations": 4}
    assert entry["lighting"]["images"] == {"room": 1, "window": 1}
    info = read_info(out)
    assert info["subset_of"] == {"dir": str(src), "hash": "sha256:abc"}
    assert info["hash"] != "sha256:abc" and "command" not in info
    assert (out / "images").resolve() == (src / "images").resolve()
    # a second subset of the same kinds has the same hash; another kind, another hash
    assert mod.subset(src, tmp_path / "again", {"dim", "lamp_dark"})["hash"] == entry["hash"]
    assert mod.subset(src, tmp_path / "other", {"dim"})["hash"] != entry["hash"]


def test_subset_refuses_a_lighting_no_image_has(tmp_path, repo_script):
    mod = repo_script(SCRIPT)
    _fake_set(tmp_path / "src")
    first = mod.subset(tmp_path / "src", tmp_path / "sub", {"dim"})
    before = {f.name: f.read_bytes() for f in (tmp_path / "sub").glob("*.json")}
    with pytest.raises(SystemExit, match="no image of .* has that lighting"):
        mod.subset(tmp_path / "src", tmp_path / "sub", {"dimm"})
    assert {f.name: f.read_bytes() for f in (tmp_path / "sub").glob("*.json")} == before   # nothing lost
    assert first["dropped_lighting"] == ["dim"]
    with pytest.raises(SystemExit, match="no image of .* has that lighting"):
        mod.subset(tmp_path / "src", tmp_path / "never", {"dimm"})
    assert not (tmp_path / "never").exists()                  # nothing written for a mistake
