<?xml version="1.0" encoding="utf-8"?>
<!--
  glowsim severe-lighting suite (benchmarks/suites/severe/; docs/scene-authoring.md, "The
  severe-lighting suite"). Convention: docs/scene-authoring.md (metres, +z up, table top z = 0,
  clutter around the origin; object ids are class names). The eight classes and the four
  distractors of scenes/tabletop_backlit.xml, with its meshes, textures and materials, placed
  anew: the layout turned by 280 degrees (and stretched along the table), on a polished steel table
  (a near-mirror, rough conductor with alpha 0.01) instead of the wooden one. A bright lamp
  panel (40 x 14 cm, id `lamp`) stands 25 cm above the table's far (+y) edge facing the clutter,
  and a dim ceiling panel hangs 1 m above: the camera sees the lamp's reflection in the table
  top among the objects, and the table itself is black wherever it reflects the dark room.

  Parameters: ambient, lamp_radiance, ceiling_radiance.
-->
<scene version="3.0.0">
    <default name="ambient" value="0.02" />
    <default name="lamp_radiance" value="260, 240, 210" />
    <default name="ceiling_radiance" value="4" />
    <emitter type="constant" id="ambient_light">
        <rgb name="radiance" value="$ambient" />
        <float name="sampling_weight" value="0.1" />
    </emitter>
    <shape type="rectangle" id="lamp">
        <transform name="to_world">
            <scale x="0.2" y="0.07" z="1" />
            <lookat origin="0.05, 0.5, 0.25" target="0, 0, 0" up="0, 0, 1" />
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0" />
        </bsdf>
        <emitter type="area">
            <rgb name="radiance" value="$lamp_radiance" />
        </emitter>
    </shape>
    <shape type="rectangle" id="ceiling_light">
        <transform name="to_world">
            <scale x="0.4" y="0.3" z="1" />
            <lookat origin="0, 0, 1.0" target="0, 0, 0" up="0, 1, 0" />
        </transform>
        <emitter type="area">
            <rgb name="radiance" value="$ceiling_radiance" />
        </emitter>
    </shape>
    <shape type="rectangle" id="table">
        <transform name="to_world">
            <scale x="0.6" y="0.4" z="1" />
        </transform>
        <bsdf type="roughconductor">
            <string name="material" value="Ag" />
            <string name="distribution" value="ggx" />
            <float name="alpha" value="0.01" />
        </bsdf>
    </shape>
    <shape type="rectangle" id="floor">
        <transform name="to_world">
            <scale x="3" y="3" z="1" />
            <translate z="-0.75" />
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.2" />
        </bsdf>
    </shape>
    <shape type="ply" id="marker_card">
        <string name="filename" value="meshes/marker_card.ply" />
        <transform name="to_world">
            <rotate z="1" angle="272" />
            <translate x="0.232" y="-0.227" z="0" />
        </transform>
        <bsdf type="diffuse">
            <texture type="bitmap" name="reflectance">
                <string name="filename" value="textures/marker_card.png" />
            </texture>
        </bsdf>
    </shape>
    <shape type="ply" id="marker_card_b">
        <string name="filename" value="meshes/marker_card.ply" />
        <transform name="to_world">
            <rotate z="1" angle="285" />
            <translate x="0.412" y="0.066" z="0" />
        </transform>
        <bsdf type="diffuse">
            <texture type="bitmap" name="reflectance">
                <string name="filename" value="textures/marker_card.png" />
            </texture>
        </bsdf>
    </shape>
    <shape type="ply" id="wooden_block">
        <string name="filename" value="meshes/wooden_block.ply" />
        <transform name="to_world">
            <rotate z="1" angle="305" />
            <translate x="-0.267" y="-0.302" z="0" />
        </transform>
        <bsdf type="diffuse">
            <texture type="bitmap" name="reflectance">
                <string name="filename" value="textures/table_wood.png" />
            </texture>
        </bsdf>
    </shape>
    <shape type="ply" id="wooden_block_b">
        <string name="filename" value="meshes/wooden_block.ply" />
        <transform name="to_world">
            <rotate z="1" angle="350" />
            <translate x="-0.174" y="0.332" z="0" />
        </transform>
        <bsdf type="diffuse">
            <texture type="bitmap" name="reflectance">
                <string name="filename" value="textures/table_wood.png" />
            </texture>
        </bsdf>
    </shape>
    <shape type="ply" id="apple">
        <string name="filename" value="meshes/apple.ply" />
        <transform name="to_world">
            <rotate z="1" angle="310" />
            <translate x="0.124" y="-0.025" z="0" />
        </transform>
        <bsdf type="roughplastic">
            <string name="distribution" value="ggx" />
            <float name="alpha" value="0.25" />
            <texture type="bitmap" name="diffuse_reflectance">
                <string name="filename" value="textures/apple.png" />
            </texture>
        </bsdf>
    </shape>
    <shape type="ply" id="mouse">
        <string name="filename" value="meshes/mouse.ply" />
        <transform name="to_world">
            <rotate z="1" angle="100" />
            <translate x="-0.126" y="0.040" z="0" />
        </transform>
        <bsdf type="roughplastic">
            <string name="distribution" value="ggx" />
            <float name="alpha" value="0.3" />
            <rgb name="diffuse_reflectance" value="0.03, 0.03, 0.035" />
        </bsdf>
    </shape>
    <shape type="ply" id="cup">
        <string name="filename" value="meshes/cup.ply" />
        <transform name="to_world">
            <rotate z="1" angle="120" />
            <translate x="-0.099" y="-0.224" z="0" />
        </transform>
        <bsdf type="plastic">
            <texture type="bitmap" name="diffuse_reflectance">
                <string name="filename" value="textures/cup.png" />
            </texture>
            <float name="int_ior" value="1.5" />
        </bsdf>
    </shape>
    <shape type="ply" id="banana">
        <string name="filename" value="meshes/banana.ply" />
        <transform name="to_world">
            <rotate z="1" angle="290" />
            <translate x="0.235" y="0.063" z="0" />
        </transform>
        <bsdf type="roughplastic">
            <string name="distribution" value="ggx" />
            <float name="alpha" value="0.45" />
            <texture type="bitmap" name="diffuse_reflectance">
                <string name="filename" value="textures/banana.png" />
            </texture>
        </bsdf>
    </shape>
    <shape type="ply" id="book">
        <string name="filename" value="meshes/book.ply" />
        <transform name="to_world">
            <rotate z="1" angle="295" />
            <translate x="-0.337" y="0.155" z="0" />
        </transform>
        <bsdf type="roughplastic">
            <string name="distribution" value="ggx" />
            <float name="alpha" value="0.3" />
            <texture type="bitmap" name="diffuse_reflectance">
                <string name="filename" value="textures/book_cover.png" />
            </texture>
        </bsdf>
    </shape>
    <shape type="ply" id="fork">
        <string name="filename" value="meshes/fork.ply" />
        <transform name="to_world">
            <rotate z="1" angle="92" />
            <translate x="-0.229" y="-0.085" z="0" />
        </transform>
        <bsdf type="roughconductor">
            <string name="material" value="Al" />
            <string name="distribution" value="ggx" />
            <float name="alpha" value="0.15" />
        </bsdf>
    </shape>
    <shape type="ply" id="spoon">
        <string name="filename" value="meshes/spoon.ply" />
        <transform name="to_world">
            <rotate z="1" angle="340" />
            <translate x="0.263" y="-0.117" z="0" />
        </transform>
        <bsdf type="roughconductor">
            <string name="material" value="Al" />
            <string name="distribution" value="ggx" />
            <float name="alpha" value="0.12" />
        </bsdf>
    </shape>
    <shape type="ply" id="scissors">
        <string name="filename" value="meshes/scissors.ply" />
        <transform name="to_world">
            <rotate z="1" angle="85" />
            <translate x="0.027" y="0.254" z="0" />
        </transform>
        <bsdf type="blendbsdf">
            <texture type="bitmap" name="weight">
                <string name="filename" value="textures/scissors_material.png" />
                <string name="filter_type" value="nearest" />
                <boolean name="raw" value="true" />
            </texture>
            <bsdf type="roughconductor">
                <string name="material" value="Cr" />
                <string name="distribution" value="ggx" />
                <float name="alpha" value="0.12" />
            </bsdf>
            <bsdf type="roughplastic">
                <string name="distribution" value="ggx" />
                <float name="alpha" value="0.3" />
                <rgb name="diffuse_reflectance" value="0.45, 0.03, 0.03" />
            </bsdf>
        </bsdf>
    </shape>
</scene>
