"""Does the shipped detector find as much on the real captures as on the simulated frames?

    python benchmarks/experiments/real_detections.py --bench out/bench_paper_dark_da [--json FILE] [--overlay DIR]

The real captures carry no ground truth, but the real table holds each of the eight classes once,
so on a frame the number of classes the detector reports at its confidence threshold bounds its
correct detections from above (a reported class may be a false detection; an object may be out of
view). The same count is taken on the simulated frames of a `glowsim bench` run with the `default`
and `auto` strategies (`--bench`: its `images/<strategy>/view_*.png`, JPEG-encoded at quality 95
as the captures were stored), and beside it the run's own correct detections (exact ground truth)
on the same frames. If the detector reports about as many classes on the real frames as on the
simulated ones, the frames are alike to it and the gap to the robot's YOLOv4 is the detector's;
if it reports far fewer on the real ones, the simulated frames are easier than the real.

Prints per condition: frames, the classes reported per frame (mean), the total over frames, the
same per class, and for the simulated frames the correct detections; writes JSON (`--json`) and,
with `--overlay DIR`, every real capture with the detector's boxes drawn on it
(`DIR/<condition>/<capture>.png`), for judging the real detections by eye.
"""
from __future__ import annotations

import argparse
import glob
import json
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]


def detect_all(detector, images: list[np.ndarray], batch: int = 8) -> list:
    """The detector's detections (at its threshold) of each H×W×3 uint8 image."""
    import torch

    out = []
    for i in range(0, len(images), batch):
        x = torch.from_numpy(np.stack(images[i:i + batch])).permute(0, 3, 1, 2).contiguous()
        out.extend(detector.detect(x))
    return out


def classes_reported(detections: list, names: tuple[str, ...]) -> list[set[str]]:
    """For each image's detections, the set of class names reported."""
    return [{names[int(c)] for c in d.labels.tolist()} for d in detections]


def draw_boxes(image: np.ndarray, detections, names: tuple[str, ...]):
    """A PIL image of `image` with each detection's box, class and score."""
    from PIL import Image, ImageDraw

    im = Image.fromarray(image)
    draw = ImageDraw.Draw(im)
    for box, label, score in zip(detections.boxes.tolist(), detections.labels.tolist(),
                                 detections.scores.tolist()):
        draw.rectangle(box, outline=(0, 255, 0), width=2)
        draw.text((box[0] + 3, box[1] + 3), f"{names[int(label)]} {score:.2f}", fill=(0, 255, 0))
    return im


def summarise(found: list[set[str]], names: tuple[str, ...]) -> dict[str, object]:
    per_class = {n: sum(n in f for f in found) for n in names}
    return {"frames": len(found), "classes_per_frame": float(np.mean([len(f) for f in found])),
            "total": int(sum(per_class.values())), "per_class": per_class}


def main(argv: list[str] | None = None) -> int:
    from glowsim.sensor.reference import CONDITIONS as FOLDERS, default_root

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--bench", type=Path, required=True,
                    help="a glowsim bench folder with the default and auto strategies' images")
    ap.add_argument("--reference", type=Path, default=default_root())
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--overlay", type=Path, default=None, help="write the real captures with boxes here")
    args = ap.parse_args(argv)
    from PIL import Image

    import torch

    from glowsim.perception.weights import load_detector
    from glowsim.sensor.errors import SensorInputError
    from glowsim.sensor.reference import capture_files, read_capture
    from glowsim.sensor.stats import jpeg_round_trip

    rerun = f"(run: glowsim bench --strategy default,auto --out {args.bench})"
    inputs = {}
    for cond, folder in FOLDERS.items():   # every input checked before the detector is loaded
        try:
            files = capture_files(args.reference / folder)
        except SensorInputError:
            sys.exit(f"real_detections: no captures in {args.reference / folder} "
                     f"(pass --reference the folder that holds {', '.join(FOLDERS.values())})")
        sims = sorted(glob.glob(str(args.bench / "images" / cond / "view_[0-9][0-9][0-9].png")))
        if not sims:
            sys.exit(f"real_detections: no {cond} frames in {args.bench / 'images' / cond} {rerun}")
        inputs[cond] = (files, sims)
    run = json.loads((args.bench / "results.json").read_text())
    missing = [c for c in FOLDERS if c not in run["strategies"]]
    if missing:
        sys.exit(f"real_detections: {args.bench} has no '{missing[0]}' strategy {rerun}")

    torch.set_num_threads(1)
    detector = load_detector()
    names = tuple(detector.config.classes)
    result: dict[str, dict[str, object]] = {}
    for cond, (files, sims) in inputs.items():
        real_images = [read_capture(f) for f in files]
        real_dets = detect_all(detector, real_images)
        real = classes_reported(real_dets, names)
        sim = classes_reported(detect_all(detector, [jpeg_round_trip(np.asarray(Image.open(f).convert("RGB")))
                                                     for f in sims]), names)
        if args.overlay:
            (args.overlay / cond).mkdir(parents=True, exist_ok=True)
            for f, im, d in zip(files, real_images, real_dets):
                draw_boxes(im, d, names).save(args.overlay / cond / (Path(f).stem + ".png"))
        correct = {n: int(run["strategies"][cond]["correct_per_class"].get(n, 0)) for n in names}
        result[cond] = {"real": summarise(real, names), "simulated": summarise(sim, names),
                        "simulated_correct": correct}
    print("| condition, frames | frames | classes per frame | total | " + " | ".join(names) + " |")
    print("|---|---|---|---|" + "---|" * len(names))
    for cond, r in result.items():
        for which in ("real", "simulated"):
            s = r[which]
            print(f"| {cond}, {which}: reported | {s['frames']} | {s['classes_per_frame']:.2f} | "
                  f"{s['total']} | " + " | ".join(str(s["per_class"][n]) for n in names) + " |")
        c = r["simulated_correct"]
        print(f"| {cond}, simulated: correct (exact) | {r['simulated']['frames']} | "
              f"{sum(c.values()) / r['simulated']['frames']:.2f} | {sum(c.values())} | "
              + " | ".join(str(c[n]) for n in names) + " |")
    if args.json:
        from glowsim.io import write_json_atomic

        write_json_atomic(args.json, result)
    return 0


if __name__ == "__main__":
    sys.exit(main())
