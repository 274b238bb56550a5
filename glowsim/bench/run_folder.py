"""A run folder's identity and layout: what makes two runs' items interchangeable, and the
refusal of a folder made by another run.

``run.json`` holds the identity: the protocol in full, the scene's content hash, the code (a hash
of the sources that determine an item, the torch and numpy versions), the components (models'
sha256, sensor preset), the torch thread count and the device. An item file records the SHA-256 of
that identity (``run``), so an item is only ever reused by the run that made it.
"""
from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from glowsim.errors import UserError, warn
from glowsim.io import (damage_note, damaged_files, ensure_writable_dir, file_hashes,
                        read_sealed_json, seal, write_json_atomic)
from glowsim.paths import REPO_ROOT

RUN_FORMAT = "glowsim-bench-run/1"
ITEM_FORMAT = "glowsim-bench-item/1"

#: Sources whose change can change an item (the identity's ``source_sha256``). The report, the
#: scoring and the CLI only read items, so changing them never invalidates a run folder.
_ITEM_SOURCES = ("glowsim/scene", "glowsim/sensor", "glowsim/perception", "glowsim/strategies",
                 "glowsim/bench/config.py", "glowsim/bench/renders.py", "glowsim/bench/context.py",
                 "glowsim/bench/lockstep.py", "glowsim/bench/worker.py",
                 "glowsim/bench/executor.py", "glowsim/bench/runner.py",
                 "glowsim/bench/protocol.py", "glowsim/bench/toml_check.py", "glowsim/rng.py",
                 "glowsim/bench/camera_time.py", "glowsim/bench/views.py")


def source_sha256(paths: Sequence[str] = _ITEM_SOURCES) -> str:
    """SHA-256 over the package sources that determine an item (path and bytes of each file)."""
    h = hashlib.sha256()
    for rel in paths:
        p = REPO_ROOT / rel
        files = sorted(p.rglob("*.py")) if p.is_dir() else [p]
        for f in files:
            if f.is_file():
                h.update(str(f.relative_to(REPO_ROOT)).encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()


def code_version() -> dict[str, Any]:
    """The package version, a hash of the item-determining sources, and the numeric libraries."""
    import torch
    from importlib.metadata import PackageNotFoundError, version

    try:
        pkg = version("glowsim")
    except PackageNotFoundError:
        pkg = "unknown"
    return {"glowsim": pkg, "source_sha256": source_sha256(), "torch": torch.__version__,
            "numpy": np.__version__}


def git_commit() -> str | None:
    """The checkout's commit (informational only: uncommitted changes are in source_sha256)."""
    head = REPO_ROOT / ".git" / "HEAD"
    try:
        ref = head.read_text().strip()
        if ref.startswith("ref: "):
            return (REPO_ROOT / ".git" / ref[5:]).read_text().strip()
        return ref
    except OSError:
        return None


def run_identity(config: Any, scene_hash: str, components: dict[str, Any]
                 ) -> dict[str, Any]:
    """What makes two runs' items interchangeable; ``run.json`` holds it. The components are the
    runner's (sensor, detector, flow) and the weights the selected strategies load of their own
    (``Strategy.weights_identity``: the learned policy's digest)."""
    components = dict(components, **strategy_weights(config.strategies))
    return {"format": RUN_FORMAT, "protocol": config.protocol.to_dict(),
            "scene": display_path(config.scene), "scene_hash": scene_hash,
            "code": code_version(), "components": components,
            "torch_threads": int(config.threads), "device": str(config.device),
            "renders": None if config.renders is None else display_path(config.renders)}


def strategy_weights(strategies: Any) -> dict[str, str]:
    """The digests of the weights the named strategies load of their own
    (``Strategy.weights_identity``), merged: what a run's identity adds to the components, and
    what every Ray actor must hold the same of as the driver."""
    from glowsim.strategies.registry import STRATEGIES

    out: dict[str, str] = {}
    for name in strategies:
        out.update(STRATEGIES.get(name).weights_identity())
    return out


def identity_hash(identity: dict[str, Any]) -> str:
    return hashlib.sha256(json.dumps(identity, sort_keys=True).encode()).hexdigest()


def display_path(path: Path | str) -> str:
    p = Path(path)
    try:
        return str(p.resolve().relative_to(REPO_ROOT))
    except ValueError:
        return str(p)


def _differences(old: dict[str, Any], new: dict[str, Any]) -> list[str]:
    out = []
    if old.get("protocol") != new["protocol"]:
        a, b = old.get("protocol") or {}, new["protocol"]
        keys = [k for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)]
        out.append(f"protocol {a.get('name')!r} (differs in {', '.join(keys)}), "
                   f"not {b.get('name')!r}")
    if old.get("scene") != new["scene"] or old.get("scene_hash") != new["scene_hash"]:
        out.append(f"scene {old.get('scene')} ({str(old.get('scene_hash'))[:12]}), not "
                   f"{new['scene']} ({new['scene_hash'][:12]})")
    oc, nc = old.get("code") or {}, new["code"]
    for key in nc:
        if oc.get(key) != nc[key]:
            what = "glowsim sources" if key == "source_sha256" else key
            out.append(f"another code version ({what} {str(oc.get(key))[:12]}, now "
                       f"{str(nc[key])[:12]})")
    for key in ("components", "torch_threads", "device", "renders", "format"):
        if old.get(key) != new[key]:
            out.append(f"other {key.replace('_', ' ')} ({old.get(key)!r}, now {new[key]!r})")
    return out


