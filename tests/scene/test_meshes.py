"""Procedural assets: determinism, committed files up to date, poses, sizes, topology, UVs."""
from __future__ import annotations

import hashlib
import json

import numpy as np
import pytest
from PIL import Image
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from glowsim.paths import ASSETS_DIR
from glowsim.scene.assets import COMMAND, MESHES, build_assets
from glowsim.scene.classes import DEFAULT_CLASSES
from glowsim.scene.meshes_core import read_ply

# plausible real-world bounding-box extents in metres: (x, y, z) ranges, long axis along x
SIZES = {
    "apple": ((0.07, 0.095), (0.07, 0.095), (0.065, 0.095)),
    "banana": ((0.16, 0.23), (0.03, 0.07), (0.025, 0.045)),
    "book": ((0.23, 0.25), (0.16, 0.18), (0.025, 0.035)),
    "cup": ((0.09, 0.13), (0.07, 0.095), (0.085, 0.10)),
    "fork": ((0.17, 0.21), (0.02, 0.03), (0.005, 0.02)),
    "mouse": ((0.10, 0.12), (0.055, 0.07), (0.03, 0.04)),
    "scissors": ((0.16, 0.20), (0.05, 0.09), (0.004, 0.012)),
    "spoon": ((0.15, 0.19), (0.03, 0.05), (0.008, 0.02)),
    "plate": ((0.25, 0.27), (0.25, 0.27), (0.015, 0.03)),
    "wooden_block": ((0.079, 0.081), (0.049, 0.051), (0.039, 0.041)),
    "marker_card": ((0.147, 0.149), (0.104, 0.106), (0.0002, 0.002)),
    "lamp_tube": ((0.599, 0.601), (0.0299, 0.0301), (0.0299, 0.0301)),
}
TEXTURED = ("apple", "banana", "book", "cup")


@pytest.fixture(scope="module")
def builds(tmp_path_factory):
    a, b = tmp_path_factory.mktemp("assets_a"), tmp_path_factory.mktemp("assets_b")
    return a, build_assets(a), b, build_assets(b)


@pytest.fixture(scope="module")
def plys(builds):
    root = builds[0]
    return {s.name: read_ply((root / "meshes" / f"{s.name}.ply").read_bytes()) for s in MESHES}


def _listed(manifest: dict) -> list[str]:
    return sorted(manifest["files"])


def test_build_twice_gives_identical_bytes(builds):
    a, ma, b, mb = builds
    assert ma == mb
    for rel in _listed(ma) + ["manifest.json"]:
        assert (a / rel).read_bytes() == (b / rel).read_bytes(), rel


def test_committed_assets_match_a_fresh_build(builds):
    """Catches a change to the generators that forgot `glowsim assets build`. Meshes and the
    manifest's mesh entries must be byte-identical; textures must decode to identical pixels
    (PNG bytes also depend on the zlib build, which is not ours to pin)."""
    a, ma, _, _ = builds
    committed = json.loads((ASSETS_DIR / "manifest.json").read_text())
    assert _listed(committed) == _listed(ma), "committed manifest lists other files: rebuild"
    for rel in _listed(ma):
        assert (ASSETS_DIR / rel).is_file(), f"{rel} is not committed: run `{COMMAND}`"
        if rel.endswith(".ply"):
            assert (ASSETS_DIR / rel).read_bytes() == (a / rel).read_bytes(), \
                f"{rel} differs from a fresh build: run `{COMMAND}`"
            assert committed["files"][rel] == ma["files"][rel], rel
        else:
            old = np.asarray(Image.open(ASSETS_DIR / rel))
            new = np.asarray(Image.open(a / rel))
            assert old.shape == new.shape and np.array_equal(old, new), \
                f"{rel} differs from a fresh build: run `{COMMAND}`"
            for key in ("pixels_sha256", "size_px", "channels"):
                assert committed["files"][rel][key] == ma["files"][rel][key], (rel, key)


