"""Generated scene families: normally lit tables for training, and an out-of-distribution family.

A family member is a plain Mitsuba XML scene written to glowsim's convention (docs/scene-authoring.md)
and fully determined by its seed: ``family_scene_xml(seed)`` returns the same bytes for the same
seed (and variant), on any machine with the same shipped meshes. Nothing here imports Mitsuba; the
layouts use each mesh's footprint (the convex hull of its vertices projected on the table), read
from ``assets/meshes/<name>.ply``.

``variant="train"`` (the in-distribution family, for training the detector and the flow):
  a ceiling area light (a rectangle above the table, facing down) plus a weak constant ambient; no
  tube lamp; 3-8 of the eight classes, sometimes duplicated (``cup__2``), random yaw and a small
  size jitter, placed without overlapping footprints; randomised object colours and finishes,
  table material and colour, light intensity, size, position and colour temperature; 0-3 distractors.

``variant="dim"``: the training family in dim rooms — everything as ``train`` but the light's
  irradiance at the table drawn from ``DIM_IRRADIANCE`` (0.5-12 against ``train``'s 40-160), where
  the camera's auto-exposure ends at its limits and the frames are dark and noisy, as the dimmer
  photos of a data set like COCO are. (The benchmark's dark room is ~0.06 plus the lamp's spill.)

``variant="lamp"``: the training family with a bright tube lamp lying among the clutter (the
  benchmark's ``meshes/lamp_tube.ply``, radiance drawn from ``LAMP_RADIANCE``, a colour temperature
  of its own) in rooms from dark to normally lit (``LAMP_ROOM_IRRADIANCE``): the lamp is in most
  views, so the camera's veiling glare, a blown-out source and light from below and the side are
  in the data, as night-time photos of lamps are in COCO. (Data made from it are captured
  object-metered: ``glowsim data make --family-variant lamp``, `glowsim.perception.data`.)

``variant="ood"`` (for out-of-distribution experiments): the same objects under conditions the
training family never shows: saturated coloured lights (one or two, sometimes low and grazing),
unusual tables (checkerboard, glossy black, brushed metal, saturated colours), coloured walls
behind the table, and unusual layouts (tight clusters, a row, a wide scatter to the edges of the
view, a larger size jitter), plus more distractors.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Sequence

import numpy as np

from glowsim.errors import UserError
from glowsim.io import write_bytes_atomic
from glowsim.paths import MESHES_DIR
from glowsim.scene.classes import DEFAULT_CLASSES

VARIANTS: tuple[str, ...] = ("train", "ood", "dim", "lamp")
DISTRACTORS: tuple[str, ...] = ("plate", "wooden_block", "marker_card")
_VARIANT_KEY = {"train": 0, "ood": 1, "dim": 2, "lamp": 3}

# Where the clutter may go: within a disc around the origin that a wrist camera 35-60 cm away
# sees, and away from the table edge.
_EDGE_MARGIN = 0.03


# ------------------------------------------------------------------------------------ footprints
@dataclass(frozen=True)
class Footprint:
    """A mesh's footprint on the table: the convex hull (counter-clockwise, metres) of its
    vertices projected on z = 0, and its height."""

    name: str
    hull: np.ndarray
    height: float

    @property
    def radius(self) -> float:
        return float(np.max(np.linalg.norm(self.hull, axis=1)))

    @property
    def area(self) -> float:
        return polygon_area(self.hull)


def polygon_area(poly: np.ndarray) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return float(0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def convex_hull_2d(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull of 2-D points (Andrew's monotone chain), no repeated end."""
    pts = np.unique(np.round(np.asarray(points, dtype=np.float64), 7), axis=0)
    if len(pts) < 3:
        return pts
    order = np.lexsort((pts[:, 1], pts[:, 0]))
    pts = pts[order]

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[np.ndarray] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list[np.ndarray] = []
    for p in pts[::-1]:
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def _read_ply_vertices(path: Path) -> np.ndarray:
    import trimesh

    mesh = trimesh.load(path, force="mesh", process=False)
    return np.asarray(mesh.vertices, dtype=np.float64)


@lru_cache(maxsize=64)
def _footprint_cached(path_str: str, mtime_ns: int) -> Footprint:
    path = Path(path_str)
    try:
        verts = _read_ply_vertices(path)
    except Exception as exc:  # a damaged file: say which and what to do
        raise UserError(f"cannot read mesh {path}: {exc}",
                        "rebuild the shipped assets with `glowsim assets build`") from None
    if verts.ndim != 2 or len(verts) < 3:
        raise UserError(f"mesh {path} has no vertices", "rebuild it with `glowsim assets build`")
    hull = convex_hull_2d(verts[:, :2])
    return Footprint(path.stem, hull, float(verts[:, 2].max()))


