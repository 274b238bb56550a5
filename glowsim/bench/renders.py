"""The views a run works on: the protocol's views of its scene, rendered once through the render
cache into ``$GLOWSIM_CACHE/bench/renders/<key>`` (or a render folder the user gives).

The folder's key is ``glowsim.scene.cache.render_key`` over what fixes its pixels: the scene's
content hash, the protocol's ``[views]`` and ``[render]`` tables and its render seed. Its
``manifest.json``, written last, records the sha256 of every file in it; every run verifies them
before use, and a folder with a damaged (or unrecorded) file is rebuilt from the render cache,
which verifies its own entries and re-renders a damaged one (docs/reliability.md).
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from glowsim.bench.config import protocol_where
from glowsim.bench.protocol import Protocol
from glowsim.errors import UserError, warn
from glowsim.io import damage_note, damaged_files, file_hashes, write_json_atomic, writing
from glowsim.paths import cache_dir
from glowsim.scene.cache import render_key

#: The file of a render folder that records the sha256 of each of its other files.
MANIFEST = "manifest.json"
MANIFEST_FORMAT = "glowsim-render-manifest/1"


def check_protocol_views(protocol: Protocol) -> None:
    """The protocol's view band is one the view sampler draws from; a one-line error otherwise."""
    from glowsim.scene.views import validate_band

    az = tuple(protocol.views.azimuth_deg)
    if az[1] - az[0] != 360.0:
        raise UserError(f"{protocol_where(protocol)}: [views] azimuth_deg {list(az)}: only the "
                        "full circle is supported by the view sampler",
                        "write azimuth_deg = [0.0, 360.0]")
    try:
        validate_band(tuple(protocol.views.radius_m), tuple(protocol.views.elevation_deg))
    except UserError as exc:
        raise UserError(f"{protocol_where(protocol)}: [views] {exc.message}",
                        "write e.g. radius_m = [0.35, 0.6] and elevation_deg = [40.0, 85.0]"
                        ) from None


def protocol_poses(protocol: Protocol) -> list:
    """The protocol's view poses (glowsim.scene.views.sample_views with its [views] table)."""
    from glowsim.scene.views import sample_views

    v = protocol.views
    return sample_views(v.count, v.seed, radius=tuple(v.radius_m),
                        elevation_deg=tuple(v.elevation_deg), target_jitter=v.target_jitter_m)


def renders_key(protocol: Protocol, scene_hash: str) -> str:
    """The key of the protocol's render folder of the scene with content hash ``scene_hash``."""
    d = protocol.to_dict()
    return render_key({"scene_hash": scene_hash, "views": d["views"], "render": d["render"],
                       "render_seed": protocol.seed("render")})


def ensure_renders(protocol: Protocol, scene: Path, scene_hash: str, progress: bool,
                   render_map=None) -> Path:
    """The protocol's views of ``scene``, rendered through the render cache (only missing views
    are rendered) into ``$GLOWSIM_CACHE/bench/renders/<key>``; with ``render_map`` (see
    ``glowsim.scene.render.render_scene``) the missing views are rendered wherever it sends them
    (``--executor ray``: the cluster)."""
    out = cache_dir() / "bench" / "renders" / renders_key(protocol, scene_hash)[:20]
    problem = renders_problem(out)
    if problem is None:
        return out
    if out.exists():
        warn(f"bench render folder {out}: {problem}; rebuilding it from the render cache")
        with writing(out / MANIFEST):               # a half-rebuilt folder is never trusted
            (out / MANIFEST).unlink(missing_ok=True)
    from glowsim.scene.load import load_scene
    from glowsim.scene.render import render_scene
    load_scene(scene)    # the checks of `glowsim scene check`: one-line errors before rendering
    r = protocol.render
    poses = protocol_poses(protocol)
    render_scene(scene, out, views=poses, seed=protocol.seed("render"), spp=r.spp,
                 resolution=tuple(r.resolution), max_depth=r.max_depth, progress=progress,
                 render_map=render_map, denoise=r.denoise)
    write_manifest(out)
    return out


def _recorded_files(render_dir: Path) -> list[str]:
    """The files a manifest records: every file of the folder but the manifest itself and
    temporary files (their names start with a dot)."""
    root = Path(render_dir)
    return sorted(str(p.relative_to(root)) for p in root.rglob("*")
                  if p.is_file() and p.name != MANIFEST
                  and not any(part.startswith(".") for part in p.relative_to(root).parts))


def write_manifest(render_dir: Path) -> None:
    """Record the sha256 of every file of a render folder in its manifest (written last)."""
    write_json_atomic(Path(render_dir) / MANIFEST, {
        "format": MANIFEST_FORMAT,
        "sha256": file_hashes(render_dir, _recorded_files(render_dir))})


def renders_problem(render_dir: Path) -> str | None:
    """None when the render folder's files all have the sha256 its manifest recorded; otherwise
    what is wrong, as a phrase (no folder, no manifest, which files differ)."""
    root = Path(render_dir)
    if not root.is_dir():
        return "it does not exist"
    try:
        manifest = json.loads((root / MANIFEST).read_text())
        hashes = manifest["sha256"]
        if manifest.get("format") != MANIFEST_FORMAT or not isinstance(hashes, dict):
            raise ValueError(manifest.get("format"))
    except FileNotFoundError:
        return "it has no manifest of its files' hashes (an older or interrupted build)"
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return f"its {MANIFEST} is damaged"
    required = {"annotations.json", "render.json"}
    bad = damaged_files(root, hashes) + sorted(required - set(hashes))
    return damage_note(bad) if bad else None


def check_renders(render_dir: Path) -> None:
    """A render folder given to a run: verified against its manifest when it has one (a folder
    from ``glowsim render`` has none); a one-line error naming the damaged files otherwise."""
    if not (Path(render_dir) / MANIFEST).exists():
        return
    problem = renders_problem(render_dir)
    if problem is not None:
        raise UserError(f"render folder {render_dir}: {problem}",
                        "render it again, or run without giving it to use the bench's own")


def render_info(render_dir: Path) -> dict[str, Any]:
    """A render folder's ``render.json``, once the folder is verified (:func:`check_renders`); a
    one-line error when it has none."""
    check_renders(render_dir)
    try:
        return json.loads((Path(render_dir) / "render.json").read_text())
    except (OSError, ValueError):
        raise UserError(f"{render_dir} has no readable render.json",
                        "is it a folder written by `glowsim render`?") from None


def view_indices(render_dir: Path) -> list[int]:
    """The view indices of a render folder, ascending."""
    from glowsim.scene.dataset import read_annotations

    return sorted(int(img["id"]) for img in read_annotations(render_dir)["images"])
