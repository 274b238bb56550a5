"""Procedural meshes of the eight object classes, at real-world size in metres.

One function per asset, each returning a `Mesh` in its natural resting pose with its long axis
along x, the centre of its footprint at the origin and its base on z = 0. Every mesh is a union of
closed, outward-oriented parts (see meshes_core). Textured meshes (apple, banana, book, cup) carry
per-vertex UVs that match the layouts in glowsim.scene.textures; scissors carry UVs that select
metal (u < 0.5) or plastic (u > 0.5) in textures/scissors_material.png (a blendbsdf weight).

Distractors and the lamp are in glowsim.scene.meshes_scenery.
"""
from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicSpline, PchipInterpolator

from glowsim.scene.meshes_core import (Mesh, bezier, box, concat, fillet_polyline, place_on_table,
                                       revolve, rot_x, rounded_rect, sweep)

CM = 0.01

# --- UV layouts shared with textures.py -------------------------------------------------------
APPLE_BODY_V = 0.92                 # apple body uses v in [0, 0.92] (0 = calyx, top = stem cavity)
APPLE_STEM_V = (0.955, 0.985)       # the stem samples a brown band at the bottom of the image
# banana: u along the fruit (0 = stalk end, 1 = blossom tip), v around; the five ridges sit at
BANANA_RIDGES_V = (0.05, 0.25, 0.45, 0.65, 0.85)
# book: one atlas image; u columns, v rows (v = 0 is the top edge of the book, x = +12 cm)
BOOK_ATLAS = {"back": (0.0, 0.38), "spine": (0.38, 0.46), "front": (0.46, 0.84),
              "pages": (0.84, 1.0), "pages_v": (0.0, 0.88), "edge_uv": (0.92, 0.95)}
SCISSORS_METAL_UV = (0.25, 0.5)
SCISSORS_PLASTIC_UV = (0.75, 0.5)


# ------------------------------------------------------------------------------------- apple
def apple() -> Mesh:
    """~8 cm apple: revolved spline profile with calyx and stem dimples, five soft lobes, stem."""
    ctrl = np.array([(0.0, 0.5), (0.5, 0.32), (1.0, 0.1), (1.8, 0.0), (2.6, 0.25), (3.3, 0.9),
                     (3.8, 1.9), (4.0, 3.1), (3.95, 4.2), (3.7, 5.2), (3.1, 6.2), (2.2, 6.85),
                     (1.3, 7.05), (0.7, 6.8), (0.3, 6.35), (0.0, 6.1)]) * CM
    chord = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(ctrl, axis=0), axis=1))]
    spl = CubicSpline(chord, ctrl, bc_type=((1, [1.0, 0.0]), (1, [-1.0, 0.0])))
    t = np.linspace(0.0, chord[-1], 60)
    prof = spl(t)
    prof[0, 0] = prof[-1, 0] = 0.0
    tn = t / chord[-1]
    lobe_w = np.exp(-((tn - 0.72) / 0.13) ** 2) + 0.7 * np.exp(-((tn - 0.18) / 0.08) ** 2)

    def radial(i, th):
        w = lobe_w[i]
        return 1.0 + 0.022 * w * np.cos(5 * th) + 0.012 * np.cos(th - 0.6) * np.sin(np.pi * tn[i])

    body = revolve(prof, 72, v=APPLE_BODY_V * tn, radial=radial)
    path = bezier([(0.0, 0.0, 5.7), (0.05, 0.0, 6.9), (0.45, 0.0, 7.75)], 14) * CM
    rad = np.linspace(0.17, 0.12, 14)[:, None, None] * CM
    stem = sweep(path, rad * rounded_rect(1.0, 1.0, 12, 2.0)[None], up=(0, 1, 0),
                 uv=((0.2, 0.8), APPLE_STEM_V))
    return place_on_table(concat([body, stem]))


# ------------------------------------------------------------------------------------ banana
def rounded_polygon(n_sides: int, m: int, power: float = 8.0, phase: float = -np.pi / 2) -> np.ndarray:
    """A polygon with soft corners and unit mean radius; face normal `phase` points at -b."""
    a = np.linspace(0.0, 2 * np.pi, m, endpoint=False)
    beta = phase + 2 * np.pi * np.arange(n_sides) / n_sides
    c = np.clip(np.cos(a[:, None] - beta[None, :]), 0.0, None)
    rho = (c ** power).sum(1) ** (-1.0 / power)
    rho /= rho.mean()
    return np.stack([rho * np.cos(a), rho * np.sin(a)], 1)