def mesh_footprint(name: str, meshes_dir: Path | None = None) -> Footprint:
    """The footprint of ``meshes/<name>.ply`` (cached per file version)."""
    path = Path(meshes_dir or MESHES_DIR) / f"{name}.ply"
    if not path.is_file():
        raise UserError(f"mesh {path} is missing",
                        "generate the shipped meshes with `glowsim assets build`")
    return _footprint_cached(str(path), path.stat().st_mtime_ns)


def place_hull(hull: np.ndarray, x: float, y: float, yaw_deg: float, scale: float = 1.0) -> np.ndarray:
    """A footprint scaled, rotated by ``yaw_deg`` about z and moved to (x, y) (Mitsuba's order)."""
    t = math.radians(yaw_deg)
    c, s = math.cos(t), math.sin(t)
    rot = np.array([[c, -s], [s, c]])
    return (np.asarray(hull) * scale) @ rot.T + np.array([x, y])


def edge_normals(poly: np.ndarray) -> np.ndarray:
    """Unit outward normals of a counter-clockwise polygon's edges."""
    edges = np.roll(poly, -1, axis=0) - poly
    normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1)
    lengths = np.linalg.norm(normals, axis=1)
    keep = lengths > 1e-12
    return normals[keep] / lengths[keep, None]


def convex_overlap(a: np.ndarray, b: np.ndarray, margin: float = 0.0,
                   normals: np.ndarray | None = None) -> bool:
    """True when convex polygons ``a`` and ``b`` come closer than ``margin`` along every separating
    axis of their edges (separating-axis test; exact for margin 0, conservative otherwise).
    ``normals``: the stacked edge normals of both, when already known."""
    if normals is None:
        normals = np.vstack([edge_normals(a), edge_normals(b)])
    pa = a @ normals.T
    pb = b @ normals.T
    gap = np.maximum(pb.min(axis=0) - pa.max(axis=0), pa.min(axis=0) - pb.max(axis=0))
    return not bool(np.any(gap >= margin))


# ----------------------------------------------------------------------------------- formatting
def _f(v: float, nd: int = 4) -> str:
    s = f"{float(v):.{nd}f}"
    if s.startswith("-") and float(s) == 0.0:
        s = s[1:]
    return s


def _rgb(c: Sequence[float]) -> str:
    return ", ".join(_f(x, 4) for x in c)


def _hsv(h: float, s: float, v: float) -> tuple[float, float, float]:
    h = (h % 1.0) * 6.0
    i = int(h) % 6
    f = h - int(h)
    p, q, t = v * (1 - s), v * (1 - s * f), v * (1 - s * (1 - f))
    return [(v, t, p), (q, v, p), (p, v, t), (p, q, v), (t, p, v), (v, p, q)][i]


def _kelvin_tint(kelvin: float) -> tuple[float, float, float]:
    """An approximate, luminance-normalised RGB tint of a black body (2700-6500 K is enough)."""
    t = kelvin / 100.0
    r = 1.0 if t <= 66 else min(1.0, 1.292936 * (t - 60) ** -0.1332047592)
    g = (0.3900815787 * math.log(t) - 0.6318414437) if t <= 66 else 1.1298908609 * (t - 60) ** -0.0755148492
    b = 1.0 if t >= 66 else (0.0 if t <= 19 else 0.5432067891 * math.log(t - 10) - 1.1962540891)
    rgb = np.clip(np.array([r, g, b]), 0.0, 1.0)
    lum = 0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2]
    return tuple(float(x) for x in rgb / lum)


def _indent(text: str, n: int) -> str:
    pad = " " * n
    return "\n".join(pad + line if line else line for line in text.splitlines())


# ------------------------------------------------------------------------------------- materials
def _bitmap(name: str, tex: str, to_uv: tuple[float, float, float, float] | None = None) -> str:
    xml = f'<texture type="bitmap" name="{name}">\n    <string name="filename" value="textures/{tex}.png"/>\n'
    if to_uv is not None:
        su, sv, ou, ov = to_uv
        xml += (f'    <transform name="to_uv">\n        <scale x="{_f(su)}" y="{_f(sv)}"/>\n'
                f'        <translate x="{_f(ou)}" y="{_f(ov)}"/>\n    </transform>\n')
    return xml + "</texture>"


