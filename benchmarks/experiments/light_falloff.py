"""Where the light falls: luma and dark pixels by distance from the lamp, and the frame's pixels by
luma band, real against simulated.

The calibration's global statistics (mean Y, blown out, dark) and its halo rings (out to 128 px)
say how much light there is, not where. This script extends the rings to the whole frame: for each
ring of distance from the blown-out region (the lamp), the median luma, the fraction of dark
pixels (Y < 25) and the ring's share of the frame, each the median over images, for the real
captures (`../shared/reference/d435-backlit/`, read, never copied) and for simulated captures of
the protocol's views at the same conditions (default options; auto-exposure + auto white
balance), JPEG-encoded as the captures were. A simulated frame lit too evenly shows as too few dark
pixels in the outer rings.

    python benchmarks/experiments/light_falloff.py --views 16 --out out/light_falloff.json
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from glowsim.sensor.reference import CONDITIONS as REFERENCE_FOLDERS

RINGS_PX = ((0, 64), (64, 128), (128, 192), (192, 256), (256, 384), (384, 2000))
# luma bands (0-255 codes, the last open band the blown-out pixels, any channel >= 250): how the
# frame's pixels divide between dark, the veil's level, the lit mid-tones and the lamp
BANDS = ((0, 25), (25, 50), (50, 100), (100, 150), (150, 250))
# each capture condition's folder (glowsim.sensor.reference) and the options that simulate it
CONDITIONS = {c: (REFERENCE_FOLDERS[c], options) for c, options in
              (("default", {}), ("auto", {"auto_exposure": 1, "auto_white_balance": 1}))}


def ring_profile(img: np.ndarray, rings=RINGS_PX) -> dict[str, list[float]] | None:
    """Median luma, dark fraction and share of the frame in each ring of distance from the
    blown-out region of a uint8 (H, W, 3) image; None when it has no lamp in view."""
    from glowsim.sensor.stats import DARK_LEVEL, distance_from_blown, luma

    dist = distance_from_blown(img)
    if dist is None:
        return None
    y = luma(img)
    med, dark, share = [], [], []
    for lo, hi in rings:
        ring = (dist > lo) & (dist <= hi)
        share.append(float(ring.mean()))
        med.append(float(np.median(y[ring])) if ring.any() else float("nan"))
        dark.append(float((y[ring] < DARK_LEVEL).mean()) if ring.any() else float("nan"))
    return {"median_y": med, "dark": dark, "share": share}


def luma_bands(img: np.ndarray, bands=BANDS) -> list[float]:
    """The fraction of a uint8 (H, W, 3) frame's pixels in each luma band that are not blown out,
    then the blown-out fraction (any channel >= 250): sums to 1 for the bands (0, 25) ... (150, 250)."""
    from glowsim.sensor.stats import blown_out, luma

    y, blown = luma(img), blown_out(img)
    out = [float(((y >= lo) & (y < hi) & ~blown).mean()) for lo, hi in bands]
    return out + [float(blown.mean())]


def summarise(profiles: list[dict[str, list[float]]]) -> dict[str, list[float]]:
    """Each quantity's median over images, ring by ring or band by band (NaN entries skipped)."""
    keys = profiles[0].keys()
    return {k: [float(np.nanmedian([p[k][i] for p in profiles])) for i in range(len(profiles[0][k]))]
            for k in keys}


def real_profiles(folder: Path) -> list[dict[str, list[float]]]:
    from glowsim.sensor.reference import capture_files, read_capture

    out = []
    for f in capture_files(folder):
        img = read_capture(f)
        p = ring_profile(img)
        if p is not None:
            out.append(dict(p, bands=luma_bands(img)))
    return out


