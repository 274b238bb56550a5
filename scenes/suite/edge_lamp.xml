<?xml version="1.0" encoding="utf-8"?>
<!--
  glowsim severe-lighting suite (benchmarks/suites/severe/; docs/scene-authoring.md, "The
  severe-lighting suite"). Convention: docs/scene-authoring.md (metres, +z up, table top z = 0,
  clutter around the origin; object ids are class names). The eight classes and the four
  distractors of scenes/tabletop_backlit.xml, with its meshes, textures and materials, placed
  anew: the layout turned by 40 degrees and drawn 10 % closer to the
  centre, and the benchmark's fluorescent lamp (housing and diffuser, the same calibrated
  radiance) lying across the table's right-hand edge, 45 cm off-centre, shining up: it is in
  frame in some views, just outside in others, and lights the clutter from one side.

  Parameters: ambient (grey radiance of the room), lamp_radiance (the diffuser's radiance).
-->
<scene version="3.0.0">
    <default name="ambient" value="0.02" />
    <default name="lamp_radiance" value="561.5, 115.2, 152.1" />
    <emitter type="constant" id="ambient_light">
        <rgb name="radiance" value="$ambient" />
        <float name="sampling_weight" value="0.1" />
    </emitter>
    <shape type="rectangle" id="table">
        <transform name="to_world">
            <scale x="0.6" y="0.4" z="1" />
        </transform>
        <bsdf type="roughplastic">
            <string name="distribution" value="ggx" />
            <float name="alpha" value="0.35" />
            <texture type="bitmap" name="diffuse_reflectance">
                <string name="filename" value="textures/table_wood.png" />
                <transform name="to_uv">
                    <scale x="3" y="2" />
                </transform>
            </texture>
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
    <shape type="ply" id="lamp_housing">
        <string name="filename" value="meshes/lamp_housing.ply" />
        <transform name="to_world">
            <rotate z="1" angle="75" />
            <translate x="0.45" y="-0.05" z="0" />
        </transform>
        <bsdf type="plastic">
            <rgb name="diffuse_reflectance" value="0.8, 0.8, 0.78" />
        </bsdf>
    </shape>
    <shape type="ply" id="lamp">
        <string name="filename" value="meshes/lamp_diffuser.ply" />
        <transform name="to_world">
            <rotate z="1" angle="75" />
            <translate x="0.45" y="-0.05" z="0" />
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.85" />
        </bsdf>
        <emitter type="area">
            <rgb name="radiance" value="$lamp_radiance" />
        </emitter>
    </shape>
    <shape type="ply" id="marker_card">
        <string name="filename" value="meshes/marker_card.ply" />
        <transform name="to_world">
            <rotate z="1" angle="352" />
            <translate x="-0.120" y="0.330" z="0" />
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
            <rotate z="1" angle="80" />
            <translate x="-0.360" y="0.180" z="0" />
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
            <rotate z="1" angle="25" />
            <translate x="0.280" y="-0.320" z="0" />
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
            <rotate z="1" angle="110" />
            <translate x="-0.282" y="-0.261" z="0" />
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
            <rotate z="1" angle="70" />
            <translate x="-0.019" y="0.079" z="0" />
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
            <rotate z="1" angle="220" />
            <translate x="0.004" y="-0.087" z="0" />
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
            <rotate z="1" angle="240" />
            <translate x="0.268" y="0.062" z="0" />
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
            <rotate z="1" angle="50" />
            <translate x="-0.150" y="0.093" z="0" />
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
            <rotate z="1" angle="0" />
            <translate x="-0.050" y="-0.280" z="0" />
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
            <rotate z="1" angle="212" />
            <translate x="0.171" y="-0.078" z="0" />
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
            <rotate z="1" angle="100" />
            <translate x="0.027" y="0.199" z="0" />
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
            <rotate z="1" angle="205" />
            <translate x="-0.274" y="-0.115" z="0" />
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