def _diffuse(refl: str) -> str:
    return f'<bsdf type="diffuse">\n{_indent(refl, 4)}\n</bsdf>'


def _rough_plastic(refl: str, alpha: float) -> str:
    return (f'<bsdf type="roughplastic">\n    <string name="distribution" value="ggx"/>\n'
            f'    <float name="alpha" value="{_f(alpha)}"/>\n{_indent(refl, 4)}\n</bsdf>')


def _plastic(refl: str) -> str:
    return f'<bsdf type="plastic">\n{_indent(refl, 4)}\n</bsdf>'


def _conductor(material: str, alpha: float) -> str:
    return (f'<bsdf type="roughconductor">\n    <string name="material" value="{material}"/>\n'
            f'    <string name="distribution" value="ggx"/>\n'
            f'    <float name="alpha" value="{_f(alpha)}"/>\n</bsdf>')


def _blend(weight: float, a: str, b: str) -> str:
    """``weight`` = 0 gives ``a``, 1 gives ``b``."""
    return (f'<bsdf type="blendbsdf">\n    <float name="weight" value="{_f(weight)}"/>\n'
            f'{_indent(a, 4)}\n{_indent(b, 4)}\n</bsdf>')


def _refl_rgb(c: Sequence[float]) -> str:
    return f'<rgb name="reflectance" value="{_rgb(c)}"/>'


def _diff_rgb(c: Sequence[float]) -> str:
    return f'<rgb name="diffuse_reflectance" value="{_rgb(c)}"/>'


def _object_bsdf(cls: str, rng: np.random.Generator, ood: bool) -> str:
    """A randomised, plausible material for an object of class ``cls``."""
    u = rng.random
    if cls == "apple":
        tex = _rough_plastic(_bitmap("diffuse_reflectance", "apple"), 0.15 + 0.2 * u())
        hue = [0.0, 0.02, 0.08, 0.14, 0.25][int(rng.integers(5))] + 0.02 * u()
        tint = _rough_plastic(_diff_rgb(_hsv(hue, 0.7 + 0.25 * u(), 0.35 + 0.4 * u())), 0.2)
        return _blend(0.0 if u() < 0.4 else 0.2 + 0.5 * u(), tex, tint)
    if cls == "banana":
        tex = _rough_plastic(_bitmap("diffuse_reflectance", "banana"), 0.3 + 0.2 * u())
        # ripeness: toward green (unripe) or brown (overripe), or the texture as it is
        ripe = (0.22 + 0.04 * u(), 0.7, 0.45) if u() < 0.5 else (0.07 + 0.02 * u(), 0.75, 0.25)
        tint = _diffuse(_refl_rgb(_hsv(*ripe)))
        return _blend(0.0 if u() < 0.35 else 0.15 + 0.45 * u(), tex, tint)
    if cls == "book":
        tex = _rough_plastic(_bitmap("diffuse_reflectance", "book_cover"), 0.2 + 0.3 * u())
        tint = _rough_plastic(_diff_rgb(_hsv(u(), 0.3 + 0.6 * u(), 0.15 + 0.6 * u())), 0.3)
        return _blend(0.0 if u() < 0.4 else 0.2 + 0.5 * u(), tex, tint)
    if cls == "cup":
        # glazed ceramic: the shipped glaze texture, or a mug of another colour
        pick = u()
        if pick < 0.3:
            col = (0.8 + 0.1 * u(),) * 3  # white ceramic
        elif pick < 0.4:
            col = _hsv(0.1 + 0.05 * u(), 0.15, 0.75 + 0.1 * u())  # cream
        else:
            col = _hsv(u(), 0.45 + 0.5 * u(), 0.2 + 0.6 * u())
        smooth = u() < 0.6
        alpha = 0.03 + 0.1 * u()

        def glaze(refl: str) -> str:
            return _plastic(refl) if smooth else _rough_plastic(refl, alpha)

        textured = glaze(_bitmap("diffuse_reflectance", "cup"))
        if u() < 0.4:
            return textured
        return _blend(0.6 + 0.4 * u(), textured, glaze(_diff_rgb(col)))
    if cls == "mouse":
        pick = u()
        if pick < 0.7:
            col = (0.02 + 0.06 * u(),) * 3  # dark plastic
        elif pick < 0.85:
            col = (0.6 + 0.25 * u(),) * 3
        else:
            col = _hsv(u(), 0.5 + 0.4 * u(), 0.15 + 0.4 * u())
        return _rough_plastic(_diff_rgb(col), 0.15 + 0.3 * u())
    if cls in ("fork", "spoon"):
        if u() < (0.3 if ood else 0.15):  # plastic cutlery
            return _rough_plastic(_diff_rgb(_hsv(u(), 0.6 * u(), 0.3 + 0.6 * u())), 0.1 + 0.2 * u())
        return _conductor(["Al", "Cr", "Ag"][int(rng.integers(3))], 0.06 + 0.18 * u())
    if cls == "scissors":
        # the mask texture: 0 on blades and screw (metal), 1 on arms and rings (plastic)
        pick = u()
        if pick < 0.25:
            col = (0.02 + 0.05 * u(),) * 3
        else:
            col = _hsv([0.0, 0.03, 0.08, 0.6, 0.35, 0.8][int(rng.integers(6))] + 0.02 * u(),
                       0.6 + 0.35 * u(), 0.25 + 0.5 * u())
        metal = _conductor(["Al", "Cr"][int(rng.integers(2))], 0.08 + 0.14 * u())
        handle = _rough_plastic(_diff_rgb(col), 0.2 + 0.3 * u())
        return (f'<bsdf type="blendbsdf">\n'
                f'    <texture type="bitmap" name="weight">\n'
                f'        <string name="filename" value="textures/scissors_material.png"/>\n'
                f'        <string name="filter_type" value="nearest"/>\n'
                f'        <boolean name="raw" value="true"/>\n'
                f'    </texture>\n{_indent(metal, 4)}\n{_indent(handle, 4)}\n</bsdf>')
    # a class outside the shipped eight (extended vocabulary): grey plastic
    return _rough_plastic(_diff_rgb(_hsv(u(), 0.5 * u(), 0.2 + 0.6 * u())), 0.2 + 0.3 * u())


