<?xml version="1.0" encoding="utf-8"?>
<!--
  glowsim benchmark scene: a cluttered table in a dark room, backlit by a strong fluorescent lamp
  lying on the table among the objects and shining up at the wrist camera (after Lind et al.,
  "Making the Flow Glow", IROS 2024). Convention: docs/scene-authoring.md (metres, +z up, table top
  z = 0, clutter around the origin; object ids are class names, `class__tag` for a second instance).

  The lamp and the layout follow the real captures (../shared/reference/d435-backlit/; how they
  were measured: docs/scene-authoring.md, "The benchmark scene"): a white housing with rounded
  ends, 36 x 8.5 cm, with an opal diffuser 19 x 5.5 cm over the tube on top; the apple and the
  mouse right beside it, the book, fork, banana, cup, spoon and scissors further out, marker
  boards and wooden blocks as distractors.

  Parameters (pass them with glowsim; only these are accepted):
    ambient        radiance of the room's light, linear sRGB (the lamp's light returned by the
                   dark lab's ceiling: what lights the table away from the lamp); a grey value
                   is accepted too
    lamp_radiance  radiance of the lamp's diffuser, linear sRGB; a grey value is accepted too
  Both levels are calibrated with the sensor model against the real captures, default and auto
  (benchmarks/calibration/calibrate.py with its write-scene switch: the brightness, the blown-out area, the halo,
  where the structure shows away from the lamp, and the pink cast under the camera's fixed 4600 K
  white balance; docs/sensor-model.md). The camera's radiometric constant is held when they are
  written, so only this scene's light moved.
  No sensor and no integrator: glowsim builds each view's sensor and path tracer.
