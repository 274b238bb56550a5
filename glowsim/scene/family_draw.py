"""Drawing a scene family member's description (glowsim.scene.family_desc) from its seed.

The order of the draws below *is* each member: every member of every variant is defined by the
stream ``glowsim.rng.family_generator(seed, variant)`` consumed in this order — objects,
distractors, table size, layout, table material, lights, walls (``ood``), then the materials of
the placed objects and distractors and the lamp's light, in XML order. Reordering a draw, or adding one
anywhere but at the end, changes the members (and the data sets made from them); the family XML of
60 seeds of every variant is checked byte for byte against the previous version when this file
changes (tests/scene/test_family.py pins a few of them).
"""
from __future__ import annotations

import math

import numpy as np

from glowsim.rng import family_generator
from glowsim.scene.classes import DEFAULT_CLASSES
from glowsim.scene.family_desc import (Bitmap, Blend, CeilingLight, Checkerboard, Colour, Conductor,
                                       Diffuse, Distractor, FamilyScene, Lamp, Mask, Material,
                                       Plastic, Pose, RoughPlastic, Room, SceneObject, Table, Wall)
from glowsim.scene.layout import Item, LayoutStyle, Placement, place_items

VARIANTS: tuple[str, ...] = ("train", "ood", "dim", "lamp", "general")
DISTRACTORS: tuple[str, ...] = ("plate", "wooden_block", "marker_card")

# Irradiance at the table centre from the ceiling light, in the renderer's units (the benchmark
# scene's lamp has radiance 100 in the same units). With the d435 preset's calibrated radiometric
# constant (~2.4e3 e-/s per unit radiance, benchmarks/calibration/) a mid-grey table under 40-160
# units is 0.5-2x as bright as needed for a well-exposed frame at the default 16.6 ms exposure and
# gain 64, the range over which the camera's auto-exposure converges inside its limits, as a
# normally lit office table does for the real D435. (An earlier 1.5-6 left auto-exposure pinned
# at its limits with mean codes of 15-40.)
ROOM_IRRADIANCE = (40.0, 160.0)
#: The ``dim`` variant's range: auto-exposure pinned at its limits, high gain, visible shot noise.
DIM_IRRADIANCE = (0.5, 12.0)
#: The ``lamp`` variant's room light: from a dark room (the benchmark's is ~0.06) to a normal one.
LAMP_ROOM_IRRADIANCE = (0.05, 100.0)
#: The ``lamp`` variant's tube lamp surface radiance (the benchmark's lamp: 100).
LAMP_RADIANCE = (25.0, 400.0)
#: Colour temperatures (kelvin) of the normally lit family's lights and of the lamp.
KELVIN_RANGE = (2700.0, 6500.0)

#: Shape id of the ``lamp`` variant's tube lamp: scenery, never a box.
LAMP_ID = "lamp"
LAMP_MESH = "lamp_tube"

# ------------------------------------------------------------------ the general (COCO-like) family
#: The ``general`` variant's kinds of lighting and their probabilities (docs/perception.md, "The
#: training distribution"): a normally lit room; a window beside the table (a large bright
#: rectangle low on one side, daylight); a tube lamp among the clutter in a lit room; a dim room;
#: and, rare as in COCO, the benchmark's kind of condition: a bright lamp among the clutter of an
#: otherwise dark room.
GENERAL_KINDS: tuple[tuple[str, float], ...] = (
    ("room", 0.46), ("window", 0.16), ("lamp_lit", 0.15), ("dim", 0.20), ("lamp_dark", 0.03))
