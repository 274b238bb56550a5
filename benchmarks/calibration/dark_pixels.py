"""Where the real auto frames' dark pixels are, and whether the simulated views see the same place.

The calibration misses one statistic: the auto-exposure + auto white balance captures have 3.6 %
of their pixels darker than Y = 25, the simulated auto frames almost none. This script measures:

1. the real auto captures' dark pixels by distance from the frame centre (over the half
   diagonal) and their mean map over the captures (`--map`);
2. the part of each `paper` view that misses the benchmark table's top (the rays that land
   beyond its 1.2 x 0.8 m rectangle: the floor and the room), from the protocol's poses and the
   D435's field of view, with its mean map beside the real dark map, and the luma of those
   pixels and of the table's in the simulated auto frames of a bench run (`--bench`);
3. with `--floor-factor F --write-renders DIR`, a copy of the protocol's renders with those
   pixels' radiance scaled by F (an image-space ablation: a floor and room beyond the table of F
   times their light; the camera's glare is applied afterwards, on the copy), to measure with
   `calibrate.py --render DIR --no-fit`;
4. with `--bench`, how the light falls off from the lamp in the real and the simulated frames of
   both conditions: luma quantiles and the dark fraction by distance from the blown-out region
   (`lamp_distance_quantiles`), the simulated frames JPEG-95 encoded as the captures were.

    python benchmarks/calibration/dark_pixels.py --bench out/bench_paper_h2_s2024 --map out/dark_pixels.png --json out/dark_pixels.json
    python benchmarks/calibration/dark_pixels.py --floor-factor 0 --write-renders out/floor_000
    python benchmarks/calibration/calibrate.py --render out/floor_000 --no-fit --out out/floor_000.json --figure out/floor_000.png
"""
from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
from glowsim.io import sha256_file, write_json_atomic  # noqa: E402
from glowsim.sensor.errors import SensorInputError  # noqa: E402
from glowsim.sensor.reference import CONDITIONS, default_root, load_captures  # noqa: E402
from glowsim.sensor.stats import (DARK_LEVEL, centre_distance, distance_from_blown,  # noqa: E402
                                  jpeg_round_trip, luma)

#: The benchmark table's top: a rectangle at z = 0 of these half sizes (scenes/tabletop_backlit.xml,
#: shape `table`, scale 0.6 x 0.4; tests/sensor/test_dark_pixels_script.py reads it there).
TABLE_HALF = (0.6, 0.4)
BANDS = ((0.0, 0.5), (0.5, 0.7), (0.7, 0.85), (0.85, 1.01))
#: Bands of distance from the blown-out region (px at 640 wide) for `lamp_distance_quantiles`.
LAMP_BANDS_PX = ((80.0, 160.0), (160.0, 240.0), (240.0, 320.0), (320.0, 1e4))
LUMA_QUANTILES = (10, 25, 50, 75, 90)


def band_shares(dark_mean: np.ndarray) -> list[dict]:
    """Per radial band of `glowsim.sensor.stats.centre_distance`: its mean dark fraction and its
    share of all the dark pixels."""
    r = centre_distance(dark_mean.shape)
    total = float(dark_mean.sum()) or 1.0
    return [{"band": [lo, min(hi, 1.0)], "dark_fraction": float(dark_mean[(r >= lo) & (r < hi)].mean()),
             "share_of_dark": float(dark_mean[(r >= lo) & (r < hi)].sum() / total)} for lo, hi in BANDS]


def lamp_distance_quantiles(images, bands=LAMP_BANDS_PX, quantiles=LUMA_QUANTILES) -> list[dict]:
    """Per band of distance from the blown-out region (`glowsim.sensor.stats.distance_from_blown`;
    frames without one are left out): the luma quantiles of its pixels pooled over the frames, and
    its dark fraction (Y < DARK_LEVEL). How the light falls off from the lamp, and how wide the
    spread is at each distance: a veil or an even light lifts the low quantiles, darker surfaces
    pull them down."""
    pools: list[list[np.ndarray]] = [[] for _ in bands]
    for img in images:
        dist = distance_from_blown(img)
        if dist is None:
            continue
        y = luma(img)
        for k, (lo, hi) in enumerate(bands):
            pools[k].append(y[(dist > lo) & (dist <= hi)])
    out = []
    for (lo, hi), pool in zip(bands, pools):
        v = np.concatenate(pool) if pool else np.zeros(0)
        out.append({"band_px": [lo, hi], "pixels": int(v.size),
                    "luma_quantiles": {str(q): float(np.percentile(v, q)) for q in quantiles} if v.size else None,
                    "dark_fraction": float((v < DARK_LEVEL).mean()) if v.size else None})
    return out


