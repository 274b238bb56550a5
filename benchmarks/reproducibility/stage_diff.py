"""Where two runs of one protocol differ, stage by stage (docs/reproducibility.md).

    python benchmarks/reproducibility/stage_diff.py RUN_A RUN_B [--renders-a DIR --renders-b DIR]

RUN_A, RUN_B: bench folders (results.json + images/) of the same protocol, e.g. one from this
machine and ``../shared/reference/verify-amd-avx2``; the render folders (``view_NNN/hdr.exr``)
are optional. Prints, per stage, the largest and the mean absolute difference:

- render: the linear HDR (relative to each view's mean radiance);
- camera: the final 8-bit frames of strategies whose options do not depend on perception
  (``default``: fixed options; ``auto``: the camera's own loop), in code values;
- perception: the final log-likelihood and ROI gradient of every item, and each objective value
  the optimiser saw (relative differences);
- decisions: chosen options and correct counts (equal or not).
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from glowsim.bench.results import load_results
from glowsim.bench.tolerance import frame_difference, relative_difference
from glowsim.imageio import read_exr, read_png

CAMERA_ONLY = ("default", "auto")


def render_rows(a: Path, b: Path) -> list[str]:
    rows = []
    for va in sorted(a.glob("view_*/hdr.exr")):
        vb = b / va.parent.name / "hdr.exr"
        if not vb.exists():
            continue
        x, y = read_exr(va).astype(np.float64), read_exr(vb).astype(np.float64)
        d = np.abs(x - y)
        scale = float(np.mean(np.abs(x))) or 1.0
        rows.append(f"| render {va.parent.name} | {'identical' if not d.any() else 'differs'} | "
                    f"{d.max() / scale:.3g} | {d.mean() / scale:.3g} | "
                    f"{np.count_nonzero(d.max(axis=-1)) / d[..., 0].size:.3%} of pixels |")
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run_a", type=Path)
    ap.add_argument("run_b", type=Path)
    ap.add_argument("--renders-a", type=Path)
    ap.add_argument("--renders-b", type=Path)
    args = ap.parse_args(argv)
    ra, rb = load_results(args.run_a), load_results(args.run_b)
    print("| stage | equal? | max abs difference | mean abs difference | note |")
    print("|---|---|---|---|---|")
    if args.renders_a and args.renders_b:
        print("\n".join(render_rows(args.renders_a, args.renders_b)))
    for name, sa in ra["strategies"].items():
        sb = rb["strategies"].get(name)
        if sb is None:
            continue
        for va, vb in zip(sa["views"], sb["views"]):
            where = f"{name} view {va['view']}"
            fa = read_png(args.run_a / va["image"])
            fb = read_png(args.run_b / vb["image"])
            fd = frame_difference(fa, fb)
            stage = "camera" if name in CAMERA_ONLY else "camera + choice"
            print(f"| {stage}: {where} frame | {'identical' if fd['max'] == 0 else 'differs'} | "
                  f"{fd['max']} code values | {fd['mean']:.4f} | {fd['changed']:.3%} of values "
                  "changed |")
            fin = [relative_difference(va["final"][k], vb["final"][k]) for k in va["final"]]
            tr = [relative_difference(x, y) for x, y in zip(va["trace"], vb["trace"])]
            rel = fin + tr
            print(f"| perception: {where} (final + {len(tr)} objective values) | "
                  f"{'identical' if max(rel, default=0) == 0 else 'differs'} | "
                  f"{max(rel, default=0):.3g} relative | {np.mean(rel) if rel else 0:.3g} | |")
            same = va["options"] == vb["options"] and va["correct"] == vb["correct"]
            print(f"| decisions: {where} | {'equal' if same else 'DIFFER'} | | | options "
                  f"{'equal' if va['options'] == vb['options'] else 'differ'}, correct "
                  f"{va['correct']} / {vb['correct']} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