#: The rule for the benchmark's condition, as a number: an emitter in view whose luminance times
#: pi (a white surface's exitance under it) is at least SEVERE_CONTRAST times the room's
#: irradiance on the table (the benchmark scene: ~1e4; a lamp in a lit room: <= ~30).
SEVERE_CONTRAST = 100.0
#: At most this fraction of the ``general`` family is severe (enforced by tests/scene/test_general.py).
SEVERE_MAX_FRACTION = 0.05
#: Room light (irradiance at the table centre) of the general family's dark rooms with a lamp.
DARK_ROOM_IRRADIANCE = (0.05, 1.0)
#: The window: irradiance it gives the table centre, and its colour temperatures (daylight).
WINDOW_IRRADIANCE = (60.0, 400.0)
DAYLIGHT_KELVIN = (5000.0, 6500.0)
#: Room-light range (irradiance at the table centre) of each lighting: a variant's own name for
#: the variants other than ``general``, whose kinds (GENERAL_KINDS) have theirs (the window its own).
_ROOM_RANGE = {"train": ROOM_IRRADIANCE, "ood": ROOM_IRRADIANCE, "dim": DIM_IRRADIANCE,
               "lamp": LAMP_ROOM_IRRADIANCE, "room": ROOM_IRRADIANCE,
               "lamp_lit": ROOM_IRRADIANCE, "lamp_dark": DARK_ROOM_IRRADIANCE}


# --------------------------------------------------------------------------------------- colours
def luminance(c) -> float:
    """Rec. 709 luminance of a linear RGB triple (a tuple or an array of three)."""
    return 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]


def hsv(h: float, s: float, v: float) -> Colour:
    """RGB of a hue (turns), saturation and value, all in [0, 1]."""
    h = (h % 1.0) * 6.0
    i = int(h) % 6
    f = h - int(h)
    p, q, t = v * (1 - s), v * (1 - s * f), v * (1 - s * (1 - f))
    return [(v, t, p), (q, v, p), (p, v, t), (p, q, v), (t, p, v), (v, p, q)][i]


def kelvin_tint(kelvin: float) -> Colour:
    """An approximate, luminance-normalised RGB tint of a black body (2700-6500 K is enough)."""
    t = kelvin / 100.0
    r = 1.0 if t <= 66 else min(1.0, 1.292936 * (t - 60) ** -0.1332047592)
    g = (0.3900815787 * math.log(t) - 0.6318414437) if t <= 66 else 1.1298908609 * (t - 60) ** -0.0755148492
    b = 1.0 if t >= 66 else (0.0 if t <= 19 else 0.5432067891 * math.log(t - 10) - 1.1962540891)
    rgb = np.clip(np.array([r, g, b]), 0.0, 1.0)
    return tuple(float(x) for x in rgb / luminance(rgb))


def _colour(rgb: np.ndarray) -> Colour:
    return tuple(float(x) for x in rgb)


def _log_uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return math.exp(math.log(lo) + (math.log(hi) - math.log(lo)) * rng.random())


def _kelvin(rng: np.random.Generator) -> float:
    lo, hi = KELVIN_RANGE
    return lo + (hi - lo) * rng.random()


