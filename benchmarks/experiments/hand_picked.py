"""Does the detector work on the backlit table once the options are good? Default options against
options picked by hand, on the `paper` protocol's views, scored exactly as `glowsim bench` scores.

    python benchmarks/experiments/hand_picked.py --views 20
    python benchmarks/experiments/hand_picked.py --views 20 --set "bright:exposure=600,gain=64,backlight_compensation=1"
    python benchmarks/experiments/hand_picked.py --views 20 --sensor optics.glare=false   # a diagnosis
    python benchmarks/experiments/hand_picked.py --views 83 --grid --out out/detectable.json

`--grid` tries the documented grid GRID instead (exposure x gain x backlight compensation, 100
settings) and also reports, for each object, whether *some* setting of the grid makes the detector
find it ("detectable": the paper's premise that every object is visible to a person under some
setting), overall and per class.

Each `--set NAME:option=value,...` is a fixed setting (options not named keep the device
defaults, auto modes off). Without `--set`, the settings of HAND_PICKED are tried: a person's
first guesses for a dark room with a lamp in view (longer exposure, more gain, backlight
compensation). Every view is captured once per setting with the same noise seeds; detections at
the protocol's confidence threshold are matched to the ground truth as `glowsim bench` scores
them (IoU >= 0.5, same class, greedy: `glowsim.bench.views`). Prints correct detections and recall per setting, also over the
unoccluded objects alone (visible fraction >= UNOCCLUDED: at most a tenth hidden by other shapes),
and writes JSON (`--out`). `--sensor SECTION.FIELD=VALUE` changes a constant of the protocol's sensor
preset (e.g. `optics.glare=false`, `pixel.shot_noise=false`, `pixel.read_noise=false`) to ask
which part of the camera defeats the detector.

`--objectives nf,nf_grad` also evaluates the strategies' own objectives
(`glowsim.strategies.objectives.OBJECTIVES`, the functions the optimisers minimise) on every
captured frame and reports, per objective, the correct detections at each view's best setting *by
that objective* (an exhaustive search of the settings in place of the GA), beside the grid's own
per-view best (an oracle over the same settings) and the mean per-view Spearman rank correlation
between the objective and the correct count (negative: lower objective, more found). It separates
the objective from the search: an objective whose grid minimum finds few objects fails whatever
the optimiser.

    python benchmarks/experiments/hand_picked.py --views 83 --grid --objectives nf,nf_grad --out out/objective_grid.json
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch

#: A person's picks (option codes of the D435 table, `glowsim capture --help` lists them).
HAND_PICKED: dict[str, dict[str, int]] = {
    "default": {},
    "exp×2": {"exposure": 332},
    "exp×4": {"exposure": 664},
    "exp×4, backlight": {"exposure": 664, "backlight_compensation": 1},
    "exp×8, backlight": {"exposure": 1328, "backlight_compensation": 1},
    "exp×16, backlight": {"exposure": 2656, "backlight_compensation": 1},
    "exp×4, gain 96, backlight": {"exposure": 664, "gain": 96, "backlight_compensation": 1},
    "exp×8, gain 96, backlight, contrast 40": {"exposure": 1328, "gain": 96,
                                               "backlight_compensation": 1, "contrast": 40},
}


#: The grid of `--grid`: exposure from 1/8 to 60x the default 166 (the device's 1-10000 range,
#: about one EV apart), every quarter of the gain's 0-128, backlight compensation off and on; the
#: other options at the device defaults, auto modes off.
GRID_EXPOSURE = (21, 42, 83, 166, 332, 664, 1328, 2656, 5312, 10000)
GRID_GAIN = (0, 32, 64, 96, 128)
GRID_BACKLIGHT = (0, 1)
GRID: dict[str, dict[str, int]] = {
    f"e{e} g{g} b{b}": {"exposure": e, "gain": g, "backlight_compensation": b}
    for e in GRID_EXPOSURE for g in GRID_GAIN for b in GRID_BACKLIGHT}
#: Settings captured together (one batch of the camera and the detector).
CHUNK = 20


#: An object counts as unoccluded when at least this fraction of its in-frame pixels is visible.
UNOCCLUDED = 0.9


def parse_set(text: str) -> tuple[str, dict[str, float]]:
    """``NAME:option=value,option=value``: each ``option=value`` read as ``glowsim capture --set``
    reads it (``glowsim.sensor.params.parse_setting``: numbers, on/off switches), with one warning
    line for each value the camera clamps or rounds."""
    from glowsim.errors import UserError, warn
    from glowsim.sensor.params import adjustment_warnings, parse_setting

    name, _, body = text.partition(":")
    if not body:
        raise SystemExit(f"--set {text!r}: write NAME:option=value,option=value")
    try:
        opts = dict(parse_setting(part) for part in body.split(","))
    except UserError as exc:
        raise SystemExit(f"--set {text!r}: {exc.one_line()}") from None
    for line in adjustment_warnings(opts):
        warn(f"--set {name.strip()}: {line}")
    return name.strip(), opts


def noise_seed_of(root: int, view: int, draw: int | None = None) -> int:
    """The sensor-noise seed of a view's captures: the script's own (`draw` None, every setting
    of the view the same draw), or draw `draw` of `--noise-seed`."""
    from glowsim.rng import derive_seed

    path = ("hand_picked", view) if draw is None else ("hand_picked", draw, view)
    return derive_seed(root, *path)


def white_balances(text: str) -> dict[str, dict[str, int]]:
    """`--grid-wb`'s list: each kelvin a manual white balance, `auto` the camera's auto white
    balance (exposure and the rest stay manual)."""
    out: dict[str, dict[str, int]] = {}
    for part in (p.strip() for p in text.split(",") if p.strip()):
        if part == "auto":
            out[part] = {"auto_white_balance": 1}
        elif part.isdigit():
            out[part] = {"white_balance": int(part)}
        else:
            raise SystemExit(f"--grid-wb {text!r}: {part!r} is neither a kelvin nor 'auto'; "
                             "write e.g. 2800,4600,auto")
    if not out:
        raise SystemExit(f"--grid-wb {text!r}: list at least one white balance, e.g. 2800,4600,auto")
    return out


def scene_with_defaults(scene: Path, changes: list[str], folder: Path) -> Path:
    """A copy of ``scene`` (under ``folder``, named by its content) whose ``<default>`` values
    ``NAME=VALUE`` are changed: an ablation of the scene's parameters without a second scene
    file in the repository. Relative file names still resolve (the assets folder)."""
    import hashlib
    import xml.etree.ElementTree as ET

    from glowsim.io import write_bytes_atomic

    root = ET.parse(scene).getroot()
    defaults = {d.get("name"): d for d in root.iter("default")}
    for text in changes:
        name, _, value = text.partition("=")
        if not value:
            raise SystemExit(f"--scene-default {text!r}: write NAME=VALUE, e.g. ambient=0.5")
        if name.strip() not in defaults:
            raise SystemExit(f"--scene-default {text!r}: {scene} has no <default name={name.strip()!r}>; "
                             f"it has {sorted(defaults)}")
        defaults[name.strip()].set("value", value.strip())
    xml = ET.tostring(root, encoding="unicode")
    out = folder / f"{scene.stem}__{hashlib.sha256(xml.encode()).hexdigest()[:12]}.xml"
    out.parent.mkdir(parents=True, exist_ok=True)
    write_bytes_atomic(out, xml.encode("utf-8"))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--protocol", default="paper")
    ap.add_argument("--views", type=int, default=20, help="first N views of the protocol")
    ap.add_argument("--set", dest="sets", action="append", default=[])
    ap.add_argument("--grid", action="store_true", help="the settings of GRID, and detectability")
    ap.add_argument("--grid-wb", default="", metavar="K,K,...",
                    help="with --grid: also every white balance listed (kelvin, or 'auto' for the "
                         "camera's auto white balance), e.g. 2800,3400,4600,6500,auto")
    ap.add_argument("--out", type=Path, default=Path("out/hand_picked.json"))
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--detector", type=Path, default=None, help="detector weights (default: shipped)")
    ap.add_argument("--scene", type=Path, default=None, help="scene (default: the benchmark's)")
    ap.add_argument("--scene-default", action="append", default=[], metavar="NAME=VALUE",
                    help="render the scene with this <default> changed (repeatable; a copy under "
                         "out/ablation_scenes/), e.g. ambient=0.5")
    ap.add_argument("--sensor", action="append", default=[], metavar="SECTION.FIELD=VALUE",
                    help="change a sensor constant (repeatable), e.g. optics.glare=false")
    ap.add_argument("--objectives", default="", metavar="NAME,NAME",
                    help="also evaluate these strategy objectives (nf, nf_grad) on every frame")
    ap.add_argument("--flow", type=Path, default=None, help="flow weights (default: shipped)")
    ap.add_argument("--noise-seed", type=int, default=None,
                    help="another draw of the sensor noise (default: the script's own seeds); the "
                         "spread of the counts over a few draws is the measurement's noise floor")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)

    from glowsim.bench.config import DEFAULT_SCENE
    from glowsim.bench.protocol import load_protocol
    from glowsim.bench.renders import ensure_renders, view_indices
    from glowsim.bench.views import bench_views
    from glowsim.io import write_json_atomic
    from glowsim.perception.weights import load_detector
    from glowsim.scene.dataset import category_names, read_annotations
    from glowsim.scene.load import read_spec
    from glowsim.sensor.camera import Camera
    from glowsim.sensor.params import CameraParams
    from glowsim.sensor.presets import parse_change, preset
    from glowsim.errors import UserError
    from glowsim.perception.weights import load_flow
    from glowsim.strategies.objectives import OBJECTIVES, Perception

    protocol = load_protocol(args.protocol)
    scene = args.scene or Path(DEFAULT_SCENE)
    if not scene.is_file():
        raise SystemExit(f"--scene {scene}: no such file; pass a Mitsuba scene XML")
    if args.scene_default:
        scene = scene_with_defaults(scene, args.scene_default, Path("out") / "ablation_scenes")
    render_dir = ensure_renders(protocol, scene, read_spec(scene).content_hash, progress=True)
    views = view_indices(render_dir)[:args.views]
    categories = category_names(read_annotations(render_dir))
    settings = dict(parse_set(s) for s in args.sets) if args.sets else (GRID if args.grid else HAND_PICKED)
    if args.grid and args.grid_wb:
        settings = {f"{n} wb{k}": {**o, **wb} for n, o in GRID.items()
                    for k, wb in white_balances(args.grid_wb).items()}
    settings = {"default": {}, **settings}
    config = preset(protocol.sensor.preset)
    if args.sensor:
        try:
            config = config.replace(**dict(parse_change(t) for t in args.sensor))
        except UserError as exc:
            raise SystemExit(f"--sensor: {exc}") from None
    cam = Camera(config)
    det = load_detector(args.detector)
    objectives = [o.strip() for o in args.objectives.split(",") if o.strip()]
    unknown = [o for o in objectives if o not in OBJECTIVES]
    if unknown:
        raise SystemExit(f"--objectives: unknown {', '.join(unknown)}; choose from {', '.join(OBJECTIVES)}")
    perception = Perception(det, load_flow(args.flow, detector_path=args.detector)) if objectives else None
    per_view_correct: list[list[int]] = []                        # view: correct per setting
    per_view_objective: dict[str, list[list[float]]] = {o: [] for o in objectives}
    conf, iou = protocol.scoring.confidence, protocol.scoring.iou
    base = CameraParams.default()
    params = {n: base.replace(**o) for n, o in settings.items()}
    tally = {n: {"correct": 0, "false": 0, "correct_unoccluded": 0,
                 "per_class": {c: 0 for c in categories}} for n in settings}
    n_objects = n_unoccluded = 0
    detectable = {c: [0, 0] for c in categories}   # class: [found by some setting, objects]
    t0 = time.time()
    from tqdm import tqdm

    for view in tqdm(bench_views(render_dir, cam, views), total=len(views), unit="view",
                     desc=f"{len(settings)} settings", mininterval=10):
        v, anns, gt = view.index, view.annotations, view.ground_truth   # gt in the order of anns
        unocc = np.array([a.get("visible_fraction", 1.0) >= UNOCCLUDED for a in anns], bool) & ~gt.ignore
        n_objects += int(np.sum(~gt.ignore))
        n_unoccluded += int(unocc.sum())
        names = list(params)
        seed = noise_seed_of(protocol.root_seed, v, args.noise_seed)
        dets = []
        values: dict[str, list[float]] = {o: [] for o in objectives}
        for k in range(0, len(names), CHUNK):
            chunk = names[k:k + CHUNK]
            cap = cam.capture(view.prepared, [params[n] for n in chunk], [seed] * len(chunk))
            with torch.inference_mode():
                dets.extend(det.detect(cap.images))
            for o in objectives:
                values[o].extend(OBJECTIVES[o](perception, cap.images).tolist())
        for o in objectives:
            per_view_objective[o].append(values[o])
        found = np.zeros(len(anns), bool)
        view_correct = []
        for n, d in zip(names, dets):
            m = view.match(d, det.classes, protocol.scoring)
            view_correct.append(int(m.tp))
            t = tally[n]
            t["correct"] += m.tp
            t["false"] += m.fp
            t["correct_unoccluded"] += int(unocc[m.gt_index[m.correct]].sum())
            found[m.gt_index[m.correct]] = True
            for gi in m.gt_index[m.correct]:
                t["per_class"][gt.labels[gi]] += 1
        per_view_correct.append(view_correct)
        for gi in np.flatnonzero(~gt.ignore):
            detectable[gt.labels[gi]][0] += int(found[gi])
            detectable[gt.labels[gi]][1] += 1
    print(f"{len(views)} views of `{protocol.name}`, {n_objects} objects (not ignored), "
          f"{n_unoccluded} of them unoccluded; confidence >= {conf}, IoU >= {iou}; "
          f"{time.time() - t0:.0f} s\n")
    print("| setting | options | correct | recall | recall, unoccluded | false |")
    print("|---|---|---|---|---|---|")
    for n, t in tally.items():
        t["recall"] = t["correct"] / max(n_objects, 1)
        t["recall_unoccluded"] = t["correct_unoccluded"] / max(n_unoccluded, 1)
        t["options"] = settings[n]
        opts = ", ".join(f"{k} {int(v)}" for k, v in settings[n].items()) or "device defaults"
        print(f"| {n} | {opts} | {t['correct']} | {t['recall']:.3f} | {t['recall_unoccluded']:.3f} "
              f"| {t['false']} |")
    n_found = sum(f for f, _ in detectable.values())
    print(f"\ndetectable under some setting of the {len(settings)}: {n_found} of {n_objects} "
          f"({n_found / max(n_objects, 1):.3f}); per class: "
          + ", ".join(f"{c} {f}/{n}" for c, (f, n) in detectable.items()))
    by_objective = objective_report(per_view_correct, per_view_objective, params)
    if by_objective:
        best = int(np.sum(np.max(np.array(per_view_correct), axis=1)))
        print(f"\nper view, the best of the {len(settings)} settings: {best} correct (an oracle over them)")
        print("\n| objective | correct at its per-view minimum | mean Spearman rho (objective, correct) "
              "| views with rho < 0 | median exposure chosen |")
        print("|---|---|---|---|---|")
        for o, r in by_objective.items():
            print(f"| {o} | {r['correct_at_minimum']} | {r['mean_spearman']:+.3f} | "
                  f"{r['views_negative']} of {r['views_ranked']} | {r['median_exposure']:.0f} |")
    write_json_atomic(args.out, {"protocol": protocol.name, "views": views, "objects": n_objects,
                                 "objectives": by_objective,
                                 "detectable": n_found, "detectable_fraction": n_found / max(n_objects, 1),
                                 "detectable_per_class": detectable,
                                 "sensor_changes": args.sensor, "noise_seed": args.noise_seed,
                                 "unoccluded_objects": n_unoccluded, "unoccluded_min_fraction": UNOCCLUDED,
                                 "confidence": conf, "iou": iou, "settings": tally})


def objective_report(correct: list[list[int]], objective: dict[str, list[list[float]]],
                     params: dict) -> dict[str, dict]:
    """Per objective: correct detections at each view's minimum of it (first minimum on ties),
    the mean over views of Spearman's rho between it and the correct count (views where either is
    constant are left out), how many views have rho < 0, and the median exposure chosen."""
    from scipy.stats import spearmanr

    out = {}
    names = list(params)
    c = np.asarray(correct, dtype=np.float64)
    for o, values in objective.items():
        v = np.asarray(values, dtype=np.float64)
        pick = np.argmin(v, axis=1)
        rhos = [spearmanr(v[i], c[i]).statistic for i in range(len(c))
                if np.ptp(c[i]) > 0 and np.ptp(v[i][np.isfinite(v[i])]) > 0]
        rhos = [r for r in rhos if np.isfinite(r)]
        chosen = [names[k] for k in pick]
        out[o] = {"correct_at_minimum": int(c[np.arange(len(c)), pick].sum()),
                  "mean_spearman": float(np.mean(rhos)) if rhos else float("nan"),
                  "views_negative": int(sum(r < 0 for r in rhos)), "views_ranked": len(rhos),
                  "chosen": chosen, "median_exposure": float(np.median(
                      [params[n].exposure for n in chosen])) if chosen else float("nan")}
    return out


if __name__ == "__main__":
    main()