def banana() -> Mesh:
    """~19 cm banana lying on its side: a tapered sweep along a 70 degree arc, rounded
    pentagonal section with a flat face down, a cut stalk and a blunt blossom tip."""
    n = 96
    s = 0.5 - 0.5 * np.cos(np.pi * np.linspace(0.0, 1.0, n))          # denser at the ends
    rc, arc = 0.165, np.radians(70.0)
    phi = -arc / 2 + arc * s
    path = np.stack([rc * np.sin(phi), rc * (1 - np.cos(phi)), np.zeros(n)], 1)
    knots = np.array([(0.0, 0.42), (0.08, 0.45), (0.13, 0.56), (0.22, 1.35), (0.32, 1.72),
                      (0.5, 1.82), (0.7, 1.72), (0.84, 1.35), (0.94, 0.78), (0.985, 0.42),
                      (1.0, 0.0)])
    r = PchipInterpolator(knots[:, 0], knots[:, 1])(s) * CM
    r[-1] = 0.0
    sec = rounded_polygon(5, 60)
    sections = r[:, None, None] * sec[None]
    m = sweep(path, sections, up=(0, 0, 1), cap_start=True, cap_end=False,
              uv=((0.0, 1.0), (0.0, 1.0)))
    return place_on_table(m)


# -------------------------------------------------------------------------------------- book
BOOK_H, BOOK_W, BOOK_T = 0.24, 0.17, 0.03       # height (x), width (y), thickness (z)


def book() -> Mesh:
    """24 x 17 x 3 cm hardcover lying cover up: two boards overhanging the page block by 3 mm,
    a rounded spine on the +y side, and UVs into the jacket atlas textures/book_cover.png."""
    h, w, t = BOOK_H, BOOK_W, BOOK_T
    tb, ov = 0.0025, 0.003
    y_board = w / 2 - 0.004                  # boards end here on the spine side
    edge = np.array(BOOK_ATLAS["edge_uv"])
    pu0, pu1 = BOOK_ATLAS["pages"]
    pv0, pv1 = BOOK_ATLAS["pages_v"]

    def vx(x):
        return (h / 2 - x) / h

    def board_uv(region, face_sign):
        u0, u1 = BOOK_ATLAS[region]

        def fn(q, sign):
            if sign != face_sign:
                return np.broadcast_to(edge, (len(q), 2)).copy()
            f = (y_board - q[:, 1]) / (y_board + w / 2)           # 0 at the spine, 1 at the edge
            u = u0 + (u1 - u0) * f if region == "front" else u1 - (u1 - u0) * f
            return np.stack([u, vx(q[:, 0])], 1)
        return fn

    back = box([-h / 2, -w / 2, 0.0], [h / 2, y_board, tb], board_uv("back", -3))
    front = box([-h / 2, -w / 2, t - tb], [h / 2, y_board, t], board_uv("front", 3))
    z0, z1 = tb - 0.0003, t - tb + 0.0003
    px, py = h / 2 - ov, (-w / 2 + ov, w / 2 - 0.005)

    def pages_uv(q, sign):
        u = pu0 + (pu1 - pu0) * (q[:, 2] - z0) / (z1 - z0)
        if abs(sign) == 1:
            along = (q[:, 1] - py[0]) / (py[1] - py[0])
        elif sign == -2:
            along = (q[:, 0] + px) / (2 * px)
        else:
            return np.broadcast_to(edge, (len(q), 2)).copy()
        return np.stack([u, pv0 + (pv1 - pv0) * along], 1)

    pages = box([-px, py[0], z0], [px, py[1], z1], pages_uv)
    # spine: a D-shaped section swept along x, flat side hidden inside the boards and pages
    nb, nf = 25, 7
    ph = np.linspace(-np.pi / 2, np.pi / 2, nb)
    bulge = np.stack([0.012 * np.cos(ph), (t / 2 + 0.0002) * np.sin(ph)], 1)
    flat = np.stack([np.zeros(nf), np.linspace(t / 2 + 0.0002, -(t / 2 + 0.0002), nf + 2)[1:-1]], 1)
    sec = np.concatenate([bulge, flat]) - [0.002, 0.0]     # the path runs inside the D
    m_loop = len(sec)
    su0, su1 = BOOK_ATLAS["spine"]
    path = np.stack([np.linspace(-h / 2, h / 2, 3), np.full(3, w / 2 - 0.008), np.full(3, t / 2)], 1)
    spine = sweep(path, sec, up=(0, 0, 1),
                  uv=((1.0, 0.0), (su0, su0 + (su1 - su0) * m_loop / (nb - 1))))
    spine.uv = spine.uv[:, ::-1].copy()
    return place_on_table(concat([back, front, pages, spine]))


