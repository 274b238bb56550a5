"""Mesh building blocks for the procedural assets: parametric grids, sweeps, surfaces of
revolution, boxes, crease-aware normals and a binary PLY writer/reader. Pure numpy.

Every part is built as a closed surface (a grid whose seams are copied exactly and whose
degenerate rows collapse to poles), welded, oriented outward by its signed volume and given
smooth normals within `crease_deg`. An asset is a union of such parts: each part is watertight on
its own; parts may interpenetrate (never share faces).

Positions are rounded to 0.1 um and normals/UVs to 1e-6 before they are written, so that 1-ulp
differences in libm between machines do not change the files.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

_POS_DECIMALS = 7      # 0.1 um
_ATTR_DECIMALS = 6


@dataclass
class Mesh:
    """A triangle mesh with optional per-vertex normals and UVs (UV seams are split vertices)."""

    vertices: np.ndarray            # (N, 3) float64, metres
    faces: np.ndarray               # (M, 3) int64, counter-clockwise seen from outside
    normals: np.ndarray | None = None   # (N, 3)
    uv: np.ndarray | None = None        # (N, 2)

    def transformed(self, rotation: np.ndarray | None = None,
                    translation: Sequence[float] = (0.0, 0.0, 0.0)) -> "Mesh":
        """Rigid transform (rotation matrix then translation); normals are rotated too."""
        r = np.eye(3) if rotation is None else np.asarray(rotation, float)
        v = self.vertices @ r.T + np.asarray(translation, float)
        n = None if self.normals is None else self.normals @ r.T
        return Mesh(v, self.faces.copy(), n, None if self.uv is None else self.uv.copy())

    @property
    def bounds(self) -> np.ndarray:
        return np.stack([self.vertices.min(0), self.vertices.max(0)])


def rot_x(deg: float) -> np.ndarray:
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(deg: float) -> np.ndarray:
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rot_z(deg: float) -> np.ndarray:
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def concat(meshes: Sequence[Mesh]) -> Mesh:
    """Union of parts (no welding between parts). All or none must carry UVs."""
    has_uv = [m.uv is not None for m in meshes]
    if any(has_uv) and not all(has_uv):
        raise ValueError("concat: either every part has UVs or none")
    offs = np.cumsum([0] + [len(m.vertices) for m in meshes[:-1]])
    v = np.concatenate([m.vertices for m in meshes])
    f = np.concatenate([m.faces + o for m, o in zip(meshes, offs)])
    n = np.concatenate([m.normals for m in meshes])
    uv = np.concatenate([m.uv for m in meshes]) if all(has_uv) else None
    return Mesh(v, f, n, uv)


def place_on_table(mesh: Mesh) -> Mesh:
    """Translate so that the xy bounding-box centre is the origin and min z is exactly 0."""
    lo, hi = mesh.bounds
    t = np.array([-(lo[0] + hi[0]) / 2, -(lo[1] + hi[1]) / 2, -lo[2]])
    out = mesh.transformed(None, t)
    out.vertices = np.round(out.vertices, _POS_DECIMALS) + 0.0
    out.vertices[:, 2] = np.maximum(out.vertices[:, 2], 0.0)
    return out


# ------------------------------------------------------------------------------- part assembly
def make_part(vertices: np.ndarray, faces: np.ndarray, uv: np.ndarray | None = None,
              crease_deg: float = 45.0) -> Mesh:
    """Weld a closed triangle soup by exact position, drop collapsed triangles, orient it
    outward, and compute normals that are smooth across edges sharper than `crease_deg`."""
    v = np.round(np.asarray(vertices, float), _POS_DECIMALS) + 0.0
    gv, gid = np.unique(v, axis=0, return_inverse=True)
    gid = gid.reshape(-1)
    faces = np.asarray(faces, np.int64)
    fg = gid[faces]
    keep = (fg[:, 0] != fg[:, 1]) & (fg[:, 1] != fg[:, 2]) & (fg[:, 0] != fg[:, 2])
    faces, fg = faces[keep], fg[keep]
    _check_closed(fg)
    a, b, c = gv[fg[:, 0]], gv[fg[:, 1]], gv[fg[:, 2]]
    if np.any(np.linalg.norm(np.cross(b - a, c - a), axis=1) < 1e-14):
        raise ValueError("part has zero-area triangles")
    if np.einsum("ij,ij->", a, np.cross(b, c)) < 0:     # signed volume * 6
        faces, fg = faces[:, ::-1].copy(), fg[:, ::-1].copy()
    normals = _corner_normals(gv, fg, crease_deg)               # (F*3, 3)
    n_q = np.round(normals, _ATTR_DECIMALS) + 0.0
    keys = [fg.reshape(-1, 1).astype(np.float64), n_q]
    uv_q = None
    if uv is not None:
        uv_q = np.round(np.asarray(uv, float)[faces.reshape(-1)], _ATTR_DECIMALS) + 0.0
        keys.append(uv_q)
    key = np.concatenate(keys, axis=1)
    _, first, inv = np.unique(key, axis=0, return_index=True, return_inverse=True)
    out_v = gv[fg.reshape(-1)[first]]
    out_n = n_q[first]
    out_n /= np.linalg.norm(out_n, axis=1, keepdims=True)
    out_uv = None if uv_q is None else uv_q[first]
    return Mesh(out_v, inv.reshape(-1, 3).astype(np.int64), out_n, out_uv)


def _check_closed(fg: np.ndarray) -> None:
    e = np.concatenate([fg[:, [0, 1]], fg[:, [1, 2]], fg[:, [2, 0]]])
    und = np.sort(e, axis=1)
    _, cnt = np.unique(und, axis=0, return_counts=True)
    if not np.all(cnt == 2):
        raise ValueError(f"part is not closed: {np.sum(cnt != 2)} edges not shared by two faces")
    _, dcnt = np.unique(e, axis=0, return_counts=True)
    if not np.all(dcnt == 1):
        raise ValueError("part has inconsistent winding")


def _corner_normals(gv: np.ndarray, fg: np.ndarray, crease_deg: float) -> np.ndarray:
    """Angle-weighted normal per face corner, averaging only faces within crease_deg."""
    p = gv[fg]                                                   # (F, 3, 3)
    fn = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    fn /= np.linalg.norm(fn, axis=1, keepdims=True)
    e1 = p[:, [1, 2, 0]] - p
    e2 = p[:, [2, 0, 1]] - p
    cosang = np.einsum("fkj,fkj->fk", e1, e2) / (
        np.linalg.norm(e1, axis=2) * np.linalg.norm(e2, axis=2))
    ang = np.arccos(np.clip(cosang, -1.0, 1.0)).reshape(-1)      # per corner
    cv = fg.reshape(-1)
    cf = np.repeat(np.arange(len(fg)), 3)
    order = np.argsort(cv, kind="stable")
    sv = cv[order]
    starts = np.flatnonzero(np.r_[True, sv[1:] != sv[:-1]])
    counts = np.diff(np.r_[starts, len(sv)])
    grp = np.repeat(np.arange(len(starts)), counts)
    gs, gc = starts[grp], counts[grp]
    pi = np.repeat(np.arange(len(sv)), gc)
    offs = np.arange(len(pi)) - np.repeat(np.cumsum(gc) - gc, gc)
    pj = gs[pi] + offs
    ci, cj = order[pi], order[pj]
    fi, fj = cf[ci], cf[cj]
    ok = np.einsum("ij,ij->i", fn[fi], fn[fj]) >= np.cos(np.radians(crease_deg)) - 1e-9
    w = ang[cj] * ok
    acc = np.stack([np.bincount(pi, weights=w * fn[fj, k], minlength=len(sv)) for k in range(3)], 1)
    acc /= np.linalg.norm(acc, axis=1, keepdims=True)
    out = np.empty_like(acc)
    out[order] = acc
    return out


def grid_mesh(points: np.ndarray, uv: np.ndarray | None = None, wrap_u: bool = False,
              wrap_v: bool = True, crease_deg: float = 45.0) -> Mesh:
    """A closed surface from a (nu, nv, 3) grid. With wrap_v the last column is the seam copy of
    the first (it is overwritten by it); with wrap_u the last row copies the first. Rows that
    have collapsed to a point are made exactly equal (poles)."""
    p = np.array(points, float)
    if wrap_v:
        p[:, -1] = p[:, 0]
    if wrap_u:
        p[-1] = p[0]
    spread = np.linalg.norm(p - p.mean(axis=1, keepdims=True), axis=2).max(axis=1)
    for i in np.flatnonzero(spread < 1e-9):
        p[i] = p[i, 0]
    nu, nv = p.shape[:2]
    idx = np.arange(nu * nv).reshape(nu, nv)
    a, b = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel()
    c, d = idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    faces = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    uvf = None if uv is None else np.asarray(uv, float).reshape(-1, 2)
    return make_part(p.reshape(-1, 3), faces, uvf, crease_deg)


def _frames(path: np.ndarray, up: Sequence[float], closed: bool) -> tuple[np.ndarray, np.ndarray]:
    if closed:
        t = np.roll(path, -1, 0) - np.roll(path, 1, 0)
    else:
        t = np.gradient(path, axis=0)
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    upv = np.asarray(up, float)
    by = upv - (t @ upv)[:, None] * t
    by /= np.linalg.norm(by, axis=1, keepdims=True)
    bx = np.cross(by, t)
    return bx, by


def sweep(path: np.ndarray, section: np.ndarray, up: Sequence[float] = (0, 0, 1),
          cap_start: bool = True, cap_end: bool = True, closed: bool = False,
          uv: tuple[tuple[float, float], tuple[float, float]] | None = None,
          crease_deg: float = 45.0) -> Mesh:
    """Sweep a cross-section along a path. `section` is (m, 2) or (n, m, 2) in the local frame
    (a across the path, b towards `up`); the loop is closed automatically. Caps add a flat end
    (a pole at the path end); an end whose section has shrunk to a point needs none. With
    `closed` the path is a loop (torus topology). `uv` maps the path to u0..u1 (by arclength)
    and the section loop to v0..v1."""
    path = np.asarray(path, float)
    n = len(path)
    sec = np.asarray(section, float)
    if sec.ndim == 2:
        sec = np.broadcast_to(sec, (n,) + sec.shape)
    sec = np.concatenate([sec, sec[:, :1]], axis=1)              # seam column
    bx, by = _frames(path[:-1] if closed else path, up, closed)
    if closed:
        bx, by = np.concatenate([bx, bx[:1]]), np.concatenate([by, by[:1]])
    pts = path[:, None, :] + sec[..., :1] * bx[:, None, :] + sec[..., 1:] * by[:, None, :]
    m = pts.shape[1]
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))]
    s = s / s[-1]
    rows_s = [s]
    if not closed:
        if cap_start:
            pts = np.concatenate([np.repeat(path[:1, None, :], m, 1), pts])
            rows_s.insert(0, s[:1])
        if cap_end:
            pts = np.concatenate([pts, np.repeat(path[-1:, None, :], m, 1)])
            rows_s.append(s[-1:])
    uvg = None
    if uv is not None:
        (u0, u1), (v0, v1) = uv
        su = np.concatenate(rows_s)
        uu = u0 + (u1 - u0) * su
        vv = v0 + (v1 - v0) * np.linspace(0.0, 1.0, m)
        uvg = np.stack(np.broadcast_arrays(uu[:, None], vv[None, :]), axis=-1)
    return grid_mesh(pts, uvg, wrap_u=closed, wrap_v=True, crease_deg=crease_deg)


def revolve(profile: np.ndarray, n_theta: int, v: np.ndarray | None = None,
            u_range: tuple[float, float] = (0.0, 1.0),
            radial: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
            xy: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]] | None = None,
            crease_deg: float = 45.0) -> Mesh:
    """Revolve an (r, z) profile about z. The profile must start and end on the axis (r = 0).
    `radial(i, theta)` scales r (lobes); `xy(r, theta)` replaces (r cos, r sin) (ellipses).
    With `v` (per profile point) the mesh gets UVs: u = theta / 2pi mapped to u_range."""
    prof = np.asarray(profile, float)
    if abs(prof[0, 0]) > 1e-12 or abs(prof[-1, 0]) > 1e-12:
        raise ValueError("revolve: the profile must start and end on the axis")
    th = np.linspace(0.0, 2 * np.pi, n_theta + 1)
    r = np.broadcast_to(prof[:, :1], (len(prof), n_theta + 1)).copy()
    if radial is not None:
        r = r * radial(np.arange(len(prof))[:, None], th[None, :])
    if xy is None:
        x, y = r * np.cos(th), r * np.sin(th)
    else:
        x, y = xy(r, np.broadcast_to(th, r.shape))
    z = np.broadcast_to(prof[:, 1:], r.shape)
    pts = np.stack([x, y, z], axis=-1)
    uvg = None
    if v is not None:
        uu = u_range[0] + (u_range[1] - u_range[0]) * th / (2 * np.pi)
        uvg = np.stack(np.broadcast_arrays(uu[None, :], np.asarray(v, float)[:, None]), axis=-1)
    return grid_mesh(pts, uvg, wrap_v=True, crease_deg=crease_deg)


def box(lo: Sequence[float], hi: Sequence[float],
        uv_fn: Callable[[np.ndarray, int], np.ndarray] | None = None) -> Mesh:
    """An axis-aligned box with sharp edges. `uv_fn(points, axis_sign)` gives UVs for the
    points of one face; axis_sign is +-1..3 for the face normal (+x = 1, -z = -3)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    verts, faces, uvs = [], [], []
    for axis in range(3):
        for sign in (-1, 1):
            o = [(axis + 1) % 3, (axis + 2) % 3]
            quad = np.zeros((4, 3))
            quad[:, axis] = hi[axis] if sign > 0 else lo[axis]
            for k, (s0, s1) in enumerate([(0, 0), (1, 0), (1, 1), (0, 1)]):
                quad[k, o[0]] = hi[o[0]] if s0 else lo[o[0]]
                quad[k, o[1]] = hi[o[1]] if s1 else lo[o[1]]
            if sign < 0:
                quad = quad[::-1].copy()
            base = len(verts) * 4
            verts.append(quad)
            faces += [[base, base + 1, base + 2], [base, base + 2, base + 3]]
            if uv_fn is not None:
                uvs.append(uv_fn(quad, sign * (axis + 1)))
    uv = np.concatenate(uvs) if uv_fn is not None else None
    return make_part(np.concatenate(verts), np.array(faces), uv, crease_deg=30.0)