def main(argv: list[str] | None = None) -> None:
    from glowsim.sensor.reference import default_root

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--protocol", default="paper")
    ap.add_argument("--views", type=int, default=16, help="simulated views (the protocol's first N)")
    ap.add_argument("--reference", type=Path, default=default_root())
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    if not args.reference.is_dir():
        raise SystemExit(f"--reference {args.reference}: no such folder; pass the folder of the real captures")
    if args.views < 1:
        raise SystemExit(f"--views {args.views}: give at least 1")

    import torch

    torch.set_num_threads(1)
    from glowsim.bench.config import DEFAULT_SCENE
    from glowsim.bench.protocol import load_protocol
    from glowsim.bench.renders import ensure_renders, view_indices
    from glowsim.bench.views import bench_views
    from glowsim.errors import UserError
    from glowsim.io import write_json_atomic
    from glowsim.scene.load import read_spec
    from glowsim.sensor.camera import Camera
    from glowsim.sensor.errors import SensorInputError
    from glowsim.sensor.params import CameraParams
    from glowsim.sensor.presets import preset
    from glowsim.sensor.reference import capture_files
    from glowsim.sensor.stats import jpeg_round_trip

    try:
        protocol = load_protocol(args.protocol)
    except UserError as exc:
        raise SystemExit(f"--protocol {args.protocol}: {exc.one_line()}") from None
    for folder, _ in CONDITIONS.values():   # before anything is rendered
        try:
            capture_files(args.reference / folder)
        except SensorInputError as exc:
            raise SystemExit(f"--reference {args.reference}: {exc.one_line()}") from None
    scene = Path(DEFAULT_SCENE)
    render_dir = ensure_renders(protocol, scene, read_spec(scene).content_hash, progress=True)
    views = view_indices(render_dir)[:args.views]
    cam = Camera(preset(protocol.sensor.preset))
    params = {c: CameraParams.default().replace(**o) for c, (_, o) in CONDITIONS.items()}
    sim: dict[str, list] = {c: [] for c in CONDITIONS}
    for view in bench_views(render_dir, cam, views):
        seed = protocol.seed("falloff", view.index)
        for c, options in params.items():
            if c == "auto":   # after the auto-exposure and auto white balance converged
                options = cam.auto_converge(view.prepared, options, seed=seed)
            frame = cam.capture(view.prepared, options, seed=seed).images[0].permute(1, 2, 0).numpy()
            frame = jpeg_round_trip(frame)
            profile = ring_profile(frame)
            if profile is not None:
                sim[c].append(dict(profile, bands=luma_bands(frame)))
    result = {"rings_px": [list(r) for r in RINGS_PX], "bands": [list(b) for b in BANDS] + ["blown"],
              "views": len(views),
              "command": "python " + " ".join([sys.argv[0], *sys.argv[1:]])}
    for c, (folder, _) in CONDITIONS.items():
        real = real_profiles(args.reference / folder)
        result[c] = {"real": summarise(real), "real_images": len(real),
                     "simulated": summarise(sim[c]) if sim[c] else None, "simulated_images": len(sim[c])}
    header = " | ".join(f"{lo}-{hi if hi < 2000 else '∞'} px" for lo, hi in RINGS_PX)
    for c in CONDITIONS:
        print(f"\n{c}: ring | {header}")
        for src in ("real", "simulated"):
            s = result[c][src]
            if s is None:
                continue
            print(f"  {src:9s} median Y | " + " | ".join(f"{v:5.1f}" for v in s["median_y"]))
            print(f"  {src:9s} dark     | " + " | ".join(f"{v:5.3f}" for v in s["dark"]))
            print(f"  {src:9s} share    | " + " | ".join(f"{v:5.3f}" for v in s["share"]))
    bands = " | ".join(f"{lo}-{hi}" for lo, hi in BANDS) + " | blown"
    for c in CONDITIONS:
        print(f"\n{c}: share of the frame by luma | {bands}")
        for src in ("real", "simulated"):
            s = result[c][src]
            if s is not None:
                print(f"  {src:9s} | " + " | ".join(f"{v:5.3f}" for v in s["bands"]))
    if args.out:
        write_json_atomic(args.out, result)
    print(json.dumps({"views": len(views)}))


if __name__ == "__main__":
    main()