def _distractor_bsdf(kind: str, rng: np.random.Generator) -> str:
    u = rng.random
    if kind == "plate":
        col = (0.8 + 0.1 * u(),) * 3 if u() < 0.7 else _hsv(u(), 0.3 + 0.5 * u(), 0.3 + 0.5 * u())
        return _plastic(_diff_rgb(col))
    if kind == "wooden_block":
        wood = _diffuse('<texture type="bitmap" name="reflectance">\n'
                        '    <string name="filename" value="textures/table_wood.png"/>\n</texture>')
        return _blend(0.5 * u(), wood, _diffuse(_refl_rgb(_hsv(0.08 + 0.04 * u(), 0.5, 0.5))))
    card = _diffuse('<texture type="bitmap" name="reflectance">\n'
                    '    <string name="filename" value="textures/marker_card.png"/>\n</texture>')
    return card if u() < 0.7 else _diffuse(_refl_rgb((0.75 + 0.15 * u(),) * 3))  # a blank card


# --------------------------------------------------------------------------------------- layouts
@dataclass(frozen=True)
class Placement:
    shape_id: str
    mesh: str
    category: str | None          # None for distractors (scenery)
    x: float
    y: float
    yaw_deg: float
    scale: float
    hull: np.ndarray              # the placed footprint (metres, world)
    radius: float                 # of a circle about (x, y) that holds the footprint
    normals: np.ndarray = field(repr=False, compare=False, default=None)  # of the hull's edges


@dataclass(frozen=True)
class FamilyMember:
    """What a family member holds: its seed and variant, the objects placed (shape ids, in the
    order they appear in the XML) and the distractors."""

    seed: int
    variant: str
    shape_ids: tuple[str, ...]
    distractors: tuple[str, ...]
    layout: str

    @property
    def classes(self) -> tuple[str, ...]:
        return tuple(sorted({sid.partition("__")[0] for sid in self.shape_ids}))

    @property
    def description(self) -> str:
        extra = f"; distractors: {', '.join(self.distractors)}" if self.distractors else ""
        return (f"{self.variant} seed {self.seed}: {len(self.shape_ids)} objects "
                f"({', '.join(self.shape_ids)}){extra}; layout {self.layout}")

    def __str__(self) -> str:
        return self.description


@dataclass(frozen=True)
class _Spec:
    member: FamilyMember
    placements: tuple[Placement, ...]
    xml: str