# ------------------------------------------------------------------------------- 2-D helpers
def fillet_polyline(points: Sequence[Sequence[float]], radii: Sequence[float],
                    arc_step_deg: float = 12.0, max_seg: float | None = None) -> np.ndarray:
    """Round the interior corners of an open polyline with circular arcs of the given radii
    (one per point; ends ignored; 0 keeps the corner sharp). Long segments are subdivided to
    `max_seg`."""
    p = np.asarray(points, float)
    out = [p[0]]
    for i in range(1, len(p) - 1):
        r = radii[i]
        d0 = p[i] - p[i - 1]
        d1 = p[i + 1] - p[i]
        l0, l1 = np.linalg.norm(d0), np.linalg.norm(d1)
        d0, d1 = d0 / l0, d1 / l1
        turn = np.arctan2(d0[0] * d1[1] - d0[1] * d1[0], d0 @ d1)
        if r <= 0 or abs(turn) < 1e-9:
            out.append(p[i])
            continue
        t = min(r * np.tan(abs(turn) / 2), 0.49 * l0, 0.49 * l1)
        r_eff = t / np.tan(abs(turn) / 2)
        a, b = p[i] - d0 * t, p[i] + d1 * t
        nrm = np.array([-d0[1], d0[0]]) * np.sign(turn)
        ctr = a + nrm * r_eff
        k = max(2, int(np.ceil(np.degrees(abs(turn)) / arc_step_deg)))
        a0 = np.arctan2(*(a - ctr)[::-1])
        for j in range(k + 1):
            ang = a0 + turn * j / k
            out.append(ctr + r_eff * np.array([np.cos(ang), np.sin(ang)]))
        out[-1] = b
    out.append(p[-1])
    out = np.array(out)
    if max_seg:
        dense = [out[0]]
        for q0, q1 in zip(out[:-1], out[1:]):
            k = max(1, int(np.ceil(np.linalg.norm(q1 - q0) / max_seg)))
            for j in range(1, k + 1):
                dense.append(q0 + (q1 - q0) * j / k)
        out = np.array(dense)
    keep = np.r_[True, np.linalg.norm(np.diff(out, axis=0), axis=1) > 1e-9]
    return out[keep]


