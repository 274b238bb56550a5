"""The blown-out region's length and width, real against simulated, with and without the glare.

    python benchmarks/calibration/lamp_shape.py [--views 30]

For the default-option captures (`../shared/reference/d435-backlit/default_options/`, read, never
copied) and the first `--views` views of the `paper` protocol through the shipped `d435` camera at
the default options (renders from the bench's render folder, rendered if missing), the median over
images of the largest blown-out region's length and width (`glowsim.sensor.stats.blown_axes`: four
standard deviations of its pixels along its principal axes) and of the blown-out fraction; the
simulated frames also with the glare switched off (η = η_h = 0), which separates the emitter's own
saturated image from what the glare adds to it. This measurement set the benchmark lamp's emitting
length (docs/scene-authoring.md).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))


def summary(images: list[np.ndarray]) -> dict[str, float]:
    """Median blown-out fraction, length and width (px) over images with a lamp in view."""
    from glowsim.sensor.stats import blown_out, median_blown_axes

    length, width, with_lamp = median_blown_axes(images)
    return {"images": len(images), "with_lamp": with_lamp,
            "blown_out": float(np.median([blown_out(im).mean() for im in images])),
            "length_px": length, "width_px": width}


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

    try:
        real = load_captures(C.REFERENCE)
    except SensorInputError:
        sys.exit(f"lamp_shape: no reference JPEGs in {C.REFERENCE}")
    hdrs, _ = C.load_hdrs(C.protocol_renders("paper"), args.views)
    d = preset("d435")
    out = {"real": summary(real)}
    for name, cfg in (("simulated", d),
                      ("simulated, no glare", d.replace(**{"optics.glare_fraction": 0.0,
                                                           "optics.halo_fraction": 0.0}))):
        cam = Camera(cfg)
        imgs = [to_hwc_uint8(cam.capture(cam.prepare(h), [CameraParams.default()], i).images[0])
                for i, h in enumerate(hdrs)]
        out[name] = summary(imgs)
    print("| frames | images | blown out | length, px | width, px |\n|---|---|---|---|---|")
    for k, v in out.items():
        print(f"| {k} | {v['images']} | {v['blown_out']:.3f} | {v['length_px']:.0f} | {v['width_px']:.0f} |")
    if args.json:
        args.json.write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
