"""Procedural meshes of the scenery: distractors (plate, wooden block, marker card) and the tube
lamp that the benchmark scene makes emissive. Same conventions as glowsim.scene.meshes."""
from __future__ import annotations

import itertools

import numpy as np
from scipy.spatial import ConvexHull

from glowsim.scene.meshes_core import (Mesh, box, fillet_polyline, make_part, place_on_table,
                                       revolve, rounded_rect, sweep)

CM = 0.01
# the wooden block's UVs sample table_wood.png at this many metres per texture repeat
WOOD_UV_METRES = 0.40
# the marker card's sides and back sample the card's white margin here
CARD_MARGIN_UV = (0.01, 0.01)

LAMP_LENGTH, LAMP_RADIUS = 0.60, 0.015     # the training family's bare tube (scene family 'lamp')
# The benchmark's lamp, measured from the real captures (docs/scene-authoring.md, "The lamp"):
# a white plastic housing with rounded ends, 36 x 8.5 x 3.5 cm, and on top of it the emitting
# part of the opal diffuser over the fluorescent tube, 19 x 5.5 cm and 2 cm high, set 3 cm
# towards the housing's far end (the near end holds the switch and the cable). The emitting
# length is the captures' blown-out region's (its length, `glowsim.sensor.stats.blown_axes`,
# median 225 px over the default captures, against 301 px for a 25 cm diffuser with the same
# camera): over a tube's ends (its electrodes) a diffuser is dim, and what saturates is its middle.
LAMP_HOUSING = (0.36, 0.085, 0.035)           # length, width, height (m)
LAMP_DIFFUSER = (0.19, 0.055, 0.02)           # length, width, height above the housing (m)
LAMP_DIFFUSER_OFFSET = 0.03                   # its centre's offset along +x from the housing's (m)


def plate() -> Mesh:
    """26 cm dinner plate: foot ring, flat well, flared rim with a rounded lip, 4 mm thick."""
    pts = np.array([(0, 0.3), (5.6, 0.3), (5.9, 0.0), (6.5, 0.0), (6.8, 0.3), (8.9, 0.75),
                    (12.95, 1.9), (13.05, 2.1), (12.85, 2.25), (8.7, 1.15), (8.2, 0.75),
                    (0, 0.7)])
    radii = np.array([0, 0.2, 0.1, 0.1, 0.2, 1.0, 0.1, 0.1, 0.1, 1.0, 0.5, 0])
    prof = fillet_polyline(pts * CM, radii * CM, arc_step_deg=10, max_seg=1.0 * CM)
    return place_on_table(revolve(prof, 112, crease_deg=40))


def wooden_block() -> Mesh:
    """8 x 5 x 4 cm toy block with 3 mm chamfers; planar UVs into table_wood.png."""
    a, b, h, c = 4.0 * CM, 2.5 * CM, 2.0 * CM, 0.3 * CM
    pts = []
    for sx, sy, sz in itertools.product((-1, 1), repeat=3):
        pts += [(sx * a, sy * (b - c), sz * (h - c)), (sx * (a - c), sy * b, sz * (h - c)),
                (sx * (a - c), sy * (b - c), sz * h)]
    pts = np.array(pts)
    hull = ConvexHull(pts)
    faces = hull.simplices.copy()
    nrm = np.cross(pts[faces[:, 1]] - pts[faces[:, 0]], pts[faces[:, 2]] - pts[faces[:, 0]])
    flip = np.einsum("ij,ij->i", nrm, hull.equations[:, :3]) < 0
    faces[flip] = faces[flip][:, ::-1]
    soup = pts[faces].reshape(-1, 3)
    axis = np.argmax(np.abs(hull.equations[:, :3]), axis=1)
    uv_axes = np.array([[1, 2], [0, 2], [0, 1]])[np.repeat(axis, 3)]
    uv = (np.take_along_axis(soup, uv_axes, axis=1) + 0.1) / WOOD_UV_METRES
    m = make_part(soup, np.arange(len(soup)).reshape(-1, 3), uv, crease_deg=30)
    return place_on_table(m)