def _choose_objects(rng: np.random.Generator, classes: tuple[str, ...], ood: bool) -> list[str]:
    n = int(rng.integers(3, min(8, len(classes)) + 1))
    picked = sorted(rng.choice(len(classes), size=n, replace=False).tolist())
    names = [classes[i] for i in picked]
    if rng.random() < (0.45 if ood else 0.3):  # duplicates
        for _ in range(int(rng.integers(1, 3))):
            names.append(names[int(rng.integers(len(names)))])
    return names


def _layout(rng: np.random.Generator, items: list[tuple[str, str, str | None]],
            table_half: tuple[float, float], ood: bool) -> tuple[str, list[Placement]]:
    """Place ``items`` (shape id, mesh, category) without overlapping footprints."""
    if ood:
        style = ["cluster", "row", "scatter"][int(rng.integers(3))]
    else:
        style = "spread"
    spread = {"spread": 0.13 + 0.07 * rng.random(), "cluster": 0.07 + 0.03 * rng.random(),
              "row": 0.2, "scatter": 0.26 + 0.06 * rng.random()}[style]
    margin = 0.002 if style == "cluster" else 0.008
    row_angle = rng.random() * math.pi
    foot = {m: mesh_footprint(m) for _, m, _ in items}
    # a disc that can hold the footprints at a packing density a random layout reaches
    total = sum(foot[m].area for _, m, _ in items)
    density = {"cluster": 0.45, "spread": 0.35, "row": 0.3, "scatter": 0.25}[style]
    spread = max(spread, math.sqrt(total / (math.pi * density)))
    # biggest first, ties in the given order: large things are the hardest to fit
    order = sorted(range(len(items)), key=lambda i: -foot[items[i][1]].area)
    placed: list[Placement] = []
    hx, hy = table_half[0] - _EDGE_MARGIN, table_half[1] - _EDGE_MARGIN
    for i in order:
        sid, mesh, cat = items[i]
        fp = foot[mesh]
        jitter = 0.25 if ood else 0.08
        scale = float(1.0 + jitter * (2 * rng.random() - 1))
        ok = False
        radius = spread
        width = 0.04
        for attempt in range(1000):
            if attempt and attempt % 40 == 0:
                radius *= 1.1  # crowded: let the layout grow
                width *= 1.2
            if style == "row":
                t = (2 * rng.random() - 1) * (radius + 0.1)
                off = width * (2 * rng.random() - 1)
                x = t * math.cos(row_angle) - off * math.sin(row_angle)
                y = t * math.sin(row_angle) + off * math.cos(row_angle)
            else:
                r = radius * math.sqrt(rng.random())
                a = 2 * math.pi * rng.random()
                x, y = r * math.cos(a), r * math.sin(a)
            yaw = 360.0 * rng.random()
            x, y, yaw = round(x, 4), round(y, 4), round(yaw, 2)
            scale = round(scale, 4)
            hull = place_hull(fp.hull, x, y, yaw, scale)
            if (np.abs(hull[:, 0]).max() > hx) or (np.abs(hull[:, 1]).max() > hy):
                continue
            rad = fp.radius * scale
            near = [p for p in placed if math.hypot(x - p.x, y - p.y) < rad + p.radius + margin]
            if near:
                normals = edge_normals(hull)
                if any(convex_overlap(hull, p.hull, margin, np.vstack([normals, p.normals]))
                       for p in near):
                    continue
            placed.append(Placement(sid, mesh, cat, x, y, yaw, scale, hull, rad, edge_normals(hull)))
            ok = True
            break
        # what does not fit on the table is left out (the member's description lists what was
        # placed); with the shipped meshes this is rare and only happens to crowded OOD rows
    # XML order: the input order, not the placement order
    rank = {it[0]: k for k, it in enumerate(items)}
    placed.sort(key=lambda p: rank[p.shape_id])
    return style, placed


