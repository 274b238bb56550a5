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

LAMP_LENGTH, LAMP_RADIUS = 0.60, 0.015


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


SCENERY_BUILDERS = {"plate": plate, "wooden_block": wooden_block, "marker_card": marker_card,
                    "lamp_tube": lamp_tube}