def rounded_rect(half_w: float, half_h: float, n: int = 32, power: float = 4.0) -> np.ndarray:
    """A superellipse loop (m, 2): power 2 is an ellipse, larger is boxier."""
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    c, s = np.cos(t), np.sin(t)
    e = 2.0 / power
    return np.stack([half_w * np.sign(c) * np.abs(c) ** e, half_h * np.sign(s) * np.abs(s) ** e], 1)


def bezier(ctrl: Sequence[Sequence[float]], n: int) -> np.ndarray:
    """n points of a Bezier curve of any degree (de Casteljau)."""
    c = np.asarray(ctrl, float)
    t = np.linspace(0.0, 1.0, n)[:, None]
    pts = [np.broadcast_to(ci, (n, c.shape[1])) for ci in c]
    while len(pts) > 1:
        pts = [(1 - t) * pts[i] + t * pts[i + 1] for i in range(len(pts) - 1)]
    return np.array(pts[0])


# -------------------------------------------------------------------------------------- PLY
def ply_bytes(mesh: Mesh) -> bytes:
    """Binary little-endian PLY: float x y z [nx ny nz] [u v], faces as uchar/int lists.
    Mitsuba 3 reads texture coordinates from vertex properties named u,v (or s,t)."""
    props = [("x", "<f4"), ("y", "<f4"), ("z", "<f4")]
    cols = [mesh.vertices]
    if mesh.normals is not None:
        props += [("nx", "<f4"), ("ny", "<f4"), ("nz", "<f4")]
        cols.append(mesh.normals)
    if mesh.uv is not None:
        props += [("u", "<f4"), ("v", "<f4")]
        cols.append(mesh.uv)
    data = np.concatenate(cols, axis=1).astype("<f4")
    header = ["ply", "format binary_little_endian 1.0", "comment generated by glowsim assets build",
              f"element vertex {len(data)}"]
    header += [f"property float {name}" for name, _ in props]
    header += [f"element face {len(mesh.faces)}", "property list uchar int vertex_indices",
               "end_header"]
    fdata = np.zeros(len(mesh.faces), dtype=[("n", "u1"), ("i", "<i4", (3,))])
    fdata["n"] = 3
    fdata["i"] = mesh.faces
    return ("\n".join(header) + "\n").encode("ascii") + data.tobytes() + fdata.tobytes()