# ----------------------------------------------------------------------------------------- scene
def _table_bsdf(rng: np.random.Generator, ood: bool, half: tuple[float, float]) -> str:
    u = rng.random
    rep = (2 * half[0] / (0.5 + 0.5 * u()), 2 * half[1] / (0.5 + 0.5 * u()))
    wood_tex = _bitmap("diffuse_reflectance", "table_wood", (rep[0], rep[1], u(), u()))
    if not ood:
        pick = u()
        if pick < 0.5:  # wood, sometimes tinted lighter or darker
            wood = _rough_plastic(wood_tex, 0.2 + 0.4 * u())
            if u() < 0.5:
                return wood
            return _blend(0.2 + 0.4 * u(), wood,
                          _diffuse(_refl_rgb(_hsv(0.07 + 0.04 * u(), 0.3 + 0.4 * u(), 0.1 + 0.6 * u()))))
        if pick < 0.8:  # laminate: white, grey, beige
            col = _hsv(0.08 + 0.05 * u(), 0.25 * u(), 0.25 + 0.6 * u())
            return _rough_plastic(_diff_rgb(col), 0.2 + 0.5 * u())
        return _diffuse(_refl_rgb(_hsv(u(), 0.15 + 0.3 * u(), 0.2 + 0.5 * u())))  # painted
    pick = u()
    if pick < 0.3:
        c0 = _hsv(u(), 0.8 * u(), 0.1 + 0.2 * u())
        c1 = _hsv(u(), 0.8 * u(), 0.6 + 0.3 * u())
        n = 4 + int(rng.integers(12))
        return (f'<bsdf type="diffuse">\n    <texture type="checkerboard" name="reflectance">\n'
                f'        <rgb name="color0" value="{_rgb(c0)}"/>\n'
                f'        <rgb name="color1" value="{_rgb(c1)}"/>\n'
                f'        <transform name="to_uv">\n            <scale x="{n}" y="{n}"/>\n'
                f'        </transform>\n    </texture>\n</bsdf>')
    if pick < 0.5:  # glossy black
        return _rough_plastic(_diff_rgb((0.01 + 0.02 * u(),) * 3), 0.02 + 0.05 * u())
    if pick < 0.7:  # brushed metal
        return _conductor(["Al", "Cr"][int(rng.integers(2))], 0.15 + 0.25 * u())
    return _diffuse(_refl_rgb(_hsv(u(), 0.75 + 0.2 * u(), 0.3 + 0.5 * u())))  # saturated colour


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


#: Shape id of the ``lamp`` variant's tube lamp: scenery, never a box.
LAMP_ID = "lamp"
#: Room-light range (irradiance at the table centre) of each variant.
_ROOM_RANGE = {"train": ROOM_IRRADIANCE, "ood": ROOM_IRRADIANCE, "dim": DIM_IRRADIANCE,
               "lamp": LAMP_ROOM_IRRADIANCE}


def _log_uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return math.exp(math.log(lo) + (math.log(hi) - math.log(lo)) * rng.random())


def _placed_shape(p: "Placement", body: str) -> str:
    """A placed mesh: its ply, its transform (scale, yaw, position on the table) and ``body``
    (its bsdf, and an emitter for a lamp)."""
    return (f'<shape type="ply" id="{p.shape_id}">\n'
            f'    <string name="filename" value="meshes/{p.mesh}.ply"/>\n'
            f'    <transform name="to_world">\n'
            f'        <scale value="{_f(p.scale)}"/>\n'
            f'        <rotate z="1" angle="{_f(p.yaw_deg, 2)}"/>\n'
            f'        <translate x="{_f(p.x)}" y="{_f(p.y)}" z="0"/>\n'
            f'    </transform>\n{_indent(body, 4)}\n</shape>')


def _lamp(rng: np.random.Generator, p: "Placement") -> tuple[str, tuple[str, str]]:
    """The tube lamp at placement ``p``: its xml and its ``<default>`` (``lamp_radiance``)."""
    radiance = _log_uniform(rng, *LAMP_RADIANCE)
    color = np.array(_kelvin_tint(2700 + 3800 * rng.random()))
    body = ('<bsdf type="diffuse">\n    <rgb name="reflectance" value="0.8"/>\n</bsdf>\n'
            '<emitter type="area">\n    <rgb name="radiance" value="$lamp_radiance"/>\n</emitter>')
    return _placed_shape(p, body), ("lamp_radiance", _rgb(color * radiance))


