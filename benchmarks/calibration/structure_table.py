"""The structure statistics (glowsim.sensor.stats.structure_stats, issue 27) of the real captures,
and optionally of simulated frames, as one table of medians over frames.

    python benchmarks/calibration/structure_table.py [--sim DIR] [--reference DIR]

Reads the real D435 captures in ../shared/reference/d435-backlit/ (default_options/ and
auto_exposure/, beside the repository; --reference names another copy of that folder) and prints
the median over each condition's frames of `edges`, `noise`, `far_p50`, `far_p90` and `lamp_off`
beside the values the reference README states. With --sim DIR it adds a column for the PNG frames in
DIR (every *.png, sorted), each JPEG-encoded at quality 95 and decoded first, as the captures were
stored (`jpeg_round_trip`).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from glowsim.sensor.errors import SensorInputError  # noqa: E402
from glowsim.sensor.reference import CONDITIONS, default_root, load_captures  # noqa: E402
from glowsim.sensor.stats import jpeg_round_trip, summarise_structure  # noqa: E402

REFERENCE = default_root()
# The reference README's structure statistics (median over frames, 640×480)
README = {"default": {"edges": 0.038, "noise": 1.30, "far_p50": 39.7, "far_p90": 87.4, "lamp_off": 0.28},
          "auto": {"edges": 0.069, "noise": 0.87, "far_p50": 65.1, "far_p90": 123.0, "lamp_off": 0.28}}
STATS = ("edges", "noise", "far_p50", "far_p90", "lamp_off")


def load(files: list[Path], jpeg: bool = False) -> list[np.ndarray]:
    """The (H, W, 3) uint8 RGB frames in `files`; with `jpeg`, each after a JPEG-95 round trip."""
    from PIL import Image

    imgs = [np.asarray(Image.open(f).convert("RGB")) for f in files]
    return [jpeg_round_trip(im) for im in imgs] if jpeg else imgs


def fmt(v: float) -> str:
    return "–" if v != v else (f"{v:.3f}" if abs(v) < 1 else f"{v:.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--reference", type=Path, default=REFERENCE, help="the d435-backlit folder")
    ap.add_argument("--sim", type=Path, help="a folder of simulated PNG frames (JPEG-95 encoded first)")
    args = ap.parse_args()

    cols: list[tuple[str, dict]] = []
    for name, folder in CONDITIONS.items():
        try:
            real = load_captures(folder, root=args.reference)
        except SensorInputError:
            sys.exit(f"structure_table: no reference JPEGs in {args.reference / folder}")
        cols.append((f"real {name} (n={len(real)})", summarise_structure(real)))
        cols.append((f"README {name}", README[name]))
    if args.sim is not None:
        files = sorted(args.sim.glob("*.png"))
        if not files:
            sys.exit(f"structure_table: no PNG frames in {args.sim}")
        sim = summarise_structure(load(files, jpeg=True))
        cols.append((f"sim {args.sim.name} (n={len(files)}, JPEG 95)", sim))

    print("| statistic | " + " | ".join(c for c, _ in cols) + " |")
    print("|---|" + "---|" * len(cols))
    for k in STATS:
        print(f"| `{k}` | " + " | ".join(fmt(s[k]) for _, s in cols) + " |")


if __name__ == "__main__":
    main()
