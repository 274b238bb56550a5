"""The colour of the far field — the light that reaches the table away from the lamp — in the real
captures and in the simulated frames of a protocol's views, default options and auto modes.

    python benchmarks/calibration/far_colour.py [--protocol paper] [--views N] [--scene XML] [--json FILE]

`glowsim.sensor.stats.far_colour` (mean R / G and B / G of the pixels more than 80 px from the
blown-out region with luma >= 10, none blown out), the median over frames: of the real D435
captures (../shared/reference/d435-backlit/, default_options/ and auto_exposure/), and of the
`d435` camera's captures of the protocol's renders of the benchmark scene (rendered if missing, as
`glowsim bench` renders them), each JPEG-95 encoded first as the captures were. The default
condition is the device defaults with both auto modes off; the auto condition has auto-exposure
and auto white balance converged (`Camera.auto_converge`), the noise seed the view's index, as the
calibration's frames (benchmarks/calibration/calibrate.py).
Under the fixed 4600 K white balance the far field's colour is the room light's; under auto
white balance the frame's average is neutral.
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
from glowsim.sensor.stats import far_colour, jpeg_round_trip  # noqa: E402

REFERENCE = default_root()


def median_colour(images) -> dict[str, float]:
    v = np.array([far_colour(im) for im in images], dtype=np.float64)
    rg, bg = np.nanmedian(v, axis=0) if len(v) else (float("nan"), float("nan"))
    return {"red_green": round(float(rg), 4), "blue_green": round(float(bg), 4), "frames": len(v)}


def real_frames(folder: Path) -> list[np.ndarray]:
    try:
        return load_captures(folder)
    except SensorInputError as exc:
        sys.exit(f"far_colour: {exc}")


def simulated_frames(protocol: str, views: int | None, scene: Path | None = None
                     ) -> dict[str, list[np.ndarray]]:
    from glowsim.bench.protocol import load_protocol
    from glowsim.bench.renders import ensure_renders, view_indices
    from glowsim.bench.views import bench_views
    from glowsim.scene.load import read_spec
    from glowsim.sensor.camera import Camera
    from glowsim.sensor.params import CameraParams

    proto = load_protocol(protocol)
    scene = REPO / proto.scenes[0] if scene is None else Path(scene)
    render_dir = ensure_renders(proto, scene, read_spec(scene).content_hash, progress=True)
    cam = Camera(proto.sensor.preset)
    out: dict[str, list[np.ndarray]] = {"default": [], "auto": []}
    p = CameraParams.default()
    for i, view in enumerate(bench_views(render_dir, cam, view_indices(render_dir)[:views])):
        for name in out:
            q = p if name == "default" else cam.auto_converge(
                view.prepared, p.replace(auto_exposure=True, auto_white_balance=True), seed=i)
            img = cam.capture(view.prepared, q, seed=i).images[0].permute(1, 2, 0).numpy()
            out[name].append(jpeg_round_trip(img))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--protocol", default="paper")
    ap.add_argument("--views", type=int, default=None, help="the protocol's first N views (default all)")
    ap.add_argument("--scene", type=Path, default=None,
                    help="another scene in the protocol's views (default: the protocol's own)")
    ap.add_argument("--reference", type=Path, default=REFERENCE)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()
    if not args.reference.is_dir():
        sys.exit(f"far_colour: no reference folder {args.reference}; pass --reference DIR")
    if args.scene is not None and not args.scene.is_file():
        sys.exit(f"far_colour: no scene file {args.scene}; pass a Mitsuba scene XML")
    result = {"real": {c: median_colour(real_frames(args.reference / d)) for c, d in CONDITIONS.items()},
              "simulated": {c: median_colour(f) for c, f in
                            simulated_frames(args.protocol, args.views, args.scene).items()},
              "protocol": args.protocol, "command": "python " + " ".join(sys.argv)}
    print("| condition | far-field R/G: real / simulated | far-field B/G: real / simulated |")
    print("|---|---|---|")
    for c in CONDITIONS:
        r, s = result["real"][c], result["simulated"][c]
        print(f"| {c} | {r['red_green']:.2f} / {s['red_green']:.2f} | {r['blue_green']:.2f} / {s['blue_green']:.2f} |")
    if args.json:
        from glowsim.io import write_json_atomic

        write_json_atomic(args.json, result)


if __name__ == "__main__":
    main()