-->
<scene version="3.0.0">
    <default name="ambient" value="12.41, 2.591, 2.827"/>
    <default name="lamp_radiance" value="920.5, 192.2, 209.7"/>

    <!-- the room's light (`ambient`): the lab is dark but for the lamp, so what lights the table
         away from the lamp is the lamp's light returned by the room, the ceiling above all. A
         rectangle 2.5 m across, 1.95 m above the table top (a 2.7 m ceiling over a 0.75 m high
         table), centred over the lamp and facing down, stands for the lit part of the ceiling.
         Its colour is the lamp's (the real captures' far field is as pink as the lamp's halo
         under the fixed 4600 K white balance and neutral under auto white balance:
         docs/sensor-model.md), its level calibrated. It replaced a constant grey environment,
         which lit the table and the floor beyond it alike, from every direction, in grey. -->
    <shape type="rectangle" id="ceiling_light">
        <transform name="to_world">
            <scale x="1.25" y="1.25" z="1"/>
            <rotate x="1" angle="180"/>
            <translate z="1.95"/>
        </transform>
        <emitter type="area">
            <rgb name="radiance" value="$ambient"/>
        </emitter>
    </shape>

    <!-- ======================================================================== scenery -->
    <shape type="rectangle" id="table">
        <transform name="to_world">
            <scale x="0.6" y="0.4" z="1"/>
        </transform>
        <!-- a dark, neutral, glossy lab-bench top: the real captures' table is near black
             (docs/scene-authoring.md, "How the table's reflectance was measured") -->
        <bsdf type="roughplastic">
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="0.35"/>
            <rgb name="diffuse_reflectance" value="0.05"/>
        </bsdf>
    </shape>

    <shape type="rectangle" id="floor">
        <transform name="to_world">
            <scale x="3" y="3" z="1"/>
            <translate z="-0.75"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.2"/>
        </bsdf>
    </shape>

    <!-- the lamp, lying on the table along x at the origin: housing (scenery) and diffuser (the
         emitter; its mesh is in the housing's frame, so both take the same transform) -->
    <shape type="ply" id="lamp_housing">
        <string name="filename" value="meshes/lamp_housing.ply"/>
        <transform name="to_world">
            <rotate z="1" angle="0"/>
        </transform>
        <bsdf type="plastic">
            <rgb name="diffuse_reflectance" value="0.8, 0.8, 0.78"/>
        </bsdf>
    </shape>

    <shape type="ply" id="lamp">
        <string name="filename" value="meshes/lamp_diffuser.ply"/>
        <transform name="to_world">
            <rotate z="1" angle="0"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.85"/>
        </bsdf>
        <emitter type="area">
            <rgb name="radiance" value="$lamp_radiance"/>
        </emitter>
    </shape>

    <!-- distractors (scenery): two marker boards and two wooden blocks -->
    <shape type="ply" id="marker_card">
        <string name="filename" value="meshes/marker_card.ply"/>
        <transform name="to_world">
            <rotate z="1" angle="-8"/>
            <translate x="0.33" y="0.13" z="0"/>
        </transform>
        <bsdf type="diffuse">
            <texture type="bitmap" name="reflectance">
                <string name="filename" value="textures/marker_card.png"/>
            </texture>
        </bsdf>
    </shape>

    <shape type="ply" id="marker_card_b">
        <string name="filename" value="meshes/marker_card.ply"/>
        <transform name="to_world">
            <rotate z="1" angle="5"/>
            <translate x="-0.03" y="0.34" z="0"/>
        </transform>
        <bsdf type="diffuse">
            <texture type="bitmap" name="reflectance">
                <string name="filename" value="textures/marker_card.png"/>
            </texture>
        </bsdf>
    </shape>

    <shape type="ply" id="wooden_block">
        <string name="filename" value="meshes/wooden_block.ply"/>
        <transform name="to_world">
            <rotate z="1" angle="25"/>
            <translate x="0.36" y="-0.28" z="0"/>
        </transform>
        <bsdf type="diffuse">
            <texture type="bitmap" name="reflectance">
                <string name="filename" value="textures/table_wood.png"/>
            </texture>
        </bsdf>
    </shape>

    <shape type="ply" id="wooden_block_b">
        <string name="filename" value="meshes/wooden_block.ply"/>
        <transform name="to_world">
            <rotate z="1" angle="70"/>
            <translate x="-0.46" y="-0.06" z="0"/>
        </transform>
        <bsdf type="diffuse">
            <texture type="bitmap" name="reflectance">
                <string name="filename" value="textures/table_wood.png"/>
            </texture>
        </bsdf>
    </shape>

    <!-- ======================================================================== objects -->
    <!-- right beside the lamp: the apple (north side) and the mouse (south side) -->
    <shape type="ply" id="apple">
        <string name="filename" value="meshes/apple.ply"/>
        <transform name="to_world">
            <rotate z="1" angle="30"/>
            <translate x="0.05" y="0.092" z="0"/>
        </transform>
        <bsdf type="roughplastic">
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="0.25"/>
            <texture type="bitmap" name="diffuse_reflectance">
                <string name="filename" value="textures/apple.png"/>
            </texture>
        </bsdf>
    </shape>

    <shape type="ply" id="mouse">
        <string name="filename" value="meshes/mouse.ply"/>
        <transform name="to_world">
            <rotate z="1" angle="180"/>
            <translate x="-0.07" y="-0.09" z="0"/>
        </transform>
        <bsdf type="roughplastic">
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="0.3"/>
            <rgb name="diffuse_reflectance" value="0.03, 0.03, 0.035"/>
        </bsdf>
    </shape>

    <!-- the rest of the clutter, further from the lamp -->
    <shape type="ply" id="cup">
        <string name="filename" value="meshes/cup.ply"/>
        <transform name="to_world">
            <rotate z="1" angle="200"/>
            <translate x="0.28" y="-0.13" z="0"/>
        </transform>
        <!-- glazed ceramic mug: smooth plastic over the glaze texture -->
        <bsdf type="plastic">
            <texture type="bitmap" name="diffuse_reflectance">
                <string name="filename" value="textures/cup.png"/>
            </texture>
            <float name="int_ior" value="1.5"/>
        </bsdf>
    </shape>

    <shape type="ply" id="banana">
        <string name="filename" value="meshes/banana.ply"/>
        <transform name="to_world">
            <rotate z="1" angle="10"/>
            <translate x="-0.05" y="0.2" z="0"/>
        </transform>
        <bsdf type="roughplastic">
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="0.45"/>
            <texture type="bitmap" name="diffuse_reflectance">
                <string name="filename" value="textures/banana.png"/>
            </texture>
        </bsdf>
    </shape>

    <shape type="ply" id="book">
        <string name="filename" value="meshes/book.ply"/>
        <transform name="to_world">
            <rotate z="1" angle="15"/>
            <translate x="-0.25" y="-0.23" z="0"/>
        </transform>
        <bsdf type="roughplastic">
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="0.3"/>
            <texture type="bitmap" name="diffuse_reflectance">
                <string name="filename" value="textures/book_cover.png"/>
            </texture>
        </bsdf>
    </shape>

    <shape type="ply" id="fork">
        <string name="filename" value="meshes/fork.ply"/>
        <transform name="to_world">
            <rotate z="1" angle="172"/>
            <translate x="0.08" y="-0.2" z="0"/>
        </transform>
        <bsdf type="roughconductor">
            <string name="material" value="Al"/>
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="0.15"/>
        </bsdf>
    </shape>

    <shape type="ply" id="spoon">
        <string name="filename" value="meshes/spoon.ply"/>
        <transform name="to_world">
            <rotate z="1" angle="60"/>
            <translate x="0.19" y="0.18" z="0"/>
        </transform>
        <bsdf type="roughconductor">
            <string name="material" value="Al"/>
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="0.12"/>
        </bsdf>
    </shape>

    <shape type="ply" id="scissors">
        <string name="filename" value="meshes/scissors.ply"/>
        <transform name="to_world">
            <rotate z="1" angle="165"/>
            <translate x="-0.33" y="0.08" z="0"/>
        </transform>
        <!-- blades and screw (mask 0) rough chromium; arms and rings (mask 1) red plastic -->
        <bsdf type="blendbsdf">
            <texture type="bitmap" name="weight">
                <string name="filename" value="textures/scissors_material.png"/>
                <string name="filter_type" value="nearest"/>
                <boolean name="raw" value="true"/>
            </texture>
            <bsdf type="roughconductor">
                <string name="material" value="Cr"/>
                <string name="distribution" value="ggx"/>
                <float name="alpha" value="0.12"/>
            </bsdf>
            <bsdf type="roughplastic">
                <string name="distribution" value="ggx"/>
                <float name="alpha" value="0.3"/>
                <rgb name="diffuse_reflectance" value="0.45, 0.03, 0.03"/>
            </bsdf>
        </bsdf>
    </shape>
</scene>
