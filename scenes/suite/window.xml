<?xml version="1.0" encoding="utf-8"?>
<!--
  glowsim severe-lighting suite (benchmarks/suites/severe/; docs/scene-authoring.md, "The
  severe-lighting suite"). Convention: docs/scene-authoring.md (metres, +z up, table top z = 0,
  clutter around the origin; object ids are class names). The eight classes and the four
  distractors of scenes/tabletop_backlit.xml, with its meshes, textures and materials, placed
  anew: the layout turned by 100 degrees (and stretched along the table). Behind the table's far (+y)
  side, 10 cm past its edge, stands a window, 2.8 x 1.6 m, its sill 2 cm above the table top, an area emitter of
  bright daylight seen by every view that looks towards +y; the sun comes through it (a
  directional light from behind and above, casting the objects' shadows towards the camera).
  The room is otherwise dark: the clutter is seen against the glare, in silhouette.

  Parameters: ambient, window_radiance (the sky seen through the window), sun_irradiance.
-->
<scene version="3.0.0">
    <default name="ambient" value="0.02" />
    <default name="window_radiance" value="60, 63, 70" />
    <default name="sun_irradiance" value="3, 2.8, 2.5" />
    <emitter type="constant" id="ambient_light">
        <rgb name="radiance" value="$ambient" />
        <float name="sampling_weight" value="0.1" />
    </emitter>
    <shape type="rectangle" id="window">
        <transform name="to_world">
            <scale x="1.4" y="0.8" z="1" />
            <rotate x="1" angle="90" />
            <translate x="0" y="0.5" z="0.82" />
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0" />
        </bsdf>
        <emitter type="area">
            <rgb name="radiance" value="$window_radiance" />
        </emitter>
    </shape>
    <emitter type="directional" id="sun">
        <vector name="direction" x="0.15" y="-0.75" z="-0.64" />
        <rgb name="irradiance" value="$sun_irradiance" />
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
    <shape type="ply" id="marker_card">
        <string name="filename" value="meshes/marker_card.ply" />
        <transform name="to_world">
            <rotate z="1" angle="92" />
            <translate x="-0.232" y="0.227" z="0" />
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
            <rotate z="1" angle="105" />
            <translate x="-0.412" y="-0.066" z="0" />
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
            <rotate z="1" angle="125" />
            <translate x="0.267" y="0.302" z="0" />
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
            <rotate z="1" angle="170" />
            <translate x="0.174" y="-0.332" z="0" />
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
            <rotate z="1" angle="130" />
            <translate x="-0.124" y="0.025" z="0" />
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
            <rotate z="1" angle="280" />
            <translate x="0.126" y="-0.040" z="0" />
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
            <rotate z="1" angle="300" />
            <translate x="0.099" y="0.224" z="0" />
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
            <rotate z="1" angle="110" />
            <translate x="-0.235" y="-0.063" z="0" />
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
            <rotate z="1" angle="115" />
            <translate x="0.337" y="-0.155" z="0" />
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
            <rotate z="1" angle="272" />
            <translate x="0.229" y="0.085" z="0" />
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
            <rotate z="1" angle="160" />
            <translate x="-0.263" y="0.117" z="0" />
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
            <rotate z="1" angle="265" />
            <translate x="-0.027" y="-0.254" z="0" />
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
