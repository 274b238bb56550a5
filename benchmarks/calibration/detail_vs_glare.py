"""How much of the scene shows through the glare, as the glare fraction varies (docs/sensor-model.md,
"What still disagrees").

    python benchmarks/calibration/detail_vs_glare.py --render out/calibration/lit_scene \
        --ambient-render out/calibration/ambient [--views 12] [--eta 0.46 0.2 0.05]

Re-runs the sensor on the calibration views with the calibrated constants (the preset, the scene's
lamp) and only the glare fraction η changed, and prints the default-option statistics against the
real captures': `detail` (visible structure through the veil) reaches the real value only at an η
at which the frame is far too dark and its halo far too weak. The renders are those of
`calibrate.py --render-views 24 --spp 16 --seed 2024 --work out/calibration --no-fit`.

    python benchmarks/calibration/detail_vs_glare.py --render ... --ambient-render ... --jpeg 95

also measures the preset's default and auto frames after a JPEG round trip at quality Q with
4:2:0 chroma, as the real files were saved (their quantisation tables are libjpeg's at 95).

    python benchmarks/calibration/detail_vs_glare.py --render ... --ambient-render ... --where

splits detail by distance from the blown-out region (bands `WHERE_PX`), real against the preset's
frames, default and auto: where the simulated frames lack structure; with `--dark-radius`, the dark
fraction (Y < 25) by distance from the frame's centre (`RADIUS_BINS`): where they lack light.
"""
from __future__ import annotations

import argparse
import io
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import calibrate as C  # noqa: E402
from glowsim.sensor.stats import RADIUS_BINS  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--render", type=Path, required=True, help="the calibration views, the scene's lamp on")
    ap.add_argument("--ambient-render", type=Path, required=True, help="the same views, lamp off")
    ap.add_argument("--views", type=int, default=12)
    ap.add_argument("--eta", type=float, nargs="+", default=[0.46, 0.3, 0.2, 0.1, 0.05])
    ap.add_argument("--where", action="store_true",
                    help="instead: detail by distance from the blown-out region, real and preset")
    ap.add_argument("--dark-radius", action="store_true",
                    help="instead: the dark fraction by distance from the frame centre, real and preset")
    ap.add_argument("--no-vignetting", action="store_true",
                    help="the simulated frames without the lens's vignetting (an ablation)")
    ap.add_argument("--jpeg", type=int, default=None, metavar="Q",
                    help="instead: detail of the preset's frames before and after JPEG at quality Q")
    args = ap.parse_args()
    for p in (args.render, args.ambient_render):
        if not p.is_dir():
            sys.exit(f"detail_vs_glare: no render folder {p}; render it with calibrate.py (see --help)")
    ref = C.measure(C.reference_images(C.REFERENCE))
    hdrs, metas = C.load_hdrs(args.render, args.views)
    ambients = C.load_hdrs(args.ambient_render, args.views)[0]
    focal = C.focal_lengths(metas, hdrs)
    d = C.preset("d435")
    views = C.split_views(hdrs, ambients, 1.0, focal, d.optics.glare_exponent, d.optics.glare_core_px)
    base = dict(C.preset_constants(),
                vignetting_exponent=0.0 if args.no_vignetting else d.optics.vignetting_exponent)
    the_preset = dict(base, glare_fraction=d.optics.glare_fraction)
    if args.jpeg:
        jpeg_detail(views, the_preset, args.jpeg)
        return
    if args.where:
        detail_where(views, the_preset)
        return
    if args.dark_radius:
        dark_by_radius(views, the_preset)
        return
    print(f"{len(hdrs)} views; the preset: eta {d.optics.glare_fraction:.3f}, beta {d.optics.glare_exponent}, "
          f"core {d.optics.glare_core_px} px")
    print("| glare fraction | detail | mean Y | blown out | dark | halo rings (median luma) |")
    print("|---|---|---|---|---|---|")
    print(f"| real | {ref['detail']:.2f} | {ref['mean_y']:.1f} | {ref['frac_clipped']:.3f} | "
          f"{ref['frac_dark']:.3f} | {[round(h) for h in ref['halo']]} |")
    for eta in args.eta:
        s = C.stats_of(views, dict(base, glare_fraction=eta))
        print(f"| {eta:.2f} | {s['detail']:.2f} | {s['mean_y']:.1f} | {s['frac_clipped']:.3f} | "
              f"{s['frac_dark']:.3f} | {[round(h) for h in s['halo']]} |", flush=True)