# ------------------------------------------------------------------------------------- materials
def _object_material(cls: str, rng: np.random.Generator, ood: bool) -> Material:
    """A randomised, plausible material for an object of class ``cls``."""
    u = rng.random
    if cls == "apple":
        tex = RoughPlastic(Bitmap("apple"), 0.15 + 0.2 * u())
        hue = [0.0, 0.02, 0.08, 0.14, 0.25][int(rng.integers(5))] + 0.02 * u()
        tint = RoughPlastic(hsv(hue, 0.7 + 0.25 * u(), 0.35 + 0.4 * u()), 0.2)
        return Blend(0.0 if u() < 0.4 else 0.2 + 0.5 * u(), tex, tint)
    if cls == "banana":
        tex = RoughPlastic(Bitmap("banana"), 0.3 + 0.2 * u())
        # ripeness: toward green (unripe) or brown (overripe), or the texture as it is
        ripe = (0.22 + 0.04 * u(), 0.7, 0.45) if u() < 0.5 else (0.07 + 0.02 * u(), 0.75, 0.25)
        tint = Diffuse(hsv(*ripe))
        return Blend(0.0 if u() < 0.35 else 0.15 + 0.45 * u(), tex, tint)
    if cls == "book":
        tex = RoughPlastic(Bitmap("book_cover"), 0.2 + 0.3 * u())
        tint = RoughPlastic(hsv(u(), 0.3 + 0.6 * u(), 0.15 + 0.6 * u()), 0.3)
        return Blend(0.0 if u() < 0.4 else 0.2 + 0.5 * u(), tex, tint)
    if cls == "cup":
        # glazed ceramic: the shipped glaze texture, or a mug of another colour
        pick = u()
        if pick < 0.3:
            col = (0.8 + 0.1 * u(),) * 3  # white ceramic
        elif pick < 0.4:
            col = hsv(0.1 + 0.05 * u(), 0.15, 0.75 + 0.1 * u())  # cream
        else:
            col = hsv(u(), 0.45 + 0.5 * u(), 0.2 + 0.6 * u())
        smooth = u() < 0.6
        alpha = 0.03 + 0.1 * u()

        def glaze(refl) -> Material:
            return Plastic(refl) if smooth else RoughPlastic(refl, alpha)

        textured = glaze(Bitmap("cup"))
        if u() < 0.4:
            return textured
        return Blend(0.6 + 0.4 * u(), textured, glaze(col))
    if cls == "mouse":
        pick = u()
        if pick < 0.7:
            col = (0.02 + 0.06 * u(),) * 3  # dark plastic
        elif pick < 0.85:
            col = (0.6 + 0.25 * u(),) * 3
        else:
            col = hsv(u(), 0.5 + 0.4 * u(), 0.15 + 0.4 * u())
        return RoughPlastic(col, 0.15 + 0.3 * u())
    if cls in ("fork", "spoon"):
        if u() < (0.3 if ood else 0.15):  # plastic cutlery
            return RoughPlastic(hsv(u(), 0.6 * u(), 0.3 + 0.6 * u()), 0.1 + 0.2 * u())
        return Conductor(["Al", "Cr", "Ag"][int(rng.integers(3))], 0.06 + 0.18 * u())
    if cls == "scissors":
        # the mask texture: 0 on blades and screw (metal), 1 on arms and rings (plastic)
        pick = u()
        if pick < 0.25:
            col = (0.02 + 0.05 * u(),) * 3
        else:
            col = hsv([0.0, 0.03, 0.08, 0.6, 0.35, 0.8][int(rng.integers(6))] + 0.02 * u(),
                      0.6 + 0.35 * u(), 0.25 + 0.5 * u())
        metal = Conductor(["Al", "Cr"][int(rng.integers(2))], 0.08 + 0.14 * u())
        handle = RoughPlastic(col, 0.2 + 0.3 * u())
        return Blend(Mask("scissors_material"), metal, handle)
    # a class outside the shipped eight (extended vocabulary): grey plastic
    return RoughPlastic(hsv(u(), 0.5 * u(), 0.2 + 0.6 * u()), 0.2 + 0.3 * u())


def _distractor_material(kind: str, rng: np.random.Generator) -> Material:
    u = rng.random
    if kind == "plate":
        col = (0.8 + 0.1 * u(),) * 3 if u() < 0.7 else hsv(u(), 0.3 + 0.5 * u(), 0.3 + 0.5 * u())
        return Plastic(col)
    if kind == "wooden_block":
        return Blend(0.5 * u(), Diffuse(Bitmap("table_wood")),
                     Diffuse(hsv(0.08 + 0.04 * u(), 0.5, 0.5)))
    card = Diffuse(Bitmap("marker_card"))
    return card if u() < 0.7 else Diffuse((0.75 + 0.15 * u(),) * 3)  # a blank card