# --------------------------------------------------------------------------------------- cup
_CUP_PTS = np.array([(0.0, 0.3), (2.55, 0.3), (2.75, 0.0), (3.25, 0.0), (3.42, 0.4), (4.1, 8.8),
                     (4.1, 9.0), (3.78, 9.0), (3.15, 0.7), (0.0, 0.7)])
_CUP_FILLETS = [0, 0.15, 0.1, 0.12, 0.3, 0.12, 0.15, 0.15, 0.5, 0]


def _cup_profile() -> tuple[np.ndarray, np.ndarray]:
    prof = fillet_polyline(_CUP_PTS * CM, np.array(_CUP_FILLETS) * CM, arc_step_deg=10,
                           max_seg=0.6 * CM)
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(prof, axis=0), axis=1))]
    return prof, s / s[-1]


def cup_uv_bands() -> dict[str, float]:
    """v (profile arclength fraction) where the cup's surfaces begin: the texture follows them."""
    prof, v = _cup_profile()
    out = {}
    for name, k in [("foot_end", 4), ("rim_start", 5), ("rim_end", 7), ("inner_bottom", 8)]:
        out[name] = float(v[np.argmin(np.linalg.norm(prof - _CUP_PTS[k] * CM, axis=1))])
    return out


def _cup_wall(z: float) -> tuple[float, float]:
    """(inner, outer) wall radius at height z (m), on the straight parts of the profile."""
    (ro0, zo0), (ro1, zo1) = _CUP_PTS[4], _CUP_PTS[5]
    (ri1, zi1), (ri0, zi0) = _CUP_PTS[7], _CUP_PTS[8]
    zc = z / CM
    return (ri0 + (zc - zi0) * (ri1 - ri0) / (zi1 - zi0)) * CM, \
        (ro0 + (zc - zo0) * (ro1 - ro0) / (zo1 - zo0)) * CM


def cup() -> Mesh:
    """9 cm mug: revolved hollow profile (3 mm wall, foot ring, rounded rim) with a handle swept
    along a C-shaped Bezier whose ends are buried in the wall."""
    prof, v = _cup_profile()
    body = revolve(prof, 80, v=v, crease_deg=40)
    bands = cup_uv_bands()
    z_top, z_bot = 7.3 * CM, 2.9 * CM
    r_top, r_bot = (sum(_cup_wall(z_top)) / 2), (sum(_cup_wall(z_bot)) / 2)
    path = bezier([(r_top, 0, z_top), (6.9 * CM, 0, z_top + 0.25 * CM),
                   (6.7 * CM, 0, z_bot - 0.35 * CM), (r_bot, 0, z_bot)], 40)
    vh = bands["foot_end"] + 0.3 * (bands["rim_start"] - bands["foot_end"])
    handle = sweep(path, rounded_rect(0.34 * CM, 0.58 * CM, 24, 2.6), up=(0, 1, 0),
                   uv=((0.01, 0.01), (vh, vh)))
    return place_on_table(concat([body, handle]))


# -------------------------------------------------------------------------------------- fork
def _end_round(x: np.ndarray, x_end: float, length: float) -> np.ndarray:
    """1 away from the end, falling like a quarter circle to 0 at x_end over `length`."""
    d = np.clip(np.abs(x - x_end) / length, 0.0, 1.0)
    return np.sqrt(np.clip(1.0 - (1.0 - d) ** 2, 0.0, 1.0))


