"""The benchmark scene's light, re-mixed with the camera held: can the lamp's, the room's and the
floor's shares of it meet every calibration bar at once?

A render is linear in its emitters and, for the pixels that see it, in the floor's reflectance:
with the `paper` views rendered once with the lamp on (the bench's renders) and once with it off
(`--work`, rendered if missing), each view splits into four parts, the lamp's light and the
room's, on the table and beyond it (the rays that miss the benchmark table's top,
`dark_pixels.table_miss_mask`: the floor and the room). A point LAMP,ROOM,FLOOR multiplies the
lamp's radiance, the room's (the ceiling patch) and the light of the pixels beyond the table (the
floor's reflectance, for what the camera sees of it) by those factors; 1,1,1 is the scene as it
ships. Every point is captured through the `d435` preset as it ships (its glare, vignetting and
tone curve held: the data set and the detector trained through it stay valid) at the default
options and after the auto modes converge, and measured as `calibrate.py` measures (JPEG-95
encoded), with the luma quantiles beyond 320 px from the lamp (`dark_pixels.lamp_distance_quantiles`).

    python benchmarks/calibration/room_light_scan.py --point 1,1,1 --point 1.1,0.7,0 --json out/room_light_scan.json

`--sensor optics.FIELD=V` changes one of the glare's shares or shapes (`RELEASABLE`): an
exploration of the joint refit, not a camera the shipped networks were trained through. `--fit N`
fits, by at most N evaluations of bounded Nelder-Mead from the first point, the lamp's, the room's
and the floor's factors and the glare's two shares (their shapes as given), on the loss of
`calibrate.py --fit-auto 1 --fit-structure 1 --fit-vignetting` (both conditions, the border's dark
fraction included) plus `BAND_WEIGHT` on each luma quantile p10 / p50 / p90 of the two outer bands
of distance from the lamp (`dark_pixels.LAMP_BANDS_PX`) in both conditions: the make-up of the
light at the border, which the global statistics cannot see. The fit's result is a candidate camera
and scene, measured; nothing is written into the preset or the scene.

    python benchmarks/calibration/room_light_scan.py --views 24 --sensor optics.glare_exponent=4 \
        --sensor optics.halo_exponent=8 --point 1,0.7,0.2 --fit 60 --json out/room_light_fit.json
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
sys.path.insert(0, str(Path(__file__).resolve().parent))
import calibrate as cal  # noqa: E402
import dark_pixels as dp  # noqa: E402
from glowsim.io import write_json_atomic  # noqa: E402
from glowsim.sensor.errors import SensorInputError  # noqa: E402
from glowsim.sensor.presets import parse_change, preset  # noqa: E402
from glowsim.sensor.stats import jpeg_round_trip  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
#: The camera constants `--sensor` may change: the glare's two shares (mixed per point) and shapes
#: (the views are split through them).
SHARES = ("optics.halo_fraction", "optics.glare_fraction")
SHAPES = ("optics.glare_exponent", "optics.halo_exponent", "optics.halo_px")
RELEASABLE = SHARES + SHAPES
#: `--fit`: the weight of each band quantile's squared log-error in the loss.
BAND_WEIGHT = 0.5
#: `--fit`: the floor's factor's upper bound (the scene's floor, reflectance 0.2, is 1).
FLOOR_MAX = 2.0
#: The statistics the scan prints for each condition (calibrate.py's names).
SHOWN = ("mean_y", "frac_clipped", "frac_dark", "frac_dark_outer", "edges", "far_p50", "far_p90")


def parse_point(text: str) -> tuple[float, float, float]:
    """``LAMP,ROOM,FLOOR`` as three factors ≥ 0; a one-line exit otherwise."""
    try:
        vals = tuple(float(v) for v in text.split(","))
    except ValueError:
        vals = ()
    if len(vals) != 3 or min(vals) < 0:
        sys.exit(f"room_light_scan: --point {text!r}: write three factors ≥ 0, LAMP,ROOM,FLOOR (e.g. 1,1,1)")
    return vals


def split_parts(views: int, work: Path, optics=None):
    """The first `views` `paper` views split into (on the table, beyond it), each a calibrate.View
    of the lamp's and the room's light; the lamp's unit radiance."""
    from glowsim.scene.views import D435_FOV_X_DEG, ViewPose

    lit = cal.protocol_renders("paper")
    dark = cal.paper_view_renders(cal.SCENE, work, views, {"lamp_radiance": 0})
    hdrs, metas = cal.load_hdrs(lit, views)
    ambs, _ = cal.load_hdrs(dark, views)
    lamp0 = cal.render_lamp_scale(metas)
    focal = cal.focal_lengths(metas, hdrs)
    masks = [dp.table_miss_mask(ViewPose.from_dict(json.loads((vd / "meta.json").read_text())["pose"]),
                                h.shape[1], h.shape[0], D435_FOV_X_DEG)
             for vd, h in zip(sorted(lit.glob("view_*"))[:views], hdrs)]
    d = preset("d435").optics if optics is None else optics
    halo = cal.preset_halo(d)

    def part(beyond: bool):
        sel = [(m == beyond)[..., None] for m in masks]
        return cal.split_views([x * s for x, s in zip(hdrs, sel)], [x * s for x, s in zip(ambs, sel)],
                               lamp0, focal, d.glare_exponent, d.glare_core_px, halo)

    return part(False), part(True), lamp0, float(np.median([m.mean() for m in masks]))


