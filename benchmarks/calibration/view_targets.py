"""Where the lamp falls in the frame: the look-at target's spread fitted to the real captures.

    python benchmarks/calibration/view_targets.py --jitter 0.03 0.1 0.15 0.2 [--protocol paper]

The real arm looked at the scene, not at the lamp: in the real captures the blown-out region's
centroid sits at 0.28 of the half diagonal from the frame centre (median, default and auto alike;
``glowsim.sensor.stats.lamp_offset``). For each candidate half-width of the square the look-at
target is drawn from (the protocol's ``[views] target_jitter_m``), this renders the protocol's
views (the same poses otherwise; 320×240, 4 spp: the lamp's position is geometry, not noise),
captures each at the default options and with the camera's auto modes, and prints the median and
quartiles of ``lamp_offset`` beside the real captures'. A geometry calibration: the views are
shared by every strategy, so nothing here is tuned to a strategy's result.
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]


def offsets(images) -> np.ndarray:
    from glowsim.sensor.stats import blown_out, lamp_offset

    return np.array([lamp_offset(blown_out(im)) for im in images], dtype=float)


def real_offsets(folder: Path) -> np.ndarray:
    from glowsim.sensor.reference import capture_files, read_capture

    return offsets(read_capture(p) for p in capture_files(folder))


def sim_offsets(protocol, jitter: float, work: Path) -> dict[str, np.ndarray]:
    from glowsim.bench.renders import protocol_poses
    from glowsim.scene.dataset import load_render
    from glowsim.scene.render import render_scene
    from glowsim.sensor.camera import Camera, focal_px_from_meta
    from glowsim.sensor.params import CameraParams

    views = dataclasses.replace(protocol.views, target_jitter_m=jitter)
    proto = dataclasses.replace(protocol, views=views)
    out = render_scene(REPO / protocol.scenes[0], work / f"jitter_{jitter:g}",
                       views=protocol_poses(proto), seed=protocol.seed("render"), spp=4,
                       resolution=(320, 240), progress=False)
    cam = Camera(protocol.sensor.preset)
    conditions = {"default": CameraParams.default(),
                  "auto": CameraParams.default().replace(auto_exposure=True,
                                                         auto_white_balance=True)}
    frames: dict[str, list] = {k: [] for k in conditions}
    for rv in load_render(out):
        prep = cam.prepare(rv.hdr, focal_px=focal_px_from_meta(rv.meta, rv.hdr.shape[1]))
        for name, params in conditions.items():
            img = cam.capture(prep, [params], [rv.index]).images[0]     # uint8 (3, H, W)
            frames[name].append(img.permute(1, 2, 0).numpy())
    return {k: offsets(v) for k, v in frames.items()}


def row(label: str, x: np.ndarray) -> str:
    x = x[np.isfinite(x)]
    q1, med, q3 = np.percentile(x, [25, 50, 75])
    return f"| {label} | {med:.3f} | {q1:.3f} – {q3:.3f} | {len(x)} |"


def main(argv: list[str] | None = None) -> int:
    sys.path.insert(0, str(REPO))
    from glowsim.bench.protocol import load_protocol
    from glowsim.sensor.errors import SensorInputError
    from glowsim.sensor.reference import CONDITIONS, default_root

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--jitter", type=float, nargs="+", required=True)
    ap.add_argument("--protocol", default="paper")
    ap.add_argument("--work", type=Path, default=REPO / "out" / "view_targets")
    ap.add_argument("--reference", type=Path, default=default_root())
    args = ap.parse_args(argv)
    protocol = load_protocol(args.protocol)
    try:
        real = {cond: real_offsets(args.reference / folder) for cond, folder in CONDITIONS.items()}
    except SensorInputError as exc:
        print(f"view_targets: {exc}", file=sys.stderr)
        return 2
    print("| frames | lamp_off median | quartiles | frames |")
    print("|---|---|---|---|")
    for cond, x in real.items():
        print(row(f"real {cond}", x))
    for j in args.jitter:
        sim = sim_offsets(protocol, j, args.work)
        for cond, x in sim.items():
            print(row(f"glowsim {cond}, target_jitter_m = {j:g}", x))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