def _profile_z(x_cm: np.ndarray) -> np.ndarray:
    """Centre-line height of the fork (cm): a gentle arch, tines turning up at the tips."""
    return 1.0 * np.sin(np.pi * np.clip(x_cm, 0, 19) / 19.0) + 0.25 * np.clip((x_cm - 16) / 3, 0, None) ** 2


def fork() -> Mesh:
    """19 cm table fork: handle, narrow neck, widening head and four tines, arched in profile."""
    x = np.unique(np.r_[0.9 * (1 - np.cos(np.linspace(0, np.pi / 2, 14))),
                        np.linspace(0.9, 15.3, 90)])
    wk = np.array([(0, 1.9), (3, 1.8), (8, 1.35), (11, 1.05), (12.3, 0.62), (12.9, 0.55),
                   (13.8, 1.3), (14.6, 2.2), (15.3, 2.45)])
    tk = np.array([(0, 0.32), (10, 0.3), (12, 0.38), (12.9, 0.36), (14, 0.23), (15.3, 0.21)])
    half_w = PchipInterpolator(wk[:, 0], wk[:, 1])(x) / 2 * _end_round(x, 0.0, 0.9)
    half_t = PchipInterpolator(tk[:, 0], tk[:, 1])(x) / 2 * _end_round(x, 0.0, 0.16)
    sec = rounded_rect(1.0, 1.0, 32, 4.0)
    path = np.stack([x, np.zeros_like(x), _profile_z(x)], 1) * CM
    parts = [sweep(path, sec[None] * np.stack([half_w, half_t], 1)[:, None, :] * CM,
                   cap_start=False, cap_end=True)]
    tine_sec = rounded_rect(1.0, 1.0, 20, 3.0)
    for y in (-1.04, -0.35, 0.35, 1.04):
        xt = np.unique(np.r_[np.linspace(15.1, 18.6, 24), 19.0 - 0.4 * (1 - np.sin(np.linspace(0, np.pi / 2, 10)))])
        hw = np.interp(xt, [15.1, 17.5, 19.0], [0.16, 0.13, 0.12]) * _end_round(xt, 19.0, 0.4)
        ht = np.interp(xt, [15.1, 19.0], [0.098, 0.085]) * _end_round(xt, 19.0, 0.12)
        pt = np.stack([xt, np.full_like(xt, y), _profile_z(xt)], 1) * CM
        parts.append(sweep(pt, tine_sec[None] * np.stack([hw, ht], 1)[:, None, :] * CM,
                           cap_start=True, cap_end=False))
    return place_on_table(concat(parts))


# ------------------------------------------------------------------------------------- spoon
def spoon() -> Mesh:
    """17 cm spoon lying bowl up: an egg-shaped elliptical bowl (revolved thin shell) and a
    handle that rises from the rim and comes down to the table at its rounded end."""
    a_front, a_back, b, R, D, tz = 3.1, 2.7, 2.0, 2.9, 1.0, 0.2

    def f(q):
        return 0.55 * q ** 2 + 0.45 * q ** 4
    ro = np.linspace(0.0, R, 26)
    ri = np.linspace(R - 0.1, 0.0, 26)
    pts = np.concatenate([np.stack([ro, D * f(ro / R)], 1), [(R + 0.03, D + 0.06)],
                          np.stack([ri, tz + D * f(ri / R)], 1)])
    radii = np.zeros(len(pts))
    radii[25:28] = [0.06, 0.07, 0.06]
    prof = fillet_polyline(pts * CM, radii * CM, arc_step_deg=20)

    def xy(r, th):
        c = np.cos(th)
        ax = np.where(c >= 0, a_front, a_back) / R
        return r * ax * c, r * (b / R) * np.sin(th)
    bowl = revolve(prof, 64, xy=xy, crease_deg=50)
    s = np.linspace(0.0, 1.0, 70)
    path = bezier([(-2.5, 0, 1.05), (-6.5, 0, 1.45), (-10.0, 0, 0.2), (-13.9, 0, 0.12)], 70) * CM
    half_w = np.interp(s, [0, 0.2, 0.55, 0.85, 1], [0.29, 0.26, 0.55, 0.95, 0.95])
    half_t = np.interp(s, [0, 0.5, 1], [0.11, 0.13, 0.11])
    length = np.r_[0, np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))] / CM
    half_w = half_w * _end_round(length, length[-1], 0.95)
    half_t = half_t * _end_round(length, length[-1], 0.12)
    sec = rounded_rect(1.0, 1.0, 28, 3.0)
    handle = sweep(path, sec[None] * np.stack([half_w, half_t], 1)[:, None, :] * CM,
                   cap_start=True, cap_end=False)
    return place_on_table(concat([bowl, handle]))