def read_ply(data: bytes) -> dict[str, np.ndarray]:
    """Read the PLY files written by `ply_bytes` (binary little endian, float vertex
    properties, uchar/int triangle lists). Returns {"x": ..., ..., "faces": (M, 3)}."""
    end = data.index(b"end_header\n") + len(b"end_header\n")
    lines = data[:end].decode("ascii").splitlines()
    if lines[0] != "ply" or lines[1] != "format binary_little_endian 1.0":
        raise ValueError("not a binary little-endian PLY")
    nv = nf = 0
    names: list[str] = []
    for ln in lines:
        w = ln.split()
        if w[:2] == ["element", "vertex"]:
            nv = int(w[2])
        elif w[:2] == ["element", "face"]:
            nf = int(w[2])
        elif w[0] == "property" and w[1] == "float":
            names.append(w[2])
    vert = np.frombuffer(data, dtype=[(n, "<f4") for n in names], count=nv, offset=end)
    off = end + vert.nbytes
    fdata = np.frombuffer(data, dtype=[("n", "u1"), ("i", "<i4", (3,))], count=nf, offset=off)
    if np.any(fdata["n"] != 3) or off + fdata.nbytes != len(data):
        raise ValueError("unexpected face layout")
    out = {n: vert[n].astype(np.float64) for n in names}
    out["faces"] = fdata["i"].astype(np.int64)
    return out