def prepare_out(out: Path, identity: dict[str, Any]) -> None:
    """Create ``out`` or check that it belongs to this run; refuse a folder made by another."""
    out = Path(out)
    run_file = out / "run.json"
    if run_file.exists():
        try:
            old = json.loads(run_file.read_text())
        except ValueError:
            raise UserError(f"{run_file} is damaged, so {out} cannot be resumed safely",
                            "choose another --out folder, or delete this one") from None
        diff = _differences(old, identity)
        if diff:
            raise UserError(f"{out} holds results of {diff[0]}"
                            + (f" and {len(diff) - 1} more difference(s)" if len(diff) > 1 else "")
                            + "; they are never mixed",
                            "choose another --out folder, or delete this one to start again")
        return
    start_out(out, run_file.name, identity, "glowsim run")


def start_out(out: Path, marker: str, identity: dict[str, Any], what: str) -> None:
    """A new results folder: ``out`` created (or empty) and its identity written to ``marker``;
    a folder that holds anything else is refused."""
    if out.exists() and any(out.iterdir()):
        raise UserError(f"{out} is not empty and holds no {what} (no {marker})",
                        "choose an empty or new --out folder")
    ensure_writable_dir(out)
    write_json_atomic(out / marker, identity)


# ------------------------------------------------------------------------------------ layout
def item_path(out: Path, strategy: str, view: int) -> Path:
    return Path(out) / "items" / strategy / f"view_{view:03d}.json"


def image_rel(strategy: str, view: int, suffix: str = "") -> str:
    return f"images/{strategy}/view_{view:03d}{suffix}.png"


def write_item(out: Path, item: dict[str, Any]) -> None:
    """Write an item file, sealed with the sha256 of its content and of its image files."""
    files = file_hashes(out, [item["image"], item["gradient_image"]])
    write_json_atomic(item_path(out, item["strategy"], item["view"]),
                      seal({**item, "files": files}))


def item_done(out: Path, strategy: str, view: int, run_id: str) -> bool:
    """Whether the item is on disk, made by this run and intact (its seal and the sha256 of its
    images hold); a damaged one is recomputed, with one line saying so."""
    path = item_path(out, strategy, view)
    item, why = read_sealed_json(path)
    if item is not None and not isinstance(item.get("files"), dict):
        why = "it records no hashes of its images"
    elif item is not None:
        bad = damaged_files(out, item["files"])
        why = damage_note(bad) if bad else None
    if why is not None:
        warn(f"{path} is damaged ({why}); recomputing it")
        return False
    return item is not None and item.get("format") == ITEM_FORMAT and item.get("run") == run_id
