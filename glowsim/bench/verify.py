"""``glowsim verify``: run a protocol and compare it with a committed golden result.

The golden file (``benchmarks/golden/<protocol>.json``) keeps what a change to a strategy, the
sensor model, the detector or a scene would move: per strategy the correct detections (total and
per class) and the evaluations; per view the chosen options, the correct count, the SHA-256 of the
final frame's pixels, the final objective values and the optimiser's trace; per render its pixels'
SHA-256 and mean radiance; and the platform it was made on (glowsim.bench.platform). The final
frames themselves sit beside it (``<protocol>.frames/<strategy>/view_NNN.png``).

Two modes (docs/reproducibility.md). **exact**, where the platform is the golden's: every hash,
count and option identical. **cross-platform**, where it is not (another CPU vendor or
instruction set, other library versions, a golden without a full platform record): counts and
options exactly, frames, renders and objective values within the bounds of
glowsim.bench.tolerance, and near-tie flips of the GA's choice reported and set aside. ``--mode``
forces one; the default, ``auto``, picks by platform and says which. Timings are never compared.
A difference is reported line by line and the command exits 1; ``--update`` rewrites the golden
file on purpose and says what changed; ``--from-run DIR`` writes one from a finished bench folder.
"""
from __future__ import annotations

import json
import shutil
import tempfile
from pathlib import Path
from typing import Any

from glowsim.bench.config import ComponentsFactory, default_components, make_config
from glowsim.bench.tolerance import choice_differences, short
from glowsim.errors import UserError
from glowsim.imageio import pixels_sha256, read_png
from glowsim.io import write_json_atomic
from glowsim.paths import REPO_ROOT

GOLDEN_FORMAT = "glowsim-golden/2"
#: Golden files of this format are still read (exact mode only compares what they hold).
OLD_FORMATS = ("glowsim-golden/1",)
MODES = ("auto", "exact", "cross-platform")
GOLDEN_DIR = REPO_ROOT / "benchmarks" / "golden"
#: Exit status when the run differs from the golden file (a user error is 2).
DIFFERS = 1


def golden_of(results: dict[str, Any]) -> dict[str, Any]:
    """The part of results.json a golden file keeps."""
    strategies = {}
    for name, rec in results["strategies"].items():
        strategies[name] = {
            "correct_total": rec["correct_total"],
            "correct_per_class": dict(rec["correct_per_class"]),
            "evaluations": rec["evaluations"],
            "views": {str(v["view"]): {"options": dict(v["options"]), "correct": v["correct"],
                                       "image_sha256": v["image_sha256"],
                                       "final": dict(v.get("final") or {}),
                                       "trace": list(v.get("trace") or [])}
                      for v in rec["views"]},
        }
    return {"format": GOLDEN_FORMAT, "protocol": results["protocol"]["name"],
            "protocol_fingerprint": results["protocol_fingerprint"],
            "scene": results["scene"], "scene_hash": results["scene_hash"],
            "code": {k: results["code"].get(k) for k in ("glowsim", "torch")},   # informational
            "platform": results.get("platform") or _platform_of_old_results(results),
            "renders": dict(results.get("renders") or {}),
            "strategies": strategies}


def _platform_of_old_results(results: dict[str, Any]) -> dict[str, Any]:
    """What a results.json written before glowsim recorded platforms says of its machine: the
    timing note's CPU only, so never "the same platform" (cross-platform mode)."""
    machine = (results.get("timing") or {}).get("machine") or "unknown"
    return {"cpu_model": machine.split(",")[0], "recorded": False}


def _write_golden(results: dict[str, Any], run_dir: Path, golden_path: Path) -> dict[str, Any]:
    """Write the golden file of ``results`` and, first, the run's frames beside it."""
    write_frames(results, Path(run_dir), golden_path)
    new = golden_of(results)
    write_json_atomic(golden_path, new)
    return new


def frames_dir(golden_path: Path) -> Path:
    """Where a golden file's final frames are kept: ``ci.json`` → ``ci.frames/``."""
    golden_path = Path(golden_path)
    return golden_path.with_name(golden_path.stem + ".frames")


def _frame_name(strategy: str, view: int | str) -> str:
    return f"{strategy}/view_{int(view):03d}.png"


def write_frames(results: dict[str, Any], run_dir: Path, golden_path: Path) -> None:
    """Copy a run's final frames beside the golden file, each checked against its hash."""
    dest = frames_dir(golden_path)
    stage = dest.with_name(dest.name + ".tmp")
    shutil.rmtree(stage, ignore_errors=True)
    for name, rec in results["strategies"].items():
        for v in rec["views"]:
            src = Path(run_dir) / v["image"]
            img = _read_frame(src)
            if img is None or pixels_sha256(img) != v["image_sha256"]:
                shutil.rmtree(stage, ignore_errors=True)
                raise UserError(f"{src} is missing or does not match its image_sha256 in "
                                "results.json", "rerun the bench into a fresh --out folder")
            target = stage / _frame_name(name, v["view"])
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(src, target)
    old = dest.with_name(dest.name + ".old")
    shutil.rmtree(old, ignore_errors=True)
    if dest.exists():
        dest.rename(old)
    stage.rename(dest)
    shutil.rmtree(old, ignore_errors=True)


