"""Speed of the perception inner loop at batch 1 on CPU threads (default 2).

    python benchmarks/perf/perception_speed.py [--repeats 200] [--threads 2] [--json out.json]
    python benchmarks/perf/perception_speed.py --detector out/models_640/detector.pt   # another working size

Measures, per input size (the benchmark's 640×480 captures, and the 320×240 working size):
  detect      uint8 image → boxes (forward, decode, class-aware NMS)
  features    float image → F(I) (forward of the trunk only)
  fwd+bwd     float image → |∂ log p(F(I)) / ∂ I| (trunk + flow forward, backward to the pixels)
  analyse     detect + gradient image + ROI objective in one forward and one backward pass
Each figure is the median over `--repeats` timed calls after 10 warm-up calls. The shipped weights
are used when present (speed does not depend on the weight values, but the number of boxes NMS
sees does); otherwise freshly initialised models. `--detector PATH` times those detector weights
instead (e.g. one trained with `--input-size 640x480`), with the shipped flow.
"""
from __future__ import annotations

import argparse
import json
import platform
import statistics
import time
from pathlib import Path

import torch


def _timeit(fn, repeats: int) -> dict[str, float]:
    for _ in range(10):
        fn()
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    ts.sort()
    med = statistics.median(ts)
    return {"median_ms": med * 1e3, "p10_ms": ts[len(ts) // 10] * 1e3,
            "p90_ms": ts[(9 * len(ts)) // 10] * 1e3, "per_s": 1.0 / med}


def _models(detector: Path | None):
    from glowsim.errors import UserError
    from glowsim.perception.detector import CenterNetDetector
    from glowsim.perception.flow import FeatureFlow
    from glowsim.perception.weights import load_detector, load_flow

    if detector is not None:
        det = load_detector(detector)
        w, h = det.config.input_size
        return det, load_flow(), f"detector {detector} (working size {w}x{h}), shipped flow"
    try:
        return load_detector(), load_flow(), "shipped weights"
    except UserError:
        torch.manual_seed(0)
        return CenterNetDetector().frozen(), FeatureFlow().frozen(), "random initialisation"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=200)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--detector", type=Path, default=None, help="detector weights to time (default: shipped)")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    from glowsim.perception.gradient import analyse, gradient_image

    det, flow, source = _models(args.detector)
    gen = torch.Generator().manual_seed(0)
    rows = []
    for w, h in ((640, 480), (320, 240)):
        img = torch.randint(0, 256, (1, 3, h, w), dtype=torch.uint8, generator=gen)
        x = img.float() / 255

        def features():
            with torch.no_grad():
                det.features(x)

        res = {"detect": _timeit(lambda: det.detect(img), args.repeats),
               "features": _timeit(features, args.repeats),
               "fwd+bwd": _timeit(lambda: gradient_image(det, flow, x), args.repeats),
               "analyse": _timeit(lambda: analyse(det, flow, img), args.repeats)}
        rows.append({"input": f"{w}x{h}", **res})
    info = {"machine": f"{platform.processor() or platform.machine()} ({platform.platform()})",
            "threads": args.threads, "torch": torch.__version__, "models": source,
            "repeats": args.repeats, "results": rows}
    print(f"torch {torch.__version__}, {args.threads} threads, {source}, median of {args.repeats}")
    print(f"{'input':>8} | {'task':>8} | {'median ms':>9} | {'p10-p90 ms':>13} | {'per s':>6}")
    for r in rows:
        for task in ("detect", "features", "fwd+bwd", "analyse"):
            m = r[task]
            print(f"{r['input']:>8} | {task:>8} | {m['median_ms']:9.2f} | "
                  f"{m['p10_ms']:5.2f}-{m['p90_ms']:6.2f} | {m['per_s']:6.1f}")
    if args.json:
        args.json.write_text(json.dumps(info, indent=2) + "\n")


if __name__ == "__main__":
    main()
