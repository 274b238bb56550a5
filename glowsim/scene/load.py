"""Load scenes written to glowsim's Mitsuba XML convention (see docs/scene-authoring.md).

Everything a user can get wrong in a scene file is found here and reported as one line naming the
file, the line where it can be found, and what to do.
"""
from __future__ import annotations

import hashlib
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

from glowsim.errors import UserError, warn
from glowsim.paths import ASSETS_DIR
from glowsim.scene.classes import DEFAULT_CLASSES, parse_shape_id

# Properties whose string value names a file the scene depends on.
_FILE_PROPS = {"filename"}


@dataclass(frozen=True)
class SceneSpec:
    """What glowsim reads from a scene file before Mitsuba sees it."""

    path: Path
    defaults: dict[str, str]            # <default name=... value=...> in document order
    files: tuple[Path, ...]             # every file the scene references (resolved)
    has_integrator: bool
    fov_x_deg: float | None             # from <sensor id="camera">, when present
    content_hash: str                   # sha256 over the scene file and every referenced file


@dataclass(frozen=True)
class SceneObject:
    shape_id: str
    category: str
    shape_index: int                    # position in scene.shapes()


@dataclass(frozen=True)
class LoadedScene:
    spec: SceneSpec
    scene: Any                          # mi.Scene
    objects: tuple[SceneObject, ...]
    scenery: tuple[str, ...]
    emitters: tuple[str, ...]
    params: dict[str, str]
    warnings: tuple[str, ...] = field(default=())


def _line_of(text: str, needle: str) -> int | None:
    for i, line in enumerate(text.splitlines(), start=1):
        if needle in line:
            return i
    return None


def _where(path: Path, line: int | None) -> str:
    return f"{path}:{line}" if line else str(path)


def search_dirs(scene_path: Path) -> list[Path]:
    """Folders a relative filename in a scene is resolved against, in order."""
    return [scene_path.parent, ASSETS_DIR]


def _resolve(name: str, dirs: Iterable[Path]) -> Path | None:
    p = Path(name)
    if p.is_absolute():
        return p if p.exists() else None
    for d in dirs:
        cand = d / p
        if cand.exists():
            return cand.resolve()
    return None


def _fov_from_sensor(root: ET.Element) -> float | None:
    for sensor in root.iter("sensor"):
        if sensor.get("id") != "camera":
            continue
        fov, axis = None, "x"
        for child in sensor:
            if child.get("name") == "fov":
                fov = child.get("value")
            if child.get("name") == "fov_axis":
                axis = child.get("value", "x")
        if fov is None:
            return None
        try:
            value = float(fov)
        except ValueError:
            return None  # a $parameter: Mitsuba will resolve it; glowsim then uses its own fov
        if axis != "x":
            warn(f"sensor 'camera' has fov_axis={axis!r}; glowsim reads its fov as horizontal")
        return value
    return None


FAMILY_PREFIXES = {"family": "train", "family-ood": "ood", "family-dim": "dim",
                   "family-lamp": "lamp", "family-general": "general"}


def resolve_scene_arg(scene: Path | str) -> Path:
    """A scene argument is a path, or `family:SEED` / `family-ood:SEED`, a member of the
    in-distribution (or OOD) family, written to the cache on first use."""
    text = str(scene)
    prefix, sep, seed_text = text.partition(":")
    if sep and prefix in FAMILY_PREFIXES and not Path(text).exists():
        from glowsim.paths import cache_dir
        from glowsim.scene.family import family_filename, family_scene_xml, write_family_scene

        try:
            seed = int(seed_text)
        except ValueError:
            raise UserError(f"bad family member {text!r}", "write family:SEED with an integer "
                            "seed, e.g. family:17 or family-ood:3") from None
        variant = FAMILY_PREFIXES[prefix]
        path = cache_dir() / "family" / family_filename(seed, variant)
        # Verified before use: a member is a pure function of its seed, so the cached file must
        # hold exactly the bytes it would be written with now (damaged or stale: rewritten).
        expected = family_scene_xml(seed, variant).encode("utf-8")
        if not path.exists() or path.read_bytes() != expected:
            if path.exists():
                warn(f"cached scene {path} differs from family member {text}; rewriting it")
            write_family_scene(seed, path, variant=variant)
        return path
    return Path(scene)


def read_spec(scene_path: Path | str) -> SceneSpec:
    """Parse the XML (without Mitsuba): defaults, referenced files, hash. Raises UserError."""
    path = resolve_scene_arg(scene_path)
    if not path.exists():
        raise UserError(f"scene file {path} does not exist", "check the path")
    if path.is_dir():
        raise UserError(f"{path} is a folder, not a scene file", "give the path of a .xml file")
    text = path.read_text(encoding="utf-8", errors="replace")
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        line, col = exc.position
        msg = str(exc).split(":")[0]
        raise UserError(f"{path}:{line}:{col}: malformed XML ({msg})",
                        "fix the XML syntax at that line") from None
    if root.tag != "scene":
        raise UserError(f"{path}: the root element is <{root.tag}>, not <scene>",
                        "a Mitsuba scene file starts with <scene version=\"3.0.0\">")
    defaults: dict[str, str] = {}
    for el in root.iter("default"):
        name, value = el.get("name"), el.get("value")
        if name is None or value is None:
            raise UserError(f"{_where(path, _line_of(text, '<default'))}: <default> needs name "
                            "and value attributes", 'write <default name="x" value="1"/>')
        defaults[name] = value
    dirs = search_dirs(path)
    files: list[Path] = []
    for el in root.iter():
        names = []
        if el.tag == "include" and el.get("filename"):
            names.append(el.get("filename"))
        if el.tag == "string" and el.get("name") in _FILE_PROPS and el.get("value"):
            names.append(el.get("value"))
        for name in names:
            if "$" in name:
                name = _substitute(name, defaults)
            found = _resolve(name, dirs)
            if found is None:
                line = _line_of(text, name.split("/")[-1])
                raise UserError(
                    f"{_where(path, line)}: file {name!r} not found (looked in "
                    f"{', '.join(str(d) for d in dirs)})",
                    "fix the filename, or run `glowsim assets build` for the shipped meshes")
            files.append(found)
    h = hashlib.sha256()
    h.update(path.read_bytes())
    for f in sorted(set(files)):
        h.update(f.name.encode())
        h.update(hashlib.sha256(f.read_bytes()).digest())
    return SceneSpec(path=path.resolve(), defaults=defaults, files=tuple(dict.fromkeys(files)),
                     has_integrator=root.find("integrator") is not None,
                     fov_x_deg=_fov_from_sensor(root), content_hash=h.hexdigest())


