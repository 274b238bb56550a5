"""What the veiling glare does to the frame away from the lamp: the shipped camera with and without it.

    python benchmarks/calibration/veil_ablation.py [--views 30] [--json FILE]

For the first `--views` views of the `paper` protocol (renders from the bench's render folder,
rendered if missing) through the shipped `d435` camera, in the default condition and in the auto
condition (auto-exposure and auto white balance converged, as the calibration runs them), the
median over frames of the dark fraction (Y < 25) of the whole frame and of its border (beyond 0.75
of the half diagonal), the far field's luma percentiles (`far_p50`, `far_p90`, more than 80 px
from the blown-out region) and `edges` — with the glare as fitted, at half its share, and
switched off (η = η_h = 0; the auto-exposure then re-converges on the darker frame). The real
captures' values beside them. A statistic that moves toward the real value as the veil goes is
one the veil holds away from it.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

STATS = ("frac_dark", "frac_dark_outer", "far_p50", "far_p90", "edges", "mean_y")


def summary(images: list[np.ndarray]) -> dict[str, float]:
    """Medians over frames of STATS (pass simulated frames after `jpeg_round_trip`, as the real
    captures were stored)."""
    from glowsim.sensor.stats import image_stats, structure_stats

    rows = []
    for im in images:
        s = image_stats(im)
        st = structure_stats(im)
        rows.append({**{k: s[k] for k in ("frac_dark", "frac_dark_outer", "mean_y")},
                     "far_p50": st.far_p50, "far_p90": st.far_p90, "edges": st.edges})
    return {k: float(np.median([r[k] for r in rows])) for k in STATS}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--views", type=int, default=30)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    import calibrate as C

    from glowsim.sensor.camera import Camera
    from glowsim.sensor.errors import SensorInputError
    from glowsim.sensor.hdrio import to_hwc_uint8
    from glowsim.sensor.params import CameraParams
    from glowsim.sensor.presets import preset
    from glowsim.sensor.reference import load_captures
    from glowsim.sensor.stats import jpeg_round_trip

    out: dict[str, dict[str, float]] = {}
    for cond, folder in (("default", C.REFERENCE), ("auto", C.AUTO_REFERENCE)):
        try:
            out[f"real, {cond}"] = summary(load_captures(folder))
        except SensorInputError as exc:
            sys.exit(f"veil_ablation: {exc}")
    hdrs, _ = C.load_hdrs(C.protocol_renders("paper"), args.views)
    d = preset("d435")
    for name, f in (("as fitted", 1.0), ("half the glare", 0.5), ("no glare", 0.0)):
        cfg = d.replace(**{"optics.glare_fraction": d.optics.glare_fraction * f,
                           "optics.halo_fraction": d.optics.halo_fraction * f})
        cam = Camera(cfg)
        for cond in ("default", "auto"):
            imgs = []
            for i, h in enumerate(hdrs):
                prep = cam.prepare(h)
                p = CameraParams.default()
                if cond == "auto":
                    p = cam.auto_converge(prep, p.replace(auto_exposure=True, auto_white_balance=True), seed=i)
                imgs.append(jpeg_round_trip(to_hwc_uint8(cam.capture(prep, [p], i).images[0])))
            out[f"{name}, {cond}"] = summary(imgs)
    print("| frames | dark | dark beyond 0.75 | far_p50 | far_p90 | edges | mean Y |\n|---|---|---|---|---|---|---|")
    for k, v in out.items():
        print(f"| {k} | {v['frac_dark']:.3f} | {v['frac_dark_outer']:.3f} | {v['far_p50']:.1f} | "
              f"{v['far_p90']:.1f} | {v['edges']:.3f} | {v['mean_y']:.1f} |")
    if args.json:
        from glowsim.io import write_json_atomic

        write_json_atomic(args.json, out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