def _read_frame(path: Path):

    try:
        return read_png(path) if Path(path).exists() else None
    except Exception:        # noqa: BLE001 - a damaged frame reads as missing
        return None


def differences(old: dict[str, Any], new: dict[str, Any]) -> list[str]:
    """Readable lines, one per difference between two golden dicts (empty: identical)."""
    lines: list[str] = []
    for key, what in (("protocol_fingerprint", "protocol"), ("scene_hash", "scene")):
        if old.get(key) != new.get(key):
            lines.append(f"{what} changed: {short(old.get(key))} → {short(new.get(key))}")
    ro, rn = old.get("renders") or {}, new.get("renders") or {}
    for view in sorted(set(ro) & set(rn), key=int):
        if ro[view].get("sha256") != rn[view].get("sha256"):
            lines.append(f"render of view {int(view)}: sha256 {short(ro[view].get('sha256'))} → "
                         f"{short(rn[view].get('sha256'))}")
    so, sn = old.get("strategies", {}), new.get("strategies", {})
    for name in sorted(set(so) - set(sn)):
        lines.append(f"{name}: in the golden file, not run now")
    for name in sorted(set(sn) - set(so)):
        lines.append(f"{name}: run now, not in the golden file")
    for name in [s for s in sn if s in so]:
        a, b = so[name], sn[name]
        for key in ("correct_total", "evaluations"):
            if a.get(key) != b.get(key):
                lines.append(f"{name}: {key.replace('_', ' ')} {a.get(key)} → {b.get(key)}")
        ca, cb = a.get("correct_per_class", {}), b.get("correct_per_class", {})
        for cls in [c for c in {**ca, **cb}]:
            if ca.get(cls) != cb.get(cls):
                lines.append(f"{name}: correct {cls} {ca.get(cls)} → {cb.get(cls)}")
        va, vb = a.get("views", {}), b.get("views", {})
        for view in sorted(set(va) | set(vb), key=int):
            where = f"view {int(view)}, {name}"
            if view not in va or view not in vb:
                lines.append(f"{where}: {'missing now' if view not in vb else 'new view'}")
                continue
            x, y = va[view], vb[view]
            lines += choice_differences(where, x, y)
            if x.get("image_sha256") != y.get("image_sha256"):
                lines.append(f"{where}: final image sha256 {short(x.get('image_sha256'))} → "
                             f"{short(y.get('image_sha256'))}")
            for key in ("final", "trace"):          # bit-identical on the same platform
                if key in x and key in y and x[key] != y[key]:
                    lines.append(f"{where}: {'final objective values' if key == 'final' else 'optimiser trace'} differ")
    return lines


def read_golden(path: Path) -> dict[str, Any]:
    if not path.exists():
        raise UserError(f"golden file {path} does not exist",
                        "create it on purpose with `glowsim verify --update`")
    try:
        data = json.loads(path.read_text())
    except ValueError as exc:
        raise UserError(f"golden file {path} is not valid JSON ({exc})",
                        "restore it from git, or rewrite it with `glowsim verify --update`") from None
    if not isinstance(data, dict) or data.get("format") not in (GOLDEN_FORMAT, *OLD_FORMATS):
        raise UserError(f"{path} is not a glowsim golden file (format {GOLDEN_FORMAT!r})")
    return data


def choose_mode(golden: dict[str, Any], mode: str = "auto") -> str:
    """``exact`` or ``cross-platform``: ``mode`` itself unless ``auto``, which is exact only when
    the golden's platform record is complete and equal to this process's."""
    from glowsim.bench.platform import current_platform, same_platform

    if mode not in MODES:
        raise UserError(f"--mode {mode!r} is not a verify mode", f"use one of {', '.join(MODES)}")
    if mode != "auto":
        return mode
    return "exact" if same_platform(golden.get("platform"), current_platform()) else \
        "cross-platform"


def _mode_line(mode: str, golden: dict[str, Any]) -> str:
    from glowsim.bench.platform import current_platform, describe
    from glowsim.bench.tolerance import TOLERANCES

    here = describe(current_platform())
    there = describe(golden.get("platform"))
    if mode == "exact":
        return f"verify mode: exact (golden made on {there}; this machine: {here})"
    return (f"verify mode: cross-platform (golden made on {there}; this machine: {here}): "
            f"{TOLERANCES.describe()}")


