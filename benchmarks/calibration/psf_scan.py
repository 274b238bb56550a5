"""At equal brightness, what the glare's shape does to the frame: a scan over point-spread functions.

    python benchmarks/calibration/psf_scan.py [--views 40] [--json out/psf_scan.json]
    python benchmarks/calibration/psf_scan.py --shape 3,10,0.477 --shape 4,10,0.3 \
        --shape 3,10,0.2,0.15,100,8 --shape 3,10,0.05,0.2,150,5@3 [--renders DIR] [--ambient-renders DIR]

Each `--shape` is `β,r0,η[,η_h,r_h,β_h][@S]`: the near tail T(r; r0, β) with share η and,
optionally, the wide halo T(r; r_h, β_h) with share η_h (glowsim.sensor.optics.psf_kernel; lengths
in pixels at 640 wide); `@S` also scales the room's light (the scene's `ambient`) by S against the
lamp's, from the same views rendered with the lamp off (`--ambient-renders DIR`; rendered into
`--work` when not given). Each row also gives the veil's share of the far field: of the light on
the pixels more than 80 px from the blown-out region (default options), the part the glare put
there (the sensor-plane irradiance minus its core-only image; median over pixels, then frames). For each shape the radiometric constant K is solved (bisection on log K) so that the
default-option frames' median mean Y equals the real captures' (79.6), everything else the shipped
`d435` preset's; then the default and the auto condition (auto-exposure and auto white balance
converged, as the calibration runs them) are measured on the first `--views` views of the `paper`
protocol (the bench's renders, rendered if missing), each frame JPEG-95 encoded, and set against
the real captures. The first row is the shipped preset as it is (its own K).

This is an ablation, not a fit: it asks which bars a shape can reach at the real brightness, so
that the component a miss belongs to can be named (docs/sensor-model.md, "What still disagrees").
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

COLUMNS = (("mean_y", "mean Y"), ("frac_clipped", "blown out"), ("frac_dark", "dark"),
           ("frac_dark_outer", "dark beyond 0.75"), ("edges", "`edges`"), ("far_p50", "`far_p50`"),
           ("far_p90", "`far_p90`"))
BARS = {"mean_y": 0.2, "frac_clipped": 0.2, "frac_dark": 0.2, "edges": 0.3, "far_p50": 0.3,
        "far_p90": 0.3}                     # relative tolerances of the calibration's bars
DEFAULT_SHAPES = ("3,10,0.477", "4,10,0.477", "4,10,0.3", "3,10,0.3,0.15,100,8",
                  "4,10,0.3,0.15,100,8", "4,10,0.2,0.2,120,10")
MEAN_Y_TOL = 0.5                            # code values: the bisection's stop
EXTRA = (("lamp_length", "length px"), ("lamp_width", "width px"))   # recorded, and in the log lines


def parse_shape(text: str) -> dict[str, float]:
    """`β,r0,η[,η_h,r_h,β_h][@S]` → constants (`ambient_scale` S only where `@S` is written); a
    malformed one is a one-line error."""
    body, at, room = text.partition("@")
    try:
        v = [float(t) for t in body.split(",")]
        scale = float(room) if at else None
    except ValueError:
        sys.exit(f"psf_scan: --shape {text!r} is not numbers; write beta,r0,eta[,eta_h,r_h,beta_h][@room]")
    if scale is not None and not (math.isfinite(scale) and scale > 0):
        sys.exit(f"psf_scan: --shape {text!r}: the room's scale after @ must be a positive number")
    if len(v) not in (3, 6) or any(x < 0 for x in v) or (v[0] <= 0 or v[1] <= 0):
        sys.exit(f"psf_scan: --shape {text!r}: write beta,r0,eta or beta,r0,eta,eta_h,r_h,beta_h "
                 "(positive exponents and radii, shares ≥ 0)")
    c = {"glare_exponent": v[0], "glare_core_px": v[1], "glare_fraction": v[2], "halo_fraction": 0.0}
    if len(v) == 6:
        c.update(halo_fraction=v[3], halo_px=v[4], halo_exponent=v[5])
    if c["glare_fraction"] + c["halo_fraction"] > 1.0:
        sys.exit(f"psf_scan: --shape {text!r}: eta + eta_h must be at most 1")
    if scale is not None:
        c["ambient_scale"] = scale
    return c


def far_veil_share(views, c: dict, frames, far_px: float = 80.0) -> float:
    """The glare's share of the far field's light: per frame, over the pixels more than `far_px`
    from its blown-out region, the median of (irradiance − its core-only image) / irradiance in the
    green raw channel (`calibrate.glared_irradiance`, before vignetting, which scales both alike);
    the median over frames. NaN when no frame has such pixels."""
    import numpy as np
    from scipy import ndimage

    import calibrate as cal
    from glowsim.sensor.stats import blown_out

    shares = []
    for v, f in zip(views, frames):
        irr, core = (x[1].numpy() for x in cal.glared_irradiance(v, c))
        ok = (ndimage.distance_transform_edt(~blown_out(f)) > far_px) & (irr > 0)
        if ok.any():
            shares.append(float(np.median((irr[ok] - core[ok]) / irr[ok])))
    return float(np.median(shares)) if shares else float("nan")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--views", type=int, default=40, help="the first N views of `paper`")
    ap.add_argument("--shape", action="append", default=None,
                    help="beta,r0,eta[,eta_h,r_h,beta_h] (repeatable; default: a set of six)")
    ap.add_argument("--renders", type=Path, default=None,
                    help="scan these renders instead of the `paper` protocol's (e.g. a scene "
                         "variant's, blown_sources.py --work)")
    ap.add_argument("--ambient-renders", type=Path, default=None,
                    help="the same views rendered with the lamp off (lamp_radiance 0), for shapes "
                         "with @S; rendered into --work when not given")
    ap.add_argument("--work", type=Path, default=Path("out") / "psf_scan",
                    help="where the lamp-off renders go when they are needed and not given")
    ap.add_argument("--json", type=Path, default=None, help="write the rows here")
    ap.add_argument("--at-shipped-k", action="store_true",
                    help="keep the shipped radiometric constant instead of solving K for the real "
                         "mean Y (what the glare alone adds, e.g. --shape 3,10,0 for none)")
    args = ap.parse_args()
    shapes = [(text, parse_shape(text)) for text in (args.shape or DEFAULT_SHAPES)]
    if args.views < 1:
        sys.exit("psf_scan: --views must be at least 1")
    if args.renders is not None and not args.renders.is_dir():
        sys.exit(f"psf_scan: --renders {args.renders} is not a folder; give a render folder (view_*/hdr.exr)")
    if args.ambient_renders is not None and not args.ambient_renders.is_dir():
        sys.exit(f"psf_scan: --ambient-renders {args.ambient_renders} is not a folder; give the "
                 "views' lamp-off render folder (view_*/hdr.exr), or leave it out to render it")
    rooms = any("ambient_scale" in s for _, s in shapes)
    if rooms and args.renders is not None and args.ambient_renders is None:
        sys.exit("psf_scan: a shape with @S on --renders needs --ambient-renders: the same views "
                 "rendered with the lamp off")

    import calibrate as cal
    from glowsim.io import write_json_atomic
    from glowsim.sensor.presets import preset
    from glowsim.sensor.reference import load_captures

    t0 = time.perf_counter()
    ref = cal.measure(load_captures("default"))
    ref_auto = cal.measure(load_captures("auto"))
    hdrs, metas = cal.load_hdrs(args.renders or cal.protocol_renders("paper"), args.views)
    focal = cal.focal_lengths(metas, hdrs)
    ambients = None
    if rooms:
        ambients = cal.load_hdrs(args.ambient_renders or cal.paper_view_renders(
            cal.SCENE, args.work / "ambient", len(hdrs), {"lamp_radiance": 0}), len(hdrs))[0]
        if len(ambients) != len(hdrs):
            sys.exit(f"psf_scan: {len(ambients)} lamp-off views for {len(hdrs)} views; render the same views")
    d = preset("d435")
    base = cal.preset_constants()
    shipped = {"glare_exponent": d.optics.glare_exponent, "glare_core_px": d.optics.glare_core_px,
               "glare_fraction": d.optics.glare_fraction, "halo_fraction": d.optics.halo_fraction,
               "halo_px": d.optics.halo_px, "halo_exponent": d.optics.halo_exponent}
    rows = [{"shape": "shipped", **shipped, **measure_shape(cal, hdrs, focal, {**base, **shipped},
                                                            solve=None, ambients=ambients)}]
    print(row_text(rows[-1], ref, ref_auto), flush=True)
    for text, s in shapes:
        rows.append({"shape": text, **s,
                     **measure_shape(cal, hdrs, focal, {**base, **s},
                                     solve=None if args.at_shipped_k else ref["mean_y"],
                                     ambients=ambients)})
        print(row_text(rows[-1], ref, ref_auto), flush=True)
    print()
    print(markdown(rows, ref, ref_auto))
    out = {"views": len(hdrs), "scene_hash": metas[0].get("scene_hash"),
           "renders": None if args.renders is None else str(args.renders), "reference": pick(ref),
           "reference_auto": pick(ref_auto), "rows": rows,
           "seconds": round(time.perf_counter() - t0, 1), "command": "python " + " ".join(sys.argv)}
    if args.json:
        write_json_atomic(args.json, out)


def measure_shape(cal, hdrs, focal, c: dict, solve: float | None, ambients=None) -> dict:
    """The default and auto statistics of one shape and its far field's veil share; with `solve`,
    K bisected (log) until the default frames' median mean Y is within MEAN_Y_TOL of it. With
    `ambients` (the views with the lamp off) the room's light is its own part, scaled by the
    shape's `ambient_scale`."""
    halo = (c["halo_px"], c["halo_exponent"]) if c.get("halo_fraction", 0) > 0 else None
    views = cal.split_views(hdrs, ambients, 1.0, focal, c["glare_exponent"], c["glare_core_px"], halo)
    if solve is not None:
        lo, hi = math.log(c["radiometric_constant"]) - 2.5, math.log(c["radiometric_constant"]) + 2.5
        for _ in range(14):
            mid = 0.5 * (lo + hi)
            frames = cal.simulate(views, dict(c, radiometric_constant=math.exp(mid)))
            s = cal.measure(frames, jpeg=True)
            if abs(s["mean_y"] - solve) < MEAN_Y_TOL:
                break
            lo, hi = (mid, hi) if s["mean_y"] < solve else (lo, mid)
        c = dict(c, radiometric_constant=math.exp(mid))
    else:
        frames = cal.simulate(views, c)
        s = cal.measure(frames, jpeg=True)
    sa = cal.stats_of(views, c, auto=True)
    return {"radiometric_constant": round(c["radiometric_constant"], 2), "default": pick(s),
            "auto": pick(sa), "far_veil_share": round(far_veil_share(views, c, frames), 4)}