def mixed(on, off, floor: float):
    """Each view with the light beyond the table times `floor` (convolutions are linear)."""
    def add(a, b):
        return None if a is None else a + floor * b
    return [cal.View(add(a.core_a, b.core_a), add(a.tail_a, b.tail_a), add(a.core_b, b.core_b),
                     add(a.tail_b, b.tail_b), a.focal_px, add(a.halo_a, b.halo_a), add(a.halo_b, b.halo_b))
            for a, b in zip(on, off)]


def band_quantiles(images) -> list[list[float]]:
    """Luma p10 / p50 / p90 of each of the two outer bands of distance from the blown-out region
    (`dark_pixels.LAMP_BANDS_PX`: 240-320 px and beyond), pooled over the frames; the last is
    what the scan reports as "beyond 320 px"."""
    out = []
    for q in dp.lamp_distance_quantiles(images, bands=dp.LAMP_BANDS_PX[-2:], quantiles=(10, 50, 90)):
        lq = q["luma_quantiles"]
        out.append([lq[k] for k in ("10", "50", "90")] if lq else [float("nan")] * 3)
    return out


def fit_loss(sim: dict, sim_auto: dict, ref: dict, ref_auto: dict, bands: list, real_bands: list) -> float:
    """`calibrate.loss_of` of both conditions (structure weight 1, the border's dark fraction in)
    plus `BAND_WEIGHT` times each band quantile's squared log-error (`calibrate._log_err2`; a band
    no frame reaches counts nothing)."""
    err = cal.loss_of(sim, ref, 0.0, True, 1.0) + cal.loss_of(sim_auto, ref_auto, 0.0, True, 1.0)
    for cond, real_cond in zip(bands, real_bands):
        for band, real_band in zip(cond, real_cond):
            err += BAND_WEIGHT * sum(cal._log_err2(max(a, 1.0), b) for a, b in zip(band, real_band)
                                     if np.isfinite(a) and np.isfinite(b))
    return float(err)