WHERE_PX = ((0.0, 32.0), (32.0, 128.0), (128.0, float("inf")))   # from the blown-out region


def where_profile(img) -> list[float] | None:
    """Per band of distance from the blown-out region: detail (band-passed luma's standard
    deviation, as `glowsim.sensor.stats.detail`) over its mid-tone pixels and their share of the
    frame; then the median luma of every pixel beyond the last band's start. None without a
    blown-out region."""
    import numpy as np

    from glowsim.sensor.stats import band_passed, distance_from_blown, luma, mid_tones

    x = np.asarray(img).astype(np.float64)
    dist = distance_from_blown(x)
    if dist is None:
        return None
    y = luma(x)
    band = band_passed(y)
    mid = mid_tones(x, y)
    out = []
    for lo, hi in WHERE_PX:
        m = mid & (dist > lo) & (dist <= hi)
        out += [float(band[m].std()) if m.sum() > 200 else float("nan"), float(m.mean())]
    return out + [float(np.median(y[dist > WHERE_PX[-1][0]]))]


def detail_where(views, constants: dict) -> None:
    import numpy as np

    def row(name: str, imgs) -> None:
        a = np.array([p for p in (where_profile(np.asarray(im)) for im in imgs) if p is not None])
        med = np.nanmedian(a, 0)
        cells = [f"{med[2 * k]:.2f} ({med[2 * k + 1]:.2f})" for k in range(len(WHERE_PX))]
        print(f"| {name} | {len(a)} | " + " | ".join(cells) + f" | {med[-1]:.1f} |", flush=True)

    heads = [f"{lo:.0f}–{hi:.0f} px" if hi < float("inf") else f"> {lo:.0f} px" for lo, hi in WHERE_PX]
    print("detail (and the band's share of the frame, mid-tone pixels) by distance from the blown-out region")
    print("| frames | n | " + " | ".join(heads) + f" | median Y beyond {WHERE_PX[-1][0]:.0f} px |")
    print("|---|---|" + "---|" * len(WHERE_PX) + "---|")
    row("real, default options", C.reference_images(C.REFERENCE))
    row("glowsim, default options", C.simulate(views, constants))
    row("real, auto", C.reference_images(C.AUTO_REFERENCE))
    row("glowsim, auto", C.simulate(views, constants, auto=True))




def dark_by_radius(views, constants: dict) -> None:
    """Median over frames of the dark fraction in each ring of `RADIUS_BINS`, real and preset."""
    import numpy as np

    from glowsim.sensor.stats import dark_by_radius as rings

    def row(name: str, imgs) -> None:
        per = [rings(im) + rings(im, (0.0, 1.0)) for im in imgs]     # the rings, the whole frame
        med = np.median(np.array(per), 0)
        print(f"| {name} | {len(per)} | " + " | ".join(f"{v:.3f}" for v in med) + " |", flush=True)

    heads = [f"{lo:g}–{hi:g}" for lo, hi in zip(RADIUS_BINS[:-1], RADIUS_BINS[1:])]
    print("dark fraction (Y < 25) by distance from the frame centre (1: the corner)")
    print("| frames | n | " + " | ".join(heads) + " | whole frame |")
    print("|---|---|" + "---|" * len(heads) + "---|")
    row("real, default options", C.reference_images(C.REFERENCE))
    row("glowsim, default options", C.simulate(views, constants))
    row("real, auto", C.reference_images(C.AUTO_REFERENCE))
    row("glowsim, auto", C.simulate(views, constants, auto=True))


def jpeg_detail(views, constants: dict, quality: int) -> None:
    """Median detail of the default and auto frames as captured and after a JPEG round trip."""
    import numpy as np
    from PIL import Image

    from glowsim.sensor.stats import detail

    def round_trip(img: np.ndarray) -> np.ndarray:
        buf = io.BytesIO()
        Image.fromarray(img.astype(np.uint8)).save(buf, "JPEG", quality=quality, subsampling=2)
        buf.seek(0)
        return np.asarray(Image.open(buf)).astype(np.float64)

    print(f"| {len(views)} views | detail as captured | after JPEG quality {quality}, 4:2:0 |")
    print("|---|---|---|")
    for auto in (False, True):
        imgs = [np.asarray(im) for im in C.simulate(views, constants, auto=auto)]
        raw = float(np.median([detail(im) for im in imgs]))
        jpg = float(np.median([detail(round_trip(im)) for im in imgs]))
        print(f"| {'auto' if auto else 'default'} | {raw:.2f} | {jpg:.2f} |", flush=True)


if __name__ == "__main__":
    main()