def pick(s: dict) -> dict:
    return {k: round(float(s[k]), 4) for k, _ in COLUMNS + EXTRA} | {
        "halo": [round(float(h), 1) for h in (s.get("halo") or [])]}


def cell(sim: float, real: float, key: str) -> str:
    bar = BARS.get(key)
    ok = bar is not None and real > 0 and abs(sim / real - 1) <= bar
    return f"{sim:.3g}{' ✓' if ok else ''}"


def row_text(r: dict, ref: dict, ref_auto: dict) -> str:
    parts = [f"{r['shape']:>24}  K {r['radiometric_constant']:8.0f}"]
    for cond, rr in (("default", ref), ("auto", ref_auto)):
        parts.append(cond + " " + " ".join(f"{name.strip('`')} {cell(r[cond][k], rr[k], k)}"
                                             for k, name in COLUMNS + EXTRA))
    if "far_veil_share" in r:
        parts.append(f"veil share of the far field {r['far_veil_share']:.2f}")
    return "  |  ".join(parts)


def markdown(rows: list[dict], ref: dict, ref_auto: dict) -> str:
    head = ("| shape β, r0, η[, η_h, r_h, β_h][@room] | K | condition | " + " | ".join(n for _, n in COLUMNS)
            + " | veil share of the far field |")
    lines = [head, "|" + "---|" * (4 + len(COLUMNS))]
    for cond, rr in (("default", ref), ("auto", ref_auto)):
        lines.append(f"| real | | {cond} | " + " | ".join(f"{rr[k]:.3g}" for k, _ in COLUMNS) + " | |")
    for r in rows:
        for cond, rr in (("default", ref), ("auto", ref_auto)):
            lines.append(f"| {r['shape']} | {r['radiometric_constant']:.0f} | {cond} | "
                         + " | ".join(cell(r[cond][k], rr[k], k) for k, _ in COLUMNS) + " | "
                         + (f"{r['far_veil_share']:.2f}" if cond == "default" and "far_veil_share" in r else "")
                         + " |")
    return "\n".join(lines) + "\n\n(✓: within the calibration's bar)"


if __name__ == "__main__":
    main()
