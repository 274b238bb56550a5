"""glowsim.sensor.reference: where the real captures are and how they are read, on a stand-in folder
of tiny JPEGs (never the real captures)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import glowsim
from glowsim.errors import UserError
from glowsim.sensor import reference
from glowsim.sensor.errors import SensorInputError
from glowsim.sensor.reference import capture_files, default_root, load_captures


def _write(folder: Path) -> Path:
    """Two JPEGs that tell each other apart by size and colour, written in the reverse of their
    names' order, beside files that are not captures."""
    folder.mkdir(parents=True, exist_ok=True)
    Image.new("L", (10, 4), 30).save(folder / "b.jpg")                 # grey: read as RGB
    Image.new("RGB", (8, 6), (200, 40, 40)).save(folder / "a.jpg")
    Image.new("RGB", (5, 5), (0, 0, 255)).save(folder / "c.png")        # not a JPEG
    Image.new("RGB", (5, 5), (0, 0, 255)).save(folder / ".hidden.jpg")  # a hidden file
    return folder


def test_captures_are_read_in_file_name_order_as_rgb_uint8(tmp_path):
    folder = _write(tmp_path / "caps")
    assert [p.name for p in capture_files(folder)] == ["a.jpg", "b.jpg"]
    a, b = load_captures(folder)
    assert a.shape == (6, 8, 3) and b.shape == (4, 10, 3)
    assert a.dtype == np.uint8 and b.dtype == np.uint8
    assert abs(int(a[..., 0].mean()) - 200) <= 3 and abs(int(a[..., 1].mean()) - 40) <= 3
    assert np.all(np.abs(b.astype(int) - 30) <= 3)                    # grey in all three channels


def test_limit_keeps_the_first_captures(tmp_path):
    folder = _write(tmp_path / "caps")
    (only,) = load_captures(folder, limit=1)
    assert only.shape == (6, 8, 3)                                      # a.jpg
    assert len(load_captures(folder, limit=5)) == 2
    assert load_captures(folder, limit=0) == []


def test_a_condition_is_its_folder_under_the_root(tmp_path):
    root = tmp_path / "d435-backlit"
    _write(root / "default_options")
    _write(root / "auto_exposure")
    (root / "auto_exposure" / "a.jpg").unlink()
    assert reference.CONDITIONS == {"default": "default_options", "auto": "auto_exposure"}
    assert [p.name for p in capture_files("default", root=root)] == ["a.jpg", "b.jpg"]
    assert capture_files("default", root=root)[0].parent == root / "default_options"
    assert [im.shape for im in load_captures("auto", root=root)] == [(4, 10, 3)]
    assert [im.shape for im in load_captures("auto_exposure", root=str(root))] == [(4, 10, 3)]
    # a folder that is not a condition's is taken as given, not under the root
    assert len(load_captures(root / "default_options", root=tmp_path / "elsewhere")) == 2


def test_the_environment_names_another_root(tmp_path, monkeypatch):
    monkeypatch.delenv(reference.REFERENCE_ENV, raising=False)
    repo = Path(glowsim.__file__).resolve().parents[1]
    assert default_root() == repo.parent / "shared" / "reference" / "d435-backlit"
    root = tmp_path / "copy"
    _write(root / "default_options")
    monkeypatch.setenv("GLOWSIM_REFERENCE", str(root))
    assert default_root() == root
    assert [im.shape for im in load_captures("default")] == [(6, 8, 3), (4, 10, 3)]
    assert capture_files("default")[0] == root / "default_options" / "a.jpg"
    with pytest.raises(SensorInputError, match="auto_exposure"):        # not the default root's
        capture_files("auto")


@pytest.mark.parametrize("make", ["missing", "empty", "no_jpegs"])
def test_a_folder_without_captures_is_one_line_naming_it(tmp_path, make):
    folder = tmp_path / "default_options"
    if make == "empty":
        folder.mkdir()
    elif make == "no_jpegs":
        folder.mkdir()
        Image.new("RGB", (4, 4)).save(folder / "x.png")
        Image.new("RGB", (4, 4)).save(folder / ".x.jpg")
    for call in (lambda: capture_files("default", root=tmp_path), lambda: load_captures(folder)):
        with pytest.raises(SensorInputError) as info:
            call()
        text = str(info.value)
        assert isinstance(info.value, UserError) and isinstance(info.value, ValueError)
        assert "\n" not in text and f"no reference JPEGs in {folder}" in text
        assert "--reference DIR" in text and "GLOWSIM_REFERENCE" in text
        assert ("no such folder" in text) == (make == "missing")