def _lights(rng: np.random.Generator, ood: bool, irradiance: tuple[float, float] = ROOM_IRRADIANCE
            ) -> tuple[str, list[tuple[str, str]]]:
    """Ceiling light(s) and ambient: the xml and the ``<default>`` parameters it uses
    (``ceiling_radiance`` and, for a second OOD light, ``ceiling_radiance_2``, as "r, g, b";
    ``ambient``, a grey radiance). ``irradiance``: the range the light's irradiance at the table
    centre is drawn from (log-uniform)."""
    u = rng.random
    target_e = _log_uniform(rng, *irradiance)  # irradiance at origin
    n_lights = 1 if not ood else 1 + int(u() < 0.5)
    xml = []
    defaults: list[tuple[str, str]] = []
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
            color = np.array(_hsv(u(), 0.6 + 0.35 * u(), 1.0))
            color = color / (0.2126 * color[0] + 0.7152 * color[1] + 0.0722 * color[2])
        else:
            color = np.array(_kelvin_tint(2700 + 3800 * u()))
        name = "ceiling_radiance" if k == 0 else f"ceiling_radiance_{k + 1}"
        sid = "ceiling_light" if k == 0 else f"ceiling_light_{k + 1}"
        defaults.append((name, _rgb(color * radiance)))
        xml.append(
            f'<shape type="rectangle" id="{sid}">\n'
            f'    <transform name="to_world">\n'
            f'        <scale x="{_f(w / 2)}" y="{_f(d / 2)}" z="1"/>\n'
            f'        <lookat origin="{_f(ox)}, {_f(oy)}, {_f(h)}" target="0, 0, 0" up="0, 0, 1"/>\n'
            f'    </transform>\n'
            f'    <bsdf type="diffuse">\n        <rgb name="reflectance" value="0.8"/>\n    </bsdf>\n'
            f'    <emitter type="area">\n'
            f'        <rgb name="radiance" value="${name}"/>\n'
            f'    </emitter>\n</shape>')
    ambient = target_e * (0.03 + 0.12 * u()) / math.pi
    defaults.insert(0, ("ambient", _f(ambient, 5)))
    return "\n".join(xml), defaults


def _walls(rng: np.random.Generator) -> str:
    """OOD only: coloured walls behind two or three sides of the table."""
    u = rng.random
    out = []
    sides = [(0.0, 0.75), (90.0, 0.75), (180.0, 0.75), (270.0, 0.75)]
    first = int(rng.integers(4))
    for k in range(2 + int(u() < 0.5)):
        ang, dist = sides[(first + k) % 4]
        a = math.radians(ang)
        ox, oy = dist * math.cos(a), dist * math.sin(a)
        col = _hsv(u(), 0.3 + 0.6 * u(), 0.2 + 0.6 * u())
        out.append(
            f'<shape type="rectangle" id="wall_{k + 1}">\n'
            f'    <transform name="to_world">\n'
            f'        <scale x="1.2" y="0.8" z="1"/>\n'
            f'        <lookat origin="{_f(ox)}, {_f(oy)}, 0.3" target="0, 0, 0.3" up="0, 0, 1"/>\n'
            f'    </transform>\n'
            f'    <bsdf type="diffuse">\n        <rgb name="reflectance" value="{_rgb(col)}"/>\n'
            f'    </bsdf>\n</shape>')
    return "\n".join(out)


def _assets_token() -> tuple:
    """Changes whenever a shipped mesh does, so that cached members follow the assets."""
    d = Path(MESHES_DIR)
    if not d.is_dir():
        return (str(d),)
    return (str(d),) + tuple((p.name, p.stat().st_mtime_ns, p.stat().st_size)
                             for p in sorted(d.glob("*.ply")))