# -------------------------------------------------------------------------------------- mouse
def _smooth_box(x: np.ndarray, lo: float, hi: float, edge: float) -> np.ndarray:
    return 1.0 / ((1 + np.exp(-(x - lo) / edge)) * (1 + np.exp((x - hi) / edge)))


def mouse() -> Mesh:
    """11 x 6 x 3.5 cm computer mouse: a rounded shell on a flat base, two buttons separated by a
    groove, a transverse seam behind them, and a ribbed scroll wheel sitting in a slot."""
    L, W, H = 11.0, 6.35, 3.5
    xb, xw = 0.12, 0.55                              # button seam and wheel centre (x / (L/2))
    xn = np.unique(np.r_[-np.cos(np.linspace(0, np.pi, 84)),
                         np.linspace(xb - 0.04, xb + 0.04, 13),
                         np.linspace(xw - 0.24, xw - 0.14, 9), np.linspace(xw + 0.14, xw + 0.24, 9)])
    c = (1 - np.abs(xn) ** 2.5) ** (1 / 2.5)
    half_w = W / 2 * c * (1 - 0.07 * xn) / 1.07
    h = H * (1 - 0.55 * ((xn + 0.25) / 1.25) ** 2) * c ** 0.4
    yu = np.unique(np.r_[np.cos(np.linspace(0, np.pi, 48)), np.linspace(-0.22, 0.22, 37)])[::-1]
    yb = np.linspace(-1.0, 1.0, 12)[1:-1]
    q = 2.3
    x_cm = xn * L / 2
    secs = []
    for i in range(len(xn)):
        y = yu * half_w[i]
        zb = h[i] * np.clip(1 - np.abs(yu) ** q, 0, None) ** (1 / q)
        top = np.clip((zb / max(h[i], 1e-9) - 0.35) / 0.3, 0, 1)
        g1 = 0.08 * np.exp(-(y / 0.05) ** 4) * _smooth_box(np.array(x_cm[i]), xb * L / 2, 9.0, 0.05)
        g2 = 0.07 * np.exp(-((x_cm[i] - xb * L / 2) / 0.05) ** 4) * np.ones_like(y)
        g3 = 0.35 * _smooth_box(y, -0.42, 0.42, 0.02) * _smooth_box(
            np.array(x_cm[i]), xw * L / 2 - 1.05, xw * L / 2 + 1.05, 0.03)
        z = zb - top * np.maximum(np.maximum(g1, g2), g3)
        upper = np.stack([y, z], 1)
        lower = np.stack([yb * half_w[i], np.zeros_like(yb)], 1)
        secs.append(np.concatenate([upper, lower]))
    secs = np.array(secs) * CM
    path = np.stack([x_cm, np.zeros_like(x_cm), np.zeros_like(x_cm)], 1) * CM
    shell = sweep(path, secs, cap_start=False, cap_end=False, crease_deg=55)
    # scroll wheel: revolved disc with a ribbed tread, axis along y
    wp = fillet_polyline(np.array([(0, -0.3), (0.85, -0.3), (0.85, 0.3), (0, 0.3)]) * CM,
                         np.array([0, 0.1, 0.1, 0]) * CM, arc_step_deg=15, max_seg=0.1 * CM)
    tread = np.abs(wp[:, 1]) < 0.22 * CM

    def radial(i, th):
        return 1.0 + 0.025 * tread[i] * np.cos(24 * th)
    wheel = revolve(wp, 96, radial=radial, crease_deg=35)
    i_w = np.argmin(np.abs(xn - xw))
    zc = h[i_w] - 0.85 + 0.34
    wheel = wheel.transformed(rot_x(90.0), (xw * L / 2 * CM, 0.0, zc * CM))
    return place_on_table(concat([shell, wheel]))


