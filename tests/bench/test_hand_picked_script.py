"""The detectability script's scene ablation: a copy of a scene with its <default> values changed."""
from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def _load():
    spec = importlib.util.spec_from_file_location(
        "hand_picked", REPO / "benchmarks" / "experiments" / "hand_picked.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_scene_with_defaults_changes_only_the_named_defaults(tmp_path):
    from glowsim.scene.load import read_spec

    mod = _load()
    scene = REPO / "scenes" / "tabletop_backlit.xml"
    out = mod.scene_with_defaults(scene, ["ambient=0.5"], tmp_path)
    spec, orig = read_spec(out), read_spec(scene)
    assert spec.defaults["ambient"] == "0.5"
    assert spec.defaults["lamp_radiance"] == orig.defaults["lamp_radiance"]
    assert spec.content_hash != orig.content_hash            # its own renders
    assert mod.scene_with_defaults(scene, ["ambient=0.5"], tmp_path) == out   # named by content


def test_scene_with_defaults_refuses_an_unknown_name(tmp_path):
    mod = _load()
    with pytest.raises(SystemExit, match="no <default name='ambeint'>"):
        mod.scene_with_defaults(REPO / "scenes" / "tabletop_backlit.xml", ["ambeint=0.5"], tmp_path)
    with pytest.raises(SystemExit, match="NAME=VALUE"):
        mod.scene_with_defaults(REPO / "scenes" / "tabletop_backlit.xml", ["ambient"], tmp_path)