def fit(evaluate, start, shares: dict, max_evals: int) -> dict:
    """Bounded Nelder-Mead on (log lamp, log room, floor, η, η_h) from `start` and `shares`; the
    best evaluated row, with the evaluations' count."""
    from scipy.optimize import minimize

    best: dict = {}

    def loss(z):
        point = (math.exp(z[0]), math.exp(z[1]), min(max(z[2], 0.0), FLOOR_MAX))
        row = evaluate(point, {"glare_fraction": min(max(z[3], 0.0), 1.0),
                               "halo_fraction": min(max(z[4], 0.0), 1.0)})
        if not best or row["loss"] < best["loss"]:
            best.clear()
            best.update(row)
        return row["loss"]

    z0 = [math.log(max(start[0], 1e-3)), math.log(max(start[1], 1e-3)), start[2],
          shares["glare_fraction"], shares["halo_fraction"]]
    steps = [0.2, 0.4, 0.3 if start[2] < 0.5 else -0.3, 0.04, 0.06]
    simplex = np.vstack([z0] + [np.asarray(z0) + np.eye(5)[i] * steps[i] for i in range(5)])
    res = minimize(loss, z0, method="Nelder-Mead",
                   bounds=[(-1.5, 1.5), (-3.0, 2.5), (0.0, FLOOR_MAX), (0.0, 0.5), (0.0, 0.5)],
                   options={"maxfev": max_evals, "xatol": 1e-3, "fatol": 1e-4, "initial_simplex": simplex})
    best["evaluations"] = int(res.nfev)
    return best


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--point", action="append", default=[], metavar="LAMP,ROOM,FLOOR",
                    help="factors on the lamp's, the room's and the floor's light (repeatable)")
    ap.add_argument("--views", type=int, default=83, help="`paper` views (default: all 83)")
    ap.add_argument("--work", type=Path, default=REPO / "out" / "paper_ambient",
                    help="the views rendered with the lamp off (rendered here if missing)")
    ap.add_argument("--reference", type=Path, default=cal.REFERENCE)
    ap.add_argument("--sensor", action="append", default=[], metavar="optics.FIELD=VALUE",
                    help="change one of the glare's shares or shapes: " + ", ".join(RELEASABLE) + " (repeatable)")
    ap.add_argument("--fit", type=int, default=None, metavar="N",
                    help="fit the three factors and the glare's two shares from the first point, "
                         "at most N evaluations")
    ap.add_argument("--figure", type=Path, default=None,
                    help="real beside simulated frames of the last point (with --fit: the best) as PNG")
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    points = [parse_point(p) for p in args.point] or [(1.0, 1.0, 1.0)]
    try:
        changes = dict(parse_change(t) for t in args.sensor)
    except SensorInputError as exc:
        sys.exit(f"room_light_scan: --sensor {exc}")
    for key, value in changes.items():
        if key not in RELEASABLE:
            sys.exit(f"room_light_scan: --sensor {key}: only {', '.join(RELEASABLE)} may be changed")
        if key in SHARES and not 0.0 <= value <= 1.0:
            sys.exit(f"room_light_scan: --sensor {key}={value:g}: a share, give a value between 0 and 1")
        if key in SHAPES and value <= 0:
            sys.exit(f"room_light_scan: --sensor {key}={value:g}: a shape, give a positive value")
    if args.fit is not None and args.fit < 1:
        sys.exit(f"room_light_scan: --fit {args.fit}: give the most evaluations, at least 1 (e.g. --fit 60)")
    if args.views < 1:
        sys.exit(f"room_light_scan: --views {args.views}: give at least 1 view")
    real, real_auto = cal.reference_images(args.reference), cal.reference_images(args.reference.parent / cal.AUTO_REFERENCE.name)
    ref, ref_auto = cal.measure(real), cal.measure(real_auto)
    t0 = time.perf_counter()
    optics = preset("d435").replace(**{k: v for k, v in changes.items() if k in SHAPES}).optics
    on, off, lamp0, beyond_share = split_parts(args.views, args.work, optics)
    base = dict(cal.preset_constants(lamp0), glare_fraction=optics.glare_fraction,
                halo_fraction=optics.halo_fraction, glare_tint=tuple(optics.glare_tint))
    base.update({k.split(".", 1)[1]: float(v) for k, v in changes.items() if k in SHARES})
    real_q = [band_quantiles(real), band_quantiles(real_auto)]
    rows = [{"point": "real", "default": {k: ref[k] for k in SHOWN}, "auto": {k: ref_auto[k] for k in SHOWN},
             "beyond_320px": [q[-1] for q in real_q]}]

    def evaluate(point, shares) -> dict:
        lamp, room, floor = point
        c = dict(base, lamp_radiance=lamp0 * lamp, ambient_scale=room, **shares)
        views = mixed(on, off, floor)
        imgs, auto_imgs = cal.simulate(views, c), cal.simulate(views, c, auto=True)
        sim, sim_auto = cal.measure(imgs, jpeg=True), cal.measure(auto_imgs, jpeg=True)
        enc = [[jpeg_round_trip(x) for x in imgs], [jpeg_round_trip(x) for x in auto_imgs]]
        table = cal.comparison(ref, sim, ref_auto, sim_auto)
        bands = [band_quantiles(e) for e in enc]
        loss = fit_loss(sim, sim_auto, ref, ref_auto, bands, real_q)
        row = {"point": [float(v) for v in point], "shares": {k: float(c[k]) for k in ("glare_fraction", "halo_fraction")},
               "loss": loss, "default": {k: sim[k] for k in SHOWN}, "auto": {k: sim_auto[k] for k in SHOWN},
               "beyond_320px": [q[-1] for q in bands],
               "missed": [f"{r['condition']} {r['statistic']}" for r in table if r["bar"] and not r["ok"]],
               "table": table, "_frames": (imgs, auto_imgs)}
        print(json.dumps({k: v for k, v in row.items() if k not in ("table", "_frames")}), flush=True)
        return row

    if args.fit is None:
        rows += [evaluate(pt, {}) for pt in points]
    else:
        rows.append(fit(evaluate, points[0], {"glare_fraction": base["glare_fraction"],
                                              "halo_fraction": base["halo_fraction"]}, args.fit))
    print("| lamp, room, floor | condition | " + " | ".join(SHOWN) + " | p10 / p50 / p90 beyond 320 px | bars missed |")
    print("|---|---|" + "---|" * (len(SHOWN) + 2))
    for r in rows:
        for k, cond in enumerate(("default", "auto")):
            name = r["point"] if isinstance(r["point"], str) else ", ".join(f"{v:.3g}" for v in r["point"])
            if "shares" in r and (args.fit is not None or changes):
                name += f" (η {r['shares']['glare_fraction']:.3f}, η_h {r['shares']['halo_fraction']:.3f})"
            missed = "" if "missed" not in r else ", ".join(m for m in r["missed"] if m.startswith(cond)) or "none"
            print(f"| {name} | {cond} | " + " | ".join(f"{r[cond][s]:.3g}" for s in SHOWN)
                  + " | " + " / ".join(f"{v:.0f}" for v in r["beyond_320px"][k]) + f" | {missed} |")
    print(f"({args.views} views, {beyond_share:.3f} of the median view beyond the table; {time.perf_counter() - t0:.0f} s)")
    if args.figure:                 # real beside simulated, the last point (the fit's best), as calibrate's
        imgs, auto_imgs = rows[-1]["_frames"]
        cal.figure({"real D435, default options": real, "glowsim, default options": imgs,
                    "real D435, auto-exposure + auto white balance": real_auto,
                    "glowsim, auto-exposure + auto white balance": auto_imgs}, args.figure)
    if args.json:
        write_json_atomic(args.json, {"views": args.views, "sensor_changes": args.sensor, "fit": args.fit,
                                      "rows": [{k: v for k, v in r.items() if k != "_frames"} for r in rows],
                                      "command": "python " + " ".join(sys.argv)})
    return 0


if __name__ == "__main__":
    sys.exit(main())