def table_miss_mask(pose, width: int, height: int, fov_x_deg: float,
                    half: tuple[float, float] = TABLE_HALF) -> np.ndarray:
    """True where the pinhole ray of a pixel of `pose` does not land on the table top (z = 0,
    |x| < half[0], |y| < half[1]): it goes up, or lands beyond the table's edge."""
    from glowsim.scene.views import Intrinsics

    fx = Intrinsics(width, height, fov_x_deg).fx
    u, v = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)
    # Mitsuba's camera frame (ViewPose.look_at_matrix): +x left, +y up, +z forward
    d_cam = np.stack([-(u - width / 2) / fx, -(v - height / 2) / fx, np.ones_like(u)], -1)
    m = pose.look_at_matrix()
    d = d_cam @ m[:3, :3].T
    o = m[:3, 3]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = -o[2] / d[..., 2]
    x, y = o[0] + t * d[..., 0], o[1] + t * d[..., 1]
    on = (t > 0) & (np.abs(x) < half[0]) & (np.abs(y) < half[1])
    return ~on


def read_real(folder: Path, what: str) -> list[np.ndarray]:
    """The JPEG captures in `folder`; a one-line exit that names the folder when there are none."""
    try:
        return load_captures(folder)
    except SensorInputError:
        sys.exit(f"dark_pixels: no JPEG captures in {folder}; {what}")


def real_dark(captures: list[np.ndarray]) -> tuple[np.ndarray, list[float]]:
    """The mean dark map of the captures and each one's dark fraction."""
    acc, fr = None, []
    for img in captures:
        d = luma(img) < DARK_LEVEL
        acc = d.astype(np.float64) if acc is None else acc + d
        fr.append(float(d.mean()))
    return acc / len(captures), fr


def quartiles(x) -> list[float]:
    return [float(v) for v in np.percentile(np.asarray(x), [25, 50, 75, 90])]