def check(results: dict[str, Any], golden_path: Path, update: bool = False,
          run_dir: Path | None = None, mode: str = "auto") -> tuple[int, str]:
    """Compare ``results`` (of the bench folder ``run_dir``, whose frames the cross-platform mode
    reads) with the golden file, or rewrite it: (exit status, account)."""
    golden_path = Path(golden_path)
    new = golden_of(results)
    n = sum(len(s["views"]) for s in new["strategies"].values())
    if update:
        old = read_golden(golden_path) if golden_path.exists() else None
        if run_dir is None:
            raise UserError("glowsim verify --update needs the run's frames",
                            "pass the bench folder (run_dir)")
        _write_golden(results, run_dir, golden_path)
        if old is None:
            return 0, f"wrote {golden_path}: {len(new['strategies'])} strategies, {n} items"
        diff = differences(old, new)
        text = "\n".join([f"updated {golden_path}: {len(diff)} change(s)" if diff else
                          f"{golden_path} unchanged (the run matches it)", *diff])
        return 0, text
    old = read_golden(golden_path)
    chosen = choose_mode(old, mode)
    head = _mode_line(chosen, old)
    if chosen == "exact":
        diff = differences(old, new)
        if not diff:
            return 0, "\n".join([head, f"verify: {new['protocol']} matches {golden_path} ({n} "
                                 "items: counts, chosen options, final-image and render hashes "
                                 "identical)"])
        return DIFFERS, "\n".join([head, f"verify: {new['protocol']} differs from {golden_path} "
                                   f"in {len(diff)} place(s):", *[f"  {line}" for line in diff],
                                   "(if the change is intended: glowsim verify --update)"])
    from glowsim.bench.tolerance import cross_platform_differences

    frames = frames_dir(golden_path)
    by_view = {name: {str(v["view"]): v for v in rec["views"]}
               for name, rec in results["strategies"].items()}

    def old_frame(strategy: str, view: str):
        return _read_frame(frames / _frame_name(strategy, view))

    def new_frame(strategy: str, view: str):
        v = by_view.get(strategy, {}).get(view)
        return None if v is None or run_dir is None else _read_frame(Path(run_dir) / v["image"])

    fails, notes = cross_platform_differences(old, new, old_frame, new_frame)
    tie_lines = [f"  {line}" for line in notes]
    if not fails:
        return 0, "\n".join([head, f"verify: {new['protocol']} matches {golden_path} within the "
                             f"cross-platform bounds ({n} items"
                             + (f", {len(notes)} near-tie flip(s) set aside" if notes else "")
                             + ")", *tie_lines])
    return DIFFERS, "\n".join([head, f"verify: {new['protocol']} differs from {golden_path} "
                               f"beyond the cross-platform bounds in {len(fails)} place(s):",
                               *[f"  {line}" for line in fails], *tie_lines,
                               "(if the change is intended: glowsim verify --update, on any "
                               "machine)"])


def golden_from_run(run_dir: Path, golden_path: Path) -> str:
    """`glowsim verify --from-run DIR`: write a golden file (and its frames) from a finished
    bench folder, e.g. one made on another machine, without running anything."""
    from glowsim.bench.results import load_results

    from glowsim.bench.platform import describe

    new = _write_golden(load_results(run_dir), Path(run_dir), golden_path)

    n = sum(len(s["views"]) for s in new["strategies"].values())
    return (f"wrote {golden_path} from {run_dir}: {len(new['strategies'])} strategies, {n} "
            f"items, made on {describe(new['platform'])}")


def verify_command(protocol: str = "ci", golden: Path | None = None, update: bool = False,
                   out: Path | None = None, jobs: int = 1, threads: int = 1,
                   progress: bool = True, components: ComponentsFactory = default_components,
                   mode: str = "auto", **bench: Any) -> int:
    """`glowsim verify`: run ``protocol`` (in a fresh temporary folder unless ``out``), compare
    or update, print the account; returns the exit status. ``bench``: further BenchConfig
    fields (``renders``, ...); ``components``: as for ``run_benchmark``."""
    from glowsim.bench.protocol import load_protocol
    from glowsim.bench.runner import run_benchmark

    proto = load_protocol(protocol)
    golden_path = Path(golden) if golden is not None else GOLDEN_DIR / f"{proto.name}.json"
    if not update:
        choose_mode(read_golden(golden_path), mode)     # fail before the run, not after it
    tmp = None if out is not None else Path(tempfile.mkdtemp(prefix=f"glowsim-verify-{proto.name}-"))
    run_dir = out if out is not None else tmp / "run"
    try:
        config = make_config(proto, None, out=run_dir, jobs=jobs, threads=threads,
                             progress=progress, report=False, **bench)
        results = run_benchmark(config, components).results
        status, text = check(results, golden_path, update, run_dir=Path(run_dir), mode=mode)
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    print(text)
    return status