def _build(seed: int, variant: str, classes: tuple[str, ...] = DEFAULT_CLASSES) -> _Spec:
    if variant not in VARIANTS:
        raise UserError(f"unknown scene family variant {variant!r}",
                        f"choose one of {', '.join(VARIANTS)}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise UserError(f"family seed must be a non-negative integer, got {seed!r}")
    return _build_cached(int(seed), variant, tuple(classes), _assets_token())


@lru_cache(maxsize=256)
def _build_cached(seed: int, variant: str, classes: tuple[str, ...], _token: tuple) -> _Spec:
    ood = variant == "ood"
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([int(seed), _VARIANT_KEY[variant]])))

    names = _choose_objects(rng, classes, ood)
    counts: dict[str, int] = {}
    items: list[tuple[str, str, str | None]] = []
    for cls in sorted(names, key=lambda c: classes.index(c)):
        counts[cls] = counts.get(cls, 0) + 1
        items.append((f"{cls}__{counts[cls]}", cls, cls))
    n_distr = int(rng.integers(0, 4)) if not ood else int(rng.integers(1, 5))
    dcount: dict[str, int] = {}
    for _ in range(n_distr):
        kind = DISTRACTORS[int(rng.integers(len(DISTRACTORS)))]
        dcount[kind] = dcount.get(kind, 0) + 1
        items.append((f"distractor_{kind}_{dcount[kind]}", kind, None))
    if variant == "lamp":   # placed with the clutter, so it lies among (and lights) the objects
        items.append((LAMP_ID, "lamp_tube", None))

    table_half = (0.5 + 0.3 * rng.random(), 0.35 + 0.15 * rng.random())
    style, placed = _layout(rng, items, table_half, ood)
    table = _table_bsdf(rng, ood, table_half)
    lights, defaults = _lights(rng, ood, _ROOM_RANGE[variant])
    walls = _walls(rng) if ood else ""

    shapes = []
    for p in placed:
        if p.shape_id == LAMP_ID:
            xml, default = _lamp(rng, p)
            shapes.append(xml)
            defaults.append(default)
            continue
        bsdf = _object_bsdf(p.category, rng, ood) if p.category else _distractor_bsdf(p.mesh, rng)
        shapes.append(_placed_shape(p, bsdf))

    member = FamilyMember(
        seed=int(seed), variant=variant,
        shape_ids=tuple(p.shape_id for p in placed if p.category),
        distractors=tuple(p.shape_id for p in placed if not p.category and p.shape_id != LAMP_ID),
        layout=style)
    body = "\n\n".join(
        [f'<emitter type="constant" id="ambient_light">\n'
         f'    <rgb name="radiance" value="$ambient"/>\n</emitter>',
         lights,
         f'<shape type="rectangle" id="table">\n'
         f'    <transform name="to_world">\n'
         f'        <scale x="{_f(table_half[0])}" y="{_f(table_half[1])}" z="1"/>\n'
         f'    </transform>\n{_indent(table, 4)}\n</shape>',
         '<shape type="rectangle" id="floor">\n'
         '    <transform name="to_world">\n'
         '        <scale x="3" y="3" z="1"/>\n        <translate z="-0.75"/>\n'
         '    </transform>\n'
         '    <bsdf type="diffuse">\n        <rgb name="reflectance" value="0.25"/>\n    </bsdf>\n'
         '</shape>']
        + ([walls] if walls else []) + shapes)
    header = (f'<?xml version="1.0" encoding="utf-8"?>\n'
              f'<!-- glowsim scene family "{variant}", seed {int(seed)}: generated by '
              f'glowsim.scene.family, do not edit. -->\n'
              f'<!-- {member.description} -->\n'
              f'<scene version="3.0.0">\n'
              + "".join(f'    <default name="{k}" value="{v}"/>\n' for k, v in defaults) + "\n")
    xml = header + _indent(body, 4) + "\n</scene>\n"
    return _Spec(member, tuple(placed), xml)


# ------------------------------------------------------------------------------------------- API
def family_scene_xml(seed: int, variant: str = "train") -> str:
    """The XML of family member ``seed`` (the same seed gives the same bytes)."""
    return _build(seed, variant).xml


def write_family_scene(seed: int, out_path: Path, variant: str = "train") -> Path:
    """Write family member ``seed`` to ``out_path`` (atomically) and return the path."""
    out_path = Path(out_path)
    write_bytes_atomic(out_path, family_scene_xml(seed, variant).encode("utf-8"))
    return out_path


def family_member(seed: int, variant: str = "train") -> FamilyMember:
    """What member ``seed`` holds, without writing it."""
    return _build(seed, variant).member


def family_layout(seed: int, variant: str = "train") -> tuple[Placement, ...]:
    """The placed objects and distractors of member ``seed`` with their world footprints."""
    return _build(seed, variant).placements


def list_family(n: int, seed0: int = 0, variant: str = "train") -> list[FamilyMember]:
    """Members ``seed0 .. seed0 + n - 1``; ``str(member)`` is a one-line description."""
    if n < 0:
        raise UserError(f"number of family members must be >= 0, got {n}")
    return [family_member(s, variant) for s in range(seed0, seed0 + n)]


def family_filename(seed: int, variant: str = "train") -> str:
    """The file name ``write_family`` gives member ``seed``: ``family_<variant>_<seed:05d>.xml``."""
    return f"family_{variant}_{int(seed):05d}.xml"


def write_family(out_dir: Path, n: int, seed0: int = 0, variant: str = "train") -> list[Path]:
    """Write members ``seed0 .. seed0 + n - 1`` into ``out_dir`` (for ``glowsim render``)."""
    from glowsim.io import ensure_writable_dir

    out = ensure_writable_dir(Path(out_dir))
    return [write_family_scene(m.seed, out / family_filename(m.seed, variant), variant)
            for m in list_family(n, seed0, variant)]