def write_scaled_renders(src: Path, dst: Path, factor: float, fov_x_deg: float) -> list[float]:
    """A copy of the render folder `src` with each view's off-table pixels scaled by `factor`
    (manifest hashes updated); the off-table fraction of each view."""
    from glowsim.imageio import read_exr, write_exr
    from glowsim.scene.views import ViewPose

    if dst.exists():
        sys.exit(f"dark_pixels: {dst} exists; pass a new folder to --write-renders")
    shutil.copytree(src, dst)
    man = json.loads((dst / "manifest.json").read_text())
    fr = []
    for vd in sorted(dst.glob("view_*")):
        pose = ViewPose.from_dict(json.loads((vd / "meta.json").read_text())["pose"])
        img = read_exr(vd / "hdr.exr")
        off = table_miss_mask(pose, img.shape[1], img.shape[0], fov_x_deg)
        img[off] *= factor
        write_exr(vd / "hdr.exr", img)
        man["sha256"][f"{vd.name}/hdr.exr"] = sha256_file(vd / "hdr.exr")
        fr.append(float(off.mean()))
    write_json_atomic(dst / "manifest.json", man)
    return fr


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--reference", type=Path, default=default_root() / CONDITIONS["auto"],
                    help="the real auto captures")
    ap.add_argument("--protocol", default="paper")
    ap.add_argument("--bench", type=Path, help="a bench run folder of the protocol: its images/auto frames")
    ap.add_argument("--map", type=Path, help="write the real dark map beside the simulated off-table map (PNG)")
    ap.add_argument("--json", type=Path)
    ap.add_argument("--floor-factor", type=float, help="with --write-renders: scale the off-table radiance")
    ap.add_argument("--write-renders", type=Path)
    args = ap.parse_args(argv)
    if (args.floor_factor is None) != (args.write_renders is None):
        sys.exit("dark_pixels: --floor-factor and --write-renders go together")
    if args.floor_factor is not None and args.floor_factor < 0:
        sys.exit(f"dark_pixels: --floor-factor {args.floor_factor:g} must be >= 0")

    from glowsim.bench.protocol import load_protocol
    from glowsim.bench.renders import protocol_poses
    from glowsim.scene.views import D435_FOV_X_DEG

    proto = load_protocol(args.protocol)
    w, h = proto.render.resolution
    if args.write_renders is not None:
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from calibrate import protocol_renders

        fr = write_scaled_renders(Path(protocol_renders(args.protocol)), args.write_renders,
                                  args.floor_factor, D435_FOV_X_DEG)
        print(f"wrote {len(fr)} views to {args.write_renders}: off-table radiance x {args.floor_factor:g} "
              f"(off-table fraction median {np.median(fr):.3f})")
        return 0

    real_auto = read_real(args.reference, "pass the auto captures' folder with --reference")
    dark_mean, real_fr = real_dark(real_auto)
    poses = protocol_poses(proto)
    masks = [table_miss_mask(p, w, h, D435_FOV_X_DEG) for p in poses]
    miss_mean = np.mean(masks, axis=0)
    out = {"real_auto": {"images": len(real_fr), "dark_quartiles_p25_p50_p75_p90": quartiles(real_fr),
                         "bands": band_shares(dark_mean)},
           "simulated_views": {"protocol": args.protocol, "views": len(poses), "table_half_m": TABLE_HALF,
                               "off_table_quartiles_p25_p50_p75_p90": quartiles([m.mean() for m in masks]),
                               "bands": band_shares(miss_mean)},
           "map_correlation": float(np.corrcoef(dark_mean.ravel(), miss_mean.ravel())[0, 1])}
    if args.bench is not None:
        from PIL import Image

        off_y, on_y, dark = [], [], []
        for i, m in enumerate(masks):
            f = args.bench / "images" / "auto" / f"view_{i:03d}.png"
            if not f.is_file():
                sys.exit(f"dark_pixels: {f} missing; pass a bench run folder of --protocol {args.protocol} "
                         "that ran the auto strategy")
            y = luma(np.asarray(Image.open(f).convert("RGB")))
            dark.append(float((y < DARK_LEVEL).mean()))
            if m.mean() > 0.05:
                off_y.append(float(np.median(y[m])))
                on_y.append(float(np.median(y[~m])))
        out["simulated_auto"] = {"bench": str(args.bench), "dark_median": float(np.median(dark)),
                                 "views_with_5pct_off_table": len(off_y),
                                 "off_table_median_y": float(np.median(off_y)) if off_y else None,
                                 "on_table_median_y": float(np.median(on_y)) if on_y else None}
        # the fall-off from the lamp, real against simulated (JPEG-95 as the captures), both conditions
        out["by_lamp_distance"] = {}
        for cond in ("default", "auto"):
            frames = [args.bench / "images" / cond / f"view_{i:03d}.png" for i in range(len(masks))]
            if not all(f.is_file() for f in frames):
                continue
            real = (real_auto if cond == "auto" else      # the default captures sit beside --reference
                    read_real(args.reference.parent / CONDITIONS[cond],
                              "put the default captures' folder beside --reference's"))
            sim = (jpeg_round_trip(np.asarray(Image.open(f).convert("RGB"))) for f in frames)
            out["by_lamp_distance"][cond] = {"real": lamp_distance_quantiles(real),
                                             "simulated": lamp_distance_quantiles(sim)}
    print(json.dumps(out, indent=1))
    if args.map is not None:
        from PIL import Image

        pair = np.concatenate([dark_mean, np.full((h, 8), 0.5), miss_mean], axis=1)
        Image.fromarray((np.clip(pair * 4, 0, 1) * 255).astype(np.uint8)).save(args.map)
    if args.json is not None:
        write_json_atomic(args.json, out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