def _substitute(value: str, defaults: dict[str, str]) -> str:
    return re.sub(r"\$(\w+)", lambda m: defaults.get(m.group(1), m.group(0)), value)


def effective_params(spec: SceneSpec, params: dict[str, Any] | None) -> dict[str, str]:
    """The parameters passed to Mitsuba: only those the scene declares (others are dropped with a
    warning, since Mitsuba would reject them)."""
    out: dict[str, str] = {}
    for key, value in (params or {}).items():
        if key in spec.defaults:
            out[key] = str(value)
        else:
            warn(f"{spec.path.name} declares no <default name={key!r}>; parameter ignored")
    return out


def _one_line_mitsuba_error(exc: Exception) -> str:
    text = " ".join(str(exc).split())
    # Mitsuba prefixes "[xml.cpp:123] Error while loading \"file\" (near line 12, col 5): ..."
    text = re.sub(r"\[[\w.]+:\d+\]\s*", "", text)
    return text[:400]


def _ensure_resolver(dirs: Iterable[Path]) -> None:
    import mitsuba as mi

    fr = mi.file_resolver() if hasattr(mi, "file_resolver") else mi.Thread.thread().file_resolver()
    present = {str(fr[i]) for i in range(len(fr))}
    for d in dirs:
        if str(d) not in present:
            fr.append(str(d))


def load_scene(scene_path: Path | str, params: dict[str, Any] | None = None,
               classes: Iterable[str] = DEFAULT_CLASSES, variant: str | None = None,
               require_objects: bool = True) -> LoadedScene:
    """Load a scene with Mitsuba (optimize=False, so meshes sharing a BSDF stay separate) and
    classify its shapes by the id convention."""
    from glowsim.scene.variant import select_variant

    spec = read_spec(scene_path)
    select_variant(variant)
    import mitsuba as mi

    _ensure_resolver(search_dirs(spec.path))
    eff = effective_params(spec, params)
    try:
        scene = mi.load_file(str(spec.path), optimize=False, **eff)
    except Exception as exc:  # Mitsuba raises RuntimeError/ValueError with the file and line
        raise UserError(f"{spec.path}: Mitsuba could not load the scene: "
                        f"{_one_line_mitsuba_error(exc)}",
                        "fix the element it names (see docs/scene-authoring.md)") from None
    classes = tuple(classes)
    objects, scenery, warnings = [], [], []
    for i, shape in enumerate(scene.shapes()):
        sid = shape.id()
        info = parse_shape_id(sid, classes)
        if info.warning:
            warnings.append(info.warning)
            warn(f"{spec.path.name}: {info.warning}")
        if info.category:
            objects.append(SceneObject(sid, info.category, i))
        else:
            scenery.append(sid)
    emitters = []
    for em in scene.emitters():
        label = em.id() or str(em).split("[")[0].strip() or type(em).__name__
        shape = em.get_shape() if hasattr(em, "get_shape") else None
        if shape is not None:
            label = f"{label} (area emitter on shape {shape.id()!r})"
        emitters.append(label)
    if require_objects and not objects:
        raise UserError(f"{spec.path}: no shape is an object of a known class",
                        f"give object shapes ids like 'banana' or 'banana__2' "
                        f"(classes: {', '.join(classes)})")
    return LoadedScene(spec=spec, scene=scene, objects=tuple(objects), scenery=tuple(scenery),
                       emitters=tuple(emitters), params=eff, warnings=tuple(warnings))


def check_scene_report(scene_path: Path | str, classes: Iterable[str] = DEFAULT_CLASSES) -> str:
    """The text `glowsim scene check` prints."""
    loaded = load_scene(scene_path, classes=classes)
    by_class: dict[str, list[str]] = {}
    for obj in loaded.objects:
        by_class.setdefault(obj.category, []).append(obj.shape_id)
    lines = [f"scene {loaded.spec.path}", f"  hash {loaded.spec.content_hash[:16]}",
             f"  objects ({len(loaded.objects)}):"]
    for cls in sorted(by_class):
        lines.append(f"    {cls:10s} {', '.join(by_class[cls])}")
    missing = [c for c in classes if c not in by_class]
    if missing:
        lines.append(f"  classes absent: {', '.join(missing)}")
    lines.append(f"  scenery ({len(loaded.scenery)}): {', '.join(loaded.scenery) or '-'}")
    lines.append(f"  emitters ({len(loaded.emitters)}): {', '.join(loaded.emitters) or '-'}")
    if loaded.spec.defaults:
        lines.append("  parameters: " + ", ".join(f"{k}={v}" for k, v in loaded.spec.defaults.items()))
    if loaded.warnings:
        lines.append(f"  warnings ({len(loaded.warnings)}):")
        lines.extend(f"    {w}" for w in loaded.warnings)
    return "\n".join(lines)