def _table_material(rng: np.random.Generator, ood: bool, half: tuple[float, float]) -> Material:
    u = rng.random
    rep = (2 * half[0] / (0.5 + 0.5 * u()), 2 * half[1] / (0.5 + 0.5 * u()))
    wood_tex = Bitmap("table_wood", (rep[0], rep[1], u(), u()))
    if not ood:
        pick = u()
        if pick < 0.5:  # wood, sometimes tinted lighter or darker
            wood = RoughPlastic(wood_tex, 0.2 + 0.4 * u())
            if u() < 0.5:
                return wood
            return Blend(0.2 + 0.4 * u(), wood,
                         Diffuse(hsv(0.07 + 0.04 * u(), 0.3 + 0.4 * u(), 0.1 + 0.6 * u())))
        if pick < 0.8:  # laminate: white, grey, beige
            col = hsv(0.08 + 0.05 * u(), 0.25 * u(), 0.25 + 0.6 * u())
            return RoughPlastic(col, 0.2 + 0.5 * u())
        return Diffuse(hsv(u(), 0.15 + 0.3 * u(), 0.2 + 0.5 * u()))  # painted
    pick = u()
    if pick < 0.3:
        c0 = hsv(u(), 0.8 * u(), 0.1 + 0.2 * u())
        c1 = hsv(u(), 0.8 * u(), 0.6 + 0.3 * u())
        return Diffuse(Checkerboard(c0, c1, 4 + int(rng.integers(12))))
    if pick < 0.5:  # glossy black
        return RoughPlastic((0.01 + 0.02 * u(),) * 3, 0.02 + 0.05 * u())
    if pick < 0.7:  # brushed metal
        return Conductor(["Al", "Cr"][int(rng.integers(2))], 0.15 + 0.25 * u())
    return Diffuse(hsv(u(), 0.75 + 0.2 * u(), 0.3 + 0.5 * u()))  # saturated colour


def _plain_table_material(rng: np.random.Generator) -> Material:
    """A laminate or painted table top (the ``general`` family's tables beside a lamp)."""
    u = rng.random
    if u() < 0.6:
        return RoughPlastic(hsv(0.08 + 0.05 * u(), 0.25 * u(), 0.25 + 0.6 * u()), 0.2 + 0.5 * u())
    return Diffuse(hsv(u(), 0.15 + 0.3 * u(), 0.2 + 0.5 * u()))


# ---------------------------------------------------------------------------------- room, lights
def _lights(rng: np.random.Generator, ood: bool, irradiance: tuple[float, float]
            ) -> tuple[float, tuple[CeilingLight, ...]]:
    """The ambient radiance and the ceiling light(s). ``irradiance``: the range the lights'
    irradiance at the table centre is drawn from (log-uniform); the ambient is a fixed fraction
    of it."""
    u = rng.random
    target_e = _log_uniform(rng, *irradiance)  # irradiance at origin
    n_lights = 1 if not ood else 1 + int(u() < 0.5)
    lights = []
    for k in range(n_lights):
        w, d = 0.3 + 0.9 * u(), 0.2 + 0.6 * u()
        grazing = ood and u() < 0.35
        if grazing:  # low light from the side, OOD only
            h = 0.25 + 0.25 * u()
            a = 2 * math.pi * u()
            r = 0.6 + 0.4 * u()
            ox, oy = r * math.cos(a), r * math.sin(a)
        else:
            h = 1.0 + 0.8 * u()
            ox, oy = 0.5 * (2 * u() - 1), 0.4 * (2 * u() - 1)
        dist2 = ox * ox + oy * oy + h * h
        # irradiance at the origin from a small rectangle facing it: E = L A / d^2
        radiance = target_e * dist2 / (w * d) / n_lights
        if ood:
            color = np.array(hsv(u(), 0.6 + 0.35 * u(), 1.0))
            color = color / luminance(color)
        else:
            color = np.array(kelvin_tint(_kelvin(rng)))
        lights.append(CeilingLight(
            shape_id="ceiling_light" if k == 0 else f"ceiling_light_{k + 1}",
            radiance_name="ceiling_radiance" if k == 0 else f"ceiling_radiance_{k + 1}",
            width=w, depth=d, origin=(ox, oy, h), radiance=_colour(color * radiance)))
    ambient = target_e * (0.03 + 0.12 * u()) / math.pi
    return ambient, tuple(lights)


def _general_kind(rng: np.random.Generator) -> str:
    """The lighting kind of a ``general`` member (GENERAL_KINDS), its first draw."""
    u, acc = rng.random(), 0.0
    for name, p in GENERAL_KINDS:
        acc += p
        if u < acc:
            return name
    return GENERAL_KINDS[-1][0]