# ---------------------------------------------------------------------------------- scissors
def _blade(angle_deg: float, side: float, z_mid: float) -> Mesh:
    """One blade from behind the pivot to its tip along direction angle_deg; its material lies on
    the `side` (+1 = left) of the cutting edge, which passes through the pivot."""
    d = np.unique(np.r_[np.linspace(-2.8, 8.6, 40), 9.6 - np.geomspace(1.0, 0.02, 12), 9.6])
    w = PchipInterpolator([-2.8, -0.8, 0.0, 1.5, 5.0, 8.0, 9.2, 9.6],
                          [0.75, 0.9, 1.25, 1.3, 1.0, 0.55, 0.2, 0.0])(d)
    e = -0.55 * (1 - np.clip((d - 0.3) / 1.5, 0, 1))             # pivot region straddles the edge
    f = np.sqrt(np.clip((9.6 - d) / 0.5, 0, 1))
    th_edge, th_back = 0.035 * f, 0.11 * f
    sec = np.stack([np.stack([e, -th_edge], 1), np.stack([e + w, -th_back], 1),
                    np.stack([e + w, th_back], 1), np.stack([e, th_edge], 1)], 1)
    sec[..., 0] *= side
    ang = np.radians(angle_deg)
    path = np.stack([d * np.cos(ang), d * np.sin(ang), np.full_like(d, z_mid)], 1) * CM
    return sweep(path, sec * CM, cap_start=True, cap_end=False, crease_deg=30,
                 uv=((SCISSORS_METAL_UV[0],) * 2, (SCISSORS_METAL_UV[1],) * 2))


def _handle(angle_deg: float, centre: tuple[float, float], axes: tuple[float, float]) -> list[Mesh]:
    """A plastic arm from behind the pivot into a finger ring (an elliptical closed sweep)."""
    uv = ((SCISSORS_PLASTIC_UV[0],) * 2, (SCISSORS_PLASTIC_UV[1],) * 2)
    cx, cy = centre
    th = np.linspace(0.0, 2 * np.pi, 73)
    loop = np.stack([cx + axes[0] * np.cos(th), cy + axes[1] * np.sin(th), np.full_like(th, 0.3)], 1)
    ring = sweep(loop * CM, rounded_rect(0.3, 0.3, 24, 3.0) * CM, closed=True, uv=uv)
    phi = np.arctan2(-cy * axes[0], -cx * axes[1])            # ring point facing the pivot
    end = np.array([cx + axes[0] * np.cos(phi), cy + axes[1] * np.sin(phi), 0.3])
    ang = np.radians(angle_deg + 180.0)
    start = np.array([2.3 * np.cos(ang), 2.3 * np.sin(ang), 0.3])
    ctrl = [start, start + 1.0 * np.array([np.cos(ang), np.sin(ang), 0]),
            end + 0.8 * (np.array([cx, cy, 0.3]) - end) * -1.0, end]
    path = bezier(ctrl, 30)
    s = np.linspace(0, 1, 30)
    hw = np.interp(s, [0, 1], [0.42, 0.34])
    sec = rounded_rect(1.0, 1.0, 24, 3.0)[None] * np.stack([hw, np.full_like(hw, 0.28)], 1)[:, None]
    arm = sweep(path * CM, sec * CM, uv=uv)
    return [arm, ring]


def scissors() -> Mesh:
    """18 cm scissors lying flat, slightly open: two bevelled blades stacked at a pivot screw,
    plastic arms and two finger rings (the finger ring larger than the thumb ring)."""
    half = 3.5
    parts = [_blade(half, +1.0, 0.13), _blade(-half, -1.0, 0.37)]
    parts += _handle(half, (-6.0, -1.9), (1.55, 1.05))
    parts += _handle(-half, (-6.4, 1.95), (1.95, 1.15))
    screw = fillet_polyline(np.array([(0, 0.01), (0.3, 0.01), (0.3, 0.5), (0.0, 0.58)]) * CM,
                            np.array([0, 0.05, 0.12, 0]) * CM, arc_step_deg=15)
    parts.append(revolve(screw, 32, v=np.full(len(screw), SCISSORS_METAL_UV[1]),
                         u_range=(SCISSORS_METAL_UV[0],) * 2))
    return place_on_table(concat(parts))


CLASS_BUILDERS = {"apple": apple, "banana": banana, "book": book, "cup": cup, "fork": fork,
                  "mouse": mouse, "scissors": scissors, "spoon": spoon}
