"""How dark the real table is: a white marker board against the table beside it, in real captures.

    python benchmarks/calibration/table_reflectance.py

In one pose of the real experiment (`2023-09-05_15_35_4*`, in both folders of
`../shared/reference/d435-backlit/`: read, never copied) a white marker board lies on the table at
the frame's right edge, at about the lamp's distance of the table patches beside it, so both get
about the same light and the same veil. The mean luma of 12 × 12 px patches of the board and of
the table is read at fixed pixel positions (PATCHES); through the D435's tone curve at the default
gamma (y ≈ x^(1/3), docs/sensor-model.md) a ratio r of code values is a ratio r³ of radiances, and
with the board's reflectance (BOARD_REFLECTANCE, white board stock) the table's diffuse
reflectance follows. It is an upper bound: the veil adds the same light to both patches, which
lifts the darker one's share. This measurement set the benchmark table's reflectance
(docs/scene-authoring.md).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

#: The capture (time-stamp prefix, the same pose in both folders) and its patches: (x, y) of the
#: top-left corner of a 12 × 12 px patch at 640 × 480, read off a 40-px grid drawn over the frame.
CAPTURE = "2023-09-05_15_35_4"
PATCHES = {"board": ((495, 95), (520, 180)), "table": ((600, 380), (620, 235), (610, 300))}
PATCH_PX = 12
#: Diffuse reflectance of white board stock (PVC foam board, coated card: 0.75-0.85).
BOARD_REFLECTANCE = 0.8
#: The tone curve's exponent at the default gamma option (300): code ∝ radiance^(1/3).
TONE_EXPONENT = 1.0 / 3.0


def patch_luma(img: np.ndarray, xy: tuple[int, int], size: int = PATCH_PX) -> float:
    """Mean Rec. 601 luma of the size × size patch with top-left corner xy of an H×W×3 image."""
    x, y = xy
    p = img[y:y + size, x:x + size, :3].astype(np.float64)
    if p.shape[:2] != (size, size):
        raise ValueError(f"patch at {xy} leaves the {img.shape[1]}x{img.shape[0]} frame")
    return float((p @ np.array([0.299, 0.587, 0.114])).mean())


def reflectance_bound(table_code: float, board_code: float, board_reflectance: float = BOARD_REFLECTANCE,
                      exponent: float = TONE_EXPONENT) -> float:
    """The table's reflectance implied by the code values of it and of a board of known
    reflectance under the same light (an upper bound when a veil lifts both)."""
    return board_reflectance * (table_code / board_code) ** (1.0 / exponent)


def measure(img: np.ndarray) -> dict[str, object]:
    board = float(np.mean([patch_luma(img, xy) for xy in PATCHES["board"]]))
    tables = [patch_luma(img, xy) for xy in PATCHES["table"]]
    return {"board_luma": round(board, 1), "table_luma": [round(t, 1) for t in tables],
            "code_ratio": [round(t / board, 3) for t in tables],
            "reflectance_bound": [round(reflectance_bound(t, board), 4) for t in tables]}


def main(argv: list[str] | None = None) -> int:
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
    from glowsim.sensor.errors import SensorInputError
    from glowsim.sensor.reference import CONDITIONS, capture_files, default_root, read_capture

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--reference", type=Path, default=default_root())
    ap.add_argument("--out", type=Path, default=None, help="also write the result as JSON here")
    args = ap.parse_args(argv)
    result = {}
    for folder in CONDITIONS.values():
        try:
            files = [f for f in capture_files(folder, root=args.reference) if f.name.startswith(CAPTURE)]
        except SensorInputError:
            files = []
        if not files:
            print(f"error: no capture {CAPTURE}* in {args.reference / folder}; pass --reference "
                  "DIR (the d435-backlit folder)", file=sys.stderr)
            return 2
        result[folder] = {"file": files[0].name, **measure(read_capture(files[0]))}
    for folder, r in result.items():
        print(f"{folder:16s} {r['file']}: board {r['board_luma']}, table {r['table_luma']}, "
              f"ratio {r['code_ratio']}, reflectance <= {r['reflectance_bound']}")
    if args.out is not None:
        from glowsim.io import write_json_atomic

        write_json_atomic(args.out, result)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