def _window(rng: np.random.Generator) -> tuple[float, tuple[CeilingLight, ...]]:
    """A window beside the table: a 0.8-1.6 x 0.6-1.2 m daylight rectangle 1.0-1.6 m from the
    table centre on one side, its centre 0.3-1.0 m above the table, facing the table centre;
    irradiance at the centre log-uniform in WINDOW_IRRADIANCE; a weak ceiling-free ambient."""
    u = rng.random
    target_e = _log_uniform(rng, *WINDOW_IRRADIANCE)
    w, d = 0.8 + 0.8 * u(), 0.6 + 0.6 * u()
    a, r, h = 2 * math.pi * u(), 1.0 + 0.6 * u(), 0.3 + 0.7 * u()
    ox, oy = r * math.cos(a), r * math.sin(a)
    dist2 = ox * ox + oy * oy + h * h
    cos_t = h / math.sqrt(dist2)   # the light falls on the table at this cosine
    radiance = target_e * dist2 / (w * d * cos_t)
    lo, hi = DAYLIGHT_KELVIN
    color = np.array(kelvin_tint(lo + (hi - lo) * u()))
    light = CeilingLight(shape_id="window", radiance_name="window_radiance", width=w, depth=d,
                         origin=(ox, oy, h), radiance=_colour(color * radiance))
    ambient = target_e * (0.05 + 0.15 * u()) / math.pi
    return ambient, (light,)


def _walls(rng: np.random.Generator) -> tuple[Wall, ...]:
    """OOD only: coloured walls 0.75 m away behind two or three sides of the table."""
    u = rng.random
    first = int(rng.integers(4))
    walls = []
    for k in range(2 + int(u() < 0.5)):
        a = math.radians(90.0 * ((first + k) % 4))
        walls.append(Wall(f"wall_{k + 1}", 0.75 * math.cos(a), 0.75 * math.sin(a),
                          hsv(u(), 0.3 + 0.6 * u(), 0.2 + 0.6 * u())))
    return tuple(walls)


def _lamp_radiance(rng: np.random.Generator) -> Colour:
    radiance = _log_uniform(rng, *LAMP_RADIANCE)
    return _colour(np.array(kelvin_tint(_kelvin(rng))) * radiance)


# ---------------------------------------------------------------------------------------- layout
def _choose_objects(rng: np.random.Generator, classes: tuple[str, ...], ood: bool) -> list[str]:
    n = int(rng.integers(3, min(8, len(classes)) + 1))
    picked = sorted(rng.choice(len(classes), size=n, replace=False).tolist())
    names = [classes[i] for i in picked]
    if rng.random() < (0.45 if ood else 0.3):  # duplicates
        for _ in range(int(rng.integers(1, 3))):
            names.append(names[int(rng.integers(len(names)))])
    return names


def _layout_style(rng: np.random.Generator, ood: bool) -> LayoutStyle:
    name = ["cluster", "row", "scatter"][int(rng.integers(3))] if ood else "spread"
    # every style's spread is drawn, whichever is used, so the stream does not depend on the style
    spread = {"spread": 0.13 + 0.07 * rng.random(), "cluster": 0.07 + 0.03 * rng.random(),
              "row": 0.2, "scatter": 0.26 + 0.06 * rng.random()}[name]
    margin = 0.002 if name == "cluster" else 0.008
    return LayoutStyle(name, spread, margin, row_angle=rng.random() * math.pi,
                       jitter=0.25 if ood else 0.08)


def _pose(p: Placement) -> Pose:
    return Pose(p.x, p.y, p.yaw_deg, p.scale)


