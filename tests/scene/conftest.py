from __future__ import annotations

from pathlib import Path

import pytest

SIMPLE_SCENE = """<scene version="3.0.0">
  <default name="lamp" value="5"/>
  <emitter type="constant"><rgb name="radiance" value="0.3"/></emitter>
  <shape type="rectangle" id="table"><transform name="to_world"><scale value="0.6"/></transform>
    <bsdf type="diffuse"><rgb name="reflectance" value="0.5"/></bsdf></shape>
  <shape type="sphere" id="apple"><point name="center" x="0.06" y="0" z="0.04"/>
    <float name="radius" value="0.04"/>
    <bsdf type="diffuse"><rgb name="reflectance" value="0.8,0.05,0.05"/></bsdf></shape>
  <shape type="cube" id="book__1">
    <transform name="to_world"><scale x="0.05" y="0.04" z="0.015"/><translate x="-0.08" y="0" z="0.015"/></transform>
    <bsdf type="diffuse"><rgb name="reflectance" value="0.05,0.1,0.8"/></bsdf></shape>
  <shape type="sphere" id="lamp"><point name="center" x="0.0" y="0.12" z="0.02"/>
    <float name="radius" value="0.02"/>
    <emitter type="area"><rgb name="radiance" value="$lamp"/></emitter></shape>
</scene>
"""


@pytest.fixture
def simple_scene(tmp_path: Path) -> Path:
    p = tmp_path / "simple.xml"
    p.write_text(SIMPLE_SCENE)
    return p
