"""How a `glowsim data make` set is exposed: mean code value of the stored images and the
auto-exposure's converged exposure and gain, and the exposure and gain the captures used (after
object metering, where the set has it, and the perturbation), all stored per image in train.json.

    python benchmarks/experiments/dataset_exposure.py out/indist4k [--every 20]

Prints the 5th, 50th and 95th percentiles, and the share of views whose exposure ended at the
set's maximum (the frame-time cap).
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from PIL import Image


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("data", type=Path)
    ap.add_argument("--every", type=int, default=20, help="read every N-th image for the code values")
    args = ap.parse_args()
    try:
        images = json.loads((args.data / "train.json").read_text())["images"]
    except (OSError, ValueError, KeyError):
        raise SystemExit(f"{args.data}/train.json is missing or unreadable: is it a `glowsim data make` folder?")
    codes = [float(np.asarray(Image.open(args.data / i["file_name"])).mean()) for i in images[::args.every]]
    exposure = np.array([i["camera"]["converged"]["exposure"] for i in images], float)
    gain = np.array([i["camera"]["converged"]["gain"] for i in images], float)
    q = (5, 50, 95)
    print(f"{args.data}: {len(images)} training images")
    print(f"mean code value (every {args.every}th, n={len(codes)}): p5/p50/p95 "
          f"{' / '.join(f'{v:.1f}' for v in np.percentile(codes, q))}")
    print(f"converged exposure p5/p50/p95 {' / '.join(f'{v:.0f}' for v in np.percentile(exposure, q))}; "
          f"at the maximum ({exposure.max():.0f}): {np.mean(exposure >= exposure.max()):.0%}")
    print(f"converged gain p5/p50/p95 {' / '.join(f'{v:.0f}' for v in np.percentile(gain, q))}")
    used_e = np.array([i["camera"]["params"]["exposure"] for i in images], float)
    used_g = np.array([i["camera"]["params"]["gain"] for i in images], float)
    print(f"used exposure p5/p50/p95 {' / '.join(f'{v:.0f}' for v in np.percentile(used_e, q))}; "
          f"used gain p5/p50/p95 {' / '.join(f'{v:.0f}' for v in np.percentile(used_g, q))}")


if __name__ == "__main__":
    main()