# ----------------------------------------------------------------------------------------- scene
def draw_family_scene(seed: int, variant: str, classes: tuple[str, ...] = DEFAULT_CLASSES
                      ) -> tuple[FamilyScene, tuple[Placement, ...]]:
    """Member ``seed`` of ``variant`` (validated by the caller) and its placed footprints."""
    ood = variant == "ood"
    rng = family_generator(seed, variant)
    lighting = _general_kind(rng) if variant == "general" else variant   # general only: first draw

    names = _choose_objects(rng, classes, ood)
    counts: dict[str, int] = {}
    items: list[Item] = []
    for cls in sorted(names, key=lambda c: classes.index(c)):
        counts[cls] = counts.get(cls, 0) + 1
        items.append((f"{cls}__{counts[cls]}", cls, cls))
    n_distr = int(rng.integers(0, 4)) if not ood else int(rng.integers(1, 5))
    dcount: dict[str, int] = {}
    for _ in range(n_distr):
        kind = DISTRACTORS[int(rng.integers(len(DISTRACTORS)))]
        dcount[kind] = dcount.get(kind, 0) + 1
        items.append((f"distractor_{kind}_{dcount[kind]}", kind, None))
    if lighting in ("lamp", "lamp_lit", "lamp_dark"):   # among the clutter: it lights the objects
        items.append((LAMP_ID, LAMP_MESH, None))

    table_half = (0.5 + 0.3 * rng.random(), 0.35 + 0.15 * rng.random())
    style = _layout_style(rng, ood)
    placed = place_items(rng, items, table_half, style)
    if lighting in ("lamp_lit", "lamp_dark"):   # never the benchmark's table (near-black, 0.05):
        # laminate or paint of value >= 0.2 beside a lamp, and no wood (the benchmark's earlier top)
        table = Table(table_half, _plain_table_material(rng))
    else:
        table = Table(table_half, _table_material(rng, ood, table_half))
    if lighting == "window":
        ambient, lights = _window(rng)
    else:
        ambient, lights = _lights(rng, ood, _ROOM_RANGE[lighting])
    walls = _walls(rng) if ood else ()

    # materials in XML order (the placements' order): objects, distractors, the lamp
    objects, distractors, lamp = [], [], None
    for p in placed:
        if p.shape_id == LAMP_ID:
            lamp = Lamp(p.shape_id, p.mesh, _pose(p), _lamp_radiance(rng))
        elif p.category:
            objects.append(SceneObject(p.shape_id, p.category, p.mesh, _pose(p),
                                       _object_material(p.category, rng, ood)))
        else:
            distractors.append(Distractor(p.shape_id, p.mesh, _pose(p),
                                          _distractor_material(p.mesh, rng)))
    scene = FamilyScene(seed=int(seed), variant=variant, layout=style.name, lighting=lighting,
                        room=Room(ambient, walls), lights=lights, table=table,
                        objects=tuple(objects), distractors=tuple(distractors), lamp=lamp)
    return scene, tuple(placed)


# ------------------------------------------------------------------- the benchmark's condition
def table_irradiance(scene: FamilyScene) -> float:
    """The room's irradiance (luminance units) at the table centre: each rectangular light as a
    small source, E = Y(L) w d cos(theta) / d^2 (it faces the centre; theta from the table's
    normal), plus the constant ambient's pi L. A lamp lying on the table is not counted: it
    shines up, not onto the table."""
    e = math.pi * scene.room.ambient
    for light in scene.lights:
        x, y, h = light.origin
        d2 = x * x + y * y + h * h
        e += luminance(light.radiance) * light.width * light.depth * (h / math.sqrt(d2)) / d2
    return e


def emitter_contrast(scene: FamilyScene) -> float:
    """pi x the luminance of the brightest emitter that can be in the camera's view (a lamp on
    the table, a window; not a ceiling light above a camera looking down), over the room's
    irradiance on the table (``table_irradiance``): 0 without one. The benchmark's condition is a
    value >= SEVERE_CONTRAST (its own scene: ~1e4)."""
    radiances = [scene.lamp.radiance] if scene.lamp is not None else []
    radiances += [light.radiance for light in scene.lights if light.shape_id == "window"]
    if not radiances:
        return 0.0
    return math.pi * max(luminance(r) for r in radiances) / table_irradiance(scene)


def is_severe(scene: FamilyScene) -> bool:
    """The benchmark's kind of condition: a bright emitter in view in an otherwise dark room."""
    return emitter_contrast(scene) >= SEVERE_CONTRAST
