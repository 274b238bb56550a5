<?xml version="1.0" encoding="utf-8"?>
<!--
  glowsim severe-lighting suite (benchmarks/suites/severe/; docs/scene-authoring.md, "The
  severe-lighting suite"). Convention: docs/scene-authoring.md (metres, +z up, table top z = 0,
  clutter around the origin; object ids are class names). The eight classes and the four
  distractors of scenes/tabletop_backlit.xml, with its meshes, textures and materials, placed
  anew: the layout turned by 160 degrees, the fork and the spoon
  polished (alpha 0.05). A spotlight 7 cm above the table at its left (-x) end points along the
  table, almost parallel to it: long shadows, bright grazing highlights on the cutlery and the
  scissors' blades. A spotlight is invisible to camera rays, so its lens is a small bright disk
  (an area emitter, id `spot_lens`) that views towards -x see. The room is nearly dark.

  Parameters: ambient, spot_intensity (W/sr of the spotlight), lens_radiance.
-->
<scene version="3.0.0">
    <default name="ambient" value="0.01" />
    <default name="spot_intensity" value="40, 37, 32" />
    <default name="lens_radiance" value="3000, 2800, 2400" />
    <emitter type="constant" id="ambient_light">
        <rgb name="radiance" value="$ambient" />
        <float name="sampling_weight" value="0.1" />
    </emitter>
    <emitter type="spot" id="spot">
        <transform name="to_world">
            <lookat origin="-0.62, 0.04, 0.07" target="0.3, 0.0, 0.0" up="0, 0, 1" />
        </transform>
        <rgb name="intensity" value="$spot_intensity" />
        <float name="cutoff_angle" value="28" />
        <float name="beam_width" value="18" />
    </emitter>
    <shape type="disk" id="spot_lens">
        <transform name="to_world">
            <scale value="0.025" />
            <lookat origin="-0.63, 0.04, 0.07" target="0.3, 0.0, 0.0" up="0, 0, 1" />
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0" />
        </bsdf>
        <emitter type="area">
            <rgb name="radiance" value="$lens_radiance" />
        </emitter>
    </shape>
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
            <rotate z="1" angle="152" />
            <translate x="-0.355" y="-0.008" z="0" />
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
            <rotate z="1" angle="165" />
            <translate x="-0.088" y="-0.290" z="0" />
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
            <rotate z="1" angle="185" />
            <translate x="-0.243" y="0.340" z="0" />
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
            <rotate z="1" angle="230" />
            <translate x="0.453" y="-0.089" z="0" />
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
            <rotate z="1" angle="190" />
            <translate x="-0.078" y="-0.061" z="0" />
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
            <rotate z="1" angle="340" />
            <translate x="0.097" y="0.053" z="0" />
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
            <rotate z="1" angle="0" />
            <translate x="-0.219" y="0.192" z="0" />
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
            <rotate z="1" angle="170" />
            <translate x="-0.021" y="-0.180" z="0" />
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
            <rotate z="1" angle="175" />
            <translate x="0.314" y="0.115" z="0" />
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
            <rotate z="1" angle="332" />
            <translate x="-0.007" y="0.189" z="0" />
        </transform>
        <bsdf type="roughconductor">
            <string name="material" value="Al" />
            <string name="distribution" value="ggx" />
            <float name="alpha" value="0.05" />
        </bsdf>
    </shape>
    <shape type="ply" id="spoon">
        <string name="filename" value="meshes/spoon.ply" />
        <transform name="to_world">
            <rotate z="1" angle="220" />
            <translate x="-0.240" y="-0.092" z="0" />
        </transform>
        <bsdf type="roughconductor">
            <string name="material" value="Al" />
            <string name="distribution" value="ggx" />
            <float name="alpha" value="0.05" />
        </bsdf>
    </shape>
    <shape type="ply" id="scissors">
        <string name="filename" value="meshes/scissors.ply" />
        <transform name="to_world">
            <rotate z="1" angle="325" />
            <translate x="0.283" y="-0.165" z="0" />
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
