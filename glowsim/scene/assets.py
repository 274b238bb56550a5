"""`glowsim assets build`: write the procedural meshes, textures and assets/manifest.json.

Layout of an assets folder (scenes reference files relative to it, it is on Mitsuba's file
resolver):

    meshes/<name>.ply      binary PLY, metres, +z up, footprint centred on the origin, min z = 0
    textures/<name>.png    sRGB textures (u = 0 left column, v = 0 top row, as Mitsuba reads them)
    manifest.json          sha256, size and generating command of every file, mesh extents

The build is deterministic: building twice gives byte-identical files.
"""
from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
from tqdm import tqdm

from glowsim.imageio import pixels_sha256
from glowsim.io import ensure_writable_dir, write_bytes_atomic
from glowsim.paths import ASSETS_DIR
from glowsim.scene.meshes import CLASS_BUILDERS
from glowsim.scene.meshes_core import Mesh, ply_bytes
from glowsim.scene.meshes_scenery import SCENERY_BUILDERS
from glowsim.scene.textures import TEXTURE_BUILDERS, png_bytes

COMMAND = "glowsim assets build"


@dataclass(frozen=True)
class MeshSpec:
    name: str
    builder: Callable[[], Mesh]
    role: str                       # "object" (one of the classes) or "scenery"
    texture: str | None             # textures/<name>.png its UVs are laid out for
    material: str                   # what the scene should give it


MESHES: tuple[MeshSpec, ...] = (
    MeshSpec("apple", CLASS_BUILDERS["apple"], "object", "apple",
             "diffuse or roughplastic with textures/apple.png (stem included in the texture)"),
    MeshSpec("banana", CLASS_BUILDERS["banana"], "object", "banana",
             "diffuse or roughplastic with textures/banana.png"),
    MeshSpec("book", CLASS_BUILDERS["book"], "object", "book_cover",
             "roughplastic with textures/book_cover.png (jacket, spine and page-edge atlas)"),
    MeshSpec("cup", CLASS_BUILDERS["cup"], "object", "cup",
             "glossy ceramic: plastic (smooth) with textures/cup.png as diffuse_reflectance"),
    MeshSpec("fork", CLASS_BUILDERS["fork"], "object", None, "roughconductor (Al or Cr), alpha ~0.15"),
    MeshSpec("mouse", CLASS_BUILDERS["mouse"], "object", None, "roughplastic, dark grey"),
    MeshSpec("scissors", CLASS_BUILDERS["scissors"], "object", "scissors_material",
             "blendbsdf: weight = textures/scissors_material.png (nearest); 0 = blades and screw "
             "(roughconductor), 1 = arms and rings (roughplastic)"),
    MeshSpec("spoon", CLASS_BUILDERS["spoon"], "object", None, "roughconductor, alpha ~0.1"),
    MeshSpec("plate", SCENERY_BUILDERS["plate"], "scenery", None, "plastic (glazed white)"),
    MeshSpec("wooden_block", SCENERY_BUILDERS["wooden_block"], "scenery", "table_wood",
             "diffuse with textures/table_wood.png"),
    MeshSpec("marker_card", SCENERY_BUILDERS["marker_card"], "scenery", "marker_card",
             "diffuse with textures/marker_card.png"),
    MeshSpec("lamp_tube", SCENERY_BUILDERS["lamp_tube"], "scenery", None,
             "area emitter (radiance is a scene <default>) with a diffuse white bsdf"),
    MeshSpec("lamp_housing", SCENERY_BUILDERS["lamp_housing"], "scenery", None,
             "the benchmark lamp's housing: diffuse or plastic white"),
    MeshSpec("lamp_diffuser", SCENERY_BUILDERS["lamp_diffuser"], "scenery", None,
             "the benchmark lamp's opal diffuser, in the housing's frame: area emitter (radiance "
             "and colour are scene <default>s) with a diffuse white bsdf"),
)


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def mesh_stats(mesh: Mesh) -> dict:
    """Facts the manifest records, taken from the float32 values that the file holds."""
    v = mesh.vertices.astype("<f4").astype(np.float64)
    lo, hi = v.min(0), v.max(0)
    return {"extent_m": [round(float(x), 6) for x in hi - lo],
            "bounds_m": [[round(float(x), 6) for x in lo], [round(float(x), 6) for x in hi]],
            "vertices": int(len(v)), "triangles": int(len(mesh.faces)),
            "normals": mesh.normals is not None, "uv": mesh.uv is not None}


def _manifest_bytes(manifest: dict) -> bytes:
    return (json.dumps(manifest, indent=2, sort_keys=True) + "\n").encode("utf-8")


def _make_readable(path: Path) -> None:
    """Atomic writes leave mkstemp's 0600; shipped assets get the usual umask-based mode."""
    umask = 0o022
    try:                                  # read it without os.umask(), which changes it
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                umask = int(line.split()[1], 8)
    except OSError:
        pass
    os.chmod(path, 0o666 & ~umask)


def build_assets(out: Path | None = None) -> dict:
    """Generate every mesh and texture into `out` (default: the repository's assets/) and write
    manifest.json. Returns the manifest."""
    root = ensure_writable_dir(Path(out) if out is not None else ASSETS_DIR)
    jobs: list[tuple[str, Callable[[], tuple[bytes, dict]]]] = []
    for spec in MESHES:
        def make_mesh(spec: MeshSpec = spec) -> tuple[bytes, dict]:
            mesh = spec.builder()
            info = {"kind": "mesh", "role": spec.role, "material": spec.material, **mesh_stats(mesh)}
            if spec.texture:
                info["texture"] = f"textures/{spec.texture}.png"
            return ply_bytes(mesh), info
        jobs.append((f"meshes/{spec.name}.ply", make_mesh))
    for name, builder in TEXTURE_BUILDERS.items():
        def make_tex(builder: Callable[[], np.ndarray] = builder) -> tuple[bytes, dict]:
            img = builder()
            info = {"kind": "texture", "size_px": [int(img.shape[1]), int(img.shape[0])],
                    "channels": 1 if img.ndim == 2 else int(img.shape[2]),
                    "pixels_sha256": pixels_sha256(img)}
            return png_bytes(img), info
        jobs.append((f"textures/{name}.png", make_tex))

    files: dict[str, dict] = {}
    with tqdm(jobs, desc="glowsim assets", unit="file", disable=None, leave=False) as bar:
        for rel, job in bar:
            bar.set_postfix_str(rel)
            data, info = job()
            write_bytes_atomic(root / rel, data)
            _make_readable(root / rel)
            files[rel] = {"sha256": _sha256(data), "bytes": len(data), "command": COMMAND, **info}
    manifest = {
        "command": COMMAND,
        "units": "metres; +z up; each mesh rests on z = 0 with its footprint centred on the origin",
        "uv_convention": "u = 0 left image column, v = 0 top image row (Mitsuba 3 bitmap)",
        "files": files,
    }
    write_bytes_atomic(root / "manifest.json", _manifest_bytes(manifest))
    _make_readable(root / "manifest.json")
    return manifest