def test_manifest_hashes_sizes_and_commands():
    manifest = json.loads((ASSETS_DIR / "manifest.json").read_text())
    assert manifest["command"] == COMMAND
    for rel, info in manifest["files"].items():
        data = (ASSETS_DIR / rel).read_bytes()
        assert hashlib.sha256(data).hexdigest() == info["sha256"], rel
        assert len(data) == info["bytes"], rel
        assert info["command"] == COMMAND
        if rel.endswith(".ply"):
            v = read_ply(data)
            ext = [v[k].max() - v[k].min() for k in "xyz"]
            assert np.allclose(ext, info["extent_m"], atol=2e-6), rel
        if rel.endswith(".png"):
            px = np.ascontiguousarray(np.asarray(Image.open(ASSETS_DIR / rel)))
            assert hashlib.sha256(px.tobytes()).hexdigest() == info["pixels_sha256"], rel
        if "texture" in info:
            assert info["texture"] in manifest["files"], rel


def test_every_class_has_its_mesh():
    for name in DEFAULT_CLASSES:
        assert (ASSETS_DIR / "meshes" / f"{name}.ply").is_file(), name
    assert {s.name for s in MESHES} >= set(DEFAULT_CLASSES) | {"plate", "wooden_block",
                                                              "marker_card", "lamp_tube"}


@pytest.mark.parametrize("name", sorted(SIZES))
def test_pose_and_size(plys, name):
    v = plys[name]
    lo = np.array([v[k].min() for k in "xyz"])
    hi = np.array([v[k].max() for k in "xyz"])
    assert lo[2] == 0.0, "base must be exactly on z = 0"
    assert np.all(np.abs((lo[:2] + hi[:2]) / 2) < 1e-6), "footprint must be centred"
    ext = hi - lo
    for axis, (mn, mx) in enumerate(SIZES[name]):
        assert mn <= ext[axis] <= mx, f"{name} extent {ext} outside {SIZES[name]}"
    assert ext[0] >= ext[1], "long axis along x"


def _weld(v: dict) -> tuple[np.ndarray, np.ndarray]:
    pos = np.stack([v["x"], v["y"], v["z"]], 1)
    upos, gid = np.unique(pos, axis=0, return_inverse=True)
    return upos, gid.reshape(-1)[v["faces"]]


@pytest.mark.parametrize("name", sorted(SIZES))
def test_mesh_is_closed_outward_and_sane(plys, name):
    v = plys[name]
    assert all(np.all(np.isfinite(v[k])) for k in v if k != "faces")
    pos, f = _weld(v)
    assert len(f) >= 12
    tri = pos[f]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    assert np.all(np.linalg.norm(cross, axis=1) > 0), "zero-area triangles"
    edges = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    _, cnt = np.unique(np.sort(edges, axis=1), axis=0, return_counts=True)
    assert np.all(cnt == 2), "not watertight"
    _, dcnt = np.unique(edges, axis=0, return_counts=True)
    assert np.all(dcnt == 1), "inconsistent winding"
    # every part (connected component) encloses positive volume: outward orientation
    n = len(pos)
    adj = coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n))
    ncomp, label = connected_components(adj, directed=False)
    vol6 = np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2]))
    per_part = np.bincount(label[f[:, 0]], weights=vol6, minlength=ncomp)
    assert np.all(per_part > 0), f"{name}: a part is inside out"
    # vertex normals agree with the faces they belong to
    nrm = np.stack([v["nx"], v["ny"], v["nz"]], 1)
    assert np.allclose(np.linalg.norm(nrm, axis=1), 1.0, atol=1e-4)
    agree = np.einsum("ij,ij->i", cross, nrm[v["faces"]].sum(1))
    assert np.all(agree > 0), f"{name}: normals point inward"


@pytest.mark.parametrize("name", TEXTURED + ("scissors", "marker_card", "wooden_block"))
def test_textured_meshes_carry_uvs(plys, builds, name):
    v = plys[name]
    assert "u" in v and "v" in v, f"{name} has no UVs"
    assert np.all((v["u"] >= 0) & (v["u"] <= 1) & (v["v"] >= 0) & (v["v"] <= 1)) or \
        name == "wooden_block"
    info = builds[1]["files"][f"meshes/{name}.ply"]
    assert (builds[0] / info["texture"]).is_file()


def test_mitsuba_reads_the_uvs(builds):
    mi = pytest.importorskip("mitsuba")
    if mi.variant() is None:
        mi.set_variant("scalar_rgb" if "scalar_rgb" in mi.variants() else mi.variants()[0])
    for name in TEXTURED:
        mesh = mi.load_dict({"type": "ply", "filename": str(builds[0] / "meshes" / f"{name}.ply")})
        assert mesh.has_vertex_texcoords(), name
        assert mesh.has_vertex_normals(), name