def marker_card() -> Mesh:
    """A6 card (148 x 105 mm, 0.6 mm thick); the top face shows textures/marker_card.png."""
    lx, ly, t = 14.8 * CM, 10.5 * CM, 0.06 * CM

    def uv_fn(q, sign):
        if sign != 3:
            return np.broadcast_to(np.array(CARD_MARGIN_UV), (len(q), 2)).copy()
        return np.stack([(q[:, 0] + lx / 2) / lx, (ly / 2 - q[:, 1]) / ly], 1)
    return place_on_table(box([-lx / 2, -ly / 2, 0.0], [lx / 2, ly / 2, t], uv_fn))


def lamp_tube() -> Mesh:
    """60 cm tube lamp of 3 cm diameter lying along x (axis at z = radius), flat end caps."""
    x = np.linspace(-LAMP_LENGTH / 2, LAMP_LENGTH / 2, 7)
    path = np.stack([x, np.zeros_like(x), np.full_like(x, LAMP_RADIUS)], 1)
    sec = rounded_rect(LAMP_RADIUS, LAMP_RADIUS, 64, 2.0)
    return place_on_table(sweep(path, sec, cap_start=True, cap_end=True))


def _stadium_slab(length: float, width: float, z0: float, z1: float, power: float,
                  n_end: int = 14) -> Mesh:
    """A slab whose plan is a stadium (a rectangle with half-disc ends) of the given length and
    width, between heights z0 and z1, its vertical section a superellipse of `power` (2: a half
    ellipse dome, large: a box); built by sweeping the section along the stadium's long axis with
    the section shrinking to a point over the rounded ends."""
    r = width / 2.0
    half = length / 2.0 - r
    a = np.linspace(0.0, np.pi / 2, n_end)[1:-1]     # over each rounded end; its tip is the cap
    # path along x: over the left end, the straight part, the right end; over an end the section
    # narrows to the disc's chord at x = ±(half + r cos a), of width 2 r sin a
    xs = np.r_[-(half + r * np.cos(a)), np.linspace(-half, half, 9), half + r * np.cos(a[::-1])]
    chord = np.r_[np.sin(a), np.ones(9), np.sin(a[::-1])]
    h = z1 - z0
    t = np.linspace(0.0, np.pi, 19)                  # the upper half of a superellipse, flat base
    e = 2.0 / power
    base = np.stack([np.sign(np.cos(t)) * np.abs(np.cos(t)) ** e, np.abs(np.sin(t)) ** e], 1)
    # the path runs at mid-height so that each cap's pole lies inside its (flat-based) section
    secs = np.stack([np.stack([base[:, 0] * r * c, (base[:, 1] - 0.5) * h], 1) for c in chord])
    path = np.stack([xs, np.zeros_like(xs), np.full_like(xs, z0 + 0.5 * h)], 1)
    return sweep(path, secs, cap_start=True, cap_end=True, crease_deg=60.0)


def lamp_housing() -> Mesh:
    """The benchmark lamp's white housing (`LAMP_HOUSING`): a stadium in plan with rounded top
    edges, standing on the table, centred on the origin, long along x."""
    length, width, height = LAMP_HOUSING
    return place_on_table(_stadium_slab(length, width, 0.0, height, power=6.0))


def lamp_diffuser() -> Mesh:
    """The benchmark lamp's emitting part (`LAMP_DIFFUSER`): an opal dome over the tube, a stadium
    in plan, sitting on the housing's top, in the housing's frame (its base at the housing's
    height, its centre `LAMP_DIFFUSER_OFFSET` along +x)."""
    length, width, height = LAMP_DIFFUSER
    m = _stadium_slab(length, width, 0.0, height, power=2.5)
    return m.transformed(None, (LAMP_DIFFUSER_OFFSET, 0.0, LAMP_HOUSING[2] - 0.002))


SCENERY_BUILDERS = {"plate": plate, "wooden_block": wooden_block, "marker_card": marker_card,
                    "lamp_tube": lamp_tube, "lamp_housing": lamp_housing,
                    "lamp_diffuser": lamp_diffuser}
