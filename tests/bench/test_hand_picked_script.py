"""The detectability script's scene ablation: a copy of a scene with its <default> values changed."""
from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
SCRIPT = "benchmarks/experiments/hand_picked.py"


def test_scene_with_defaults_changes_only_the_named_defaults(tmp_path, repo_script):
    from glowsim.scene.load import read_spec

    mod = repo_script(SCRIPT)
    scene = REPO / "scenes" / "tabletop_backlit.xml"
    out = mod.scene_with_defaults(scene, ["ambient=0.5"], tmp_path)
    spec, orig = read_spec(out), read_spec(scene)
    assert spec.defaults["ambient"] == "0.5"
    assert spec.defaults["lamp_radiance"] == orig.defaults["lamp_radiance"]
    assert spec.content_hash != orig.content_hash            # its own renders
    assert mod.scene_with_defaults(scene, ["ambient=0.5"], tmp_path) == out   # named by content


def test_scene_with_defaults_refuses_an_unknown_name(tmp_path, repo_script):
    mod = repo_script(SCRIPT)
    with pytest.raises(SystemExit, match="no <default name='ambeint'>"):
        mod.scene_with_defaults(REPO / "scenes" / "tabletop_backlit.xml", ["ambeint=0.5"], tmp_path)
    with pytest.raises(SystemExit, match="NAME=VALUE"):
        mod.scene_with_defaults(REPO / "scenes" / "tabletop_backlit.xml", ["ambient"], tmp_path)
