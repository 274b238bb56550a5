"""The renderer's own noise floor, in 8-bit code values, with and without denoising.

    python benchmarks/perf/render_noise.py [--views 4] [--configs ci,paper] [--json out.json]
    # the training data's renders (4 spp, max depth 6) of a family member, at the paper's views
    python benchmarks/perf/render_noise.py --configs paper --views 2 --spp 4 --max-depth 6 \
        --scene MEMBER.xml --reference-spp 0

Per protocol (`ci`: 320x240 at 16 spp, `paper`: 640x480 at 32 spp; the protocols' own views,
scene, spp and max depth), each of the first `--views` views is rendered twice, with two
independent sampler seeds (`view_seed` of run seeds S and S + 1, S the protocol's render seed).
Each render goes through the camera with the sensor's noise switched off, so what differs between
the two 8-bit frames is the Monte Carlo noise of the render alone, in three conditions
(`CONDITIONS`): `d435-quiet`, the `d435` preset at the default options (`CameraParams.default()`)
with shot, read and fixed-pattern noise off (glare, vignetting, demosaicking, sharpening and the
ISP as shipped); `ideal` (no glare veil either) at the default options; and `ideal` at exposure
1500, the brightened frame in which the render's speckle shows. Printed per protocol and
condition, each the median over views:

- `floor`: 1.4826 × MAD / √2 of the luma difference of the two frames over the flat pixels (those
  of the `noise` structure statistic: more than 40 px from a blown-out pixel, 10 ≤ Y ≤ 80, σ = 3 px
  blurred gradient below 0.5, taken on the two frames' mean), in code values: the noise one frame
  carries from the render. In brackets std / √2 of the same difference: the MAD of 8-bit frames
  is 0 once most flat pixels agree exactly, and the std also counts the fireflies' tails.
  `bias`: the median of that difference (0 when the seeds agree).
- `noise`: the `noise` structure statistic of the seed-S frame after the JPEG round trip
  (comparable with the real captures' 1.30 at the default options; it includes texture).
- `speckle`, `fireflies`: in the HDR itself, over the pixels more than 60 px from the lamp (the
  blown-out region of the `d435-quiet` capture of the raw render), the median of
  |L − M| / M and the fraction of pixels with L > 3 M (L the HDR's Rec. 601 luma, M its 7×7
  median).
- `edges`: the `edges` statistic of an `ideal`-preset capture at exposure 1500 (JPEG round trip),
  before and after denoising, beside that of a `--reference-spp` render of the view (another
  seed): the objects' edges have to stay. Also over the reference's far-from-lamp pixels for all
  three (the statistic's own pixel set shrinks with every stray blown-out firefly), and the RMSE
  of the exposure-1500 frame against the reference's, in code values.
- the cost per view: RGB pass, albedo + normal pass, and `denoise_hdr` (seconds, the median
  over both renders of every view; the scene loaded and the kernels compiled once before).

The real captures' flat-region noise is 1.30 code values at the default options; the goal is a
floor below half of it (docs/rendering.md has the measured table).
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

REAL_NOISE_DEFAULT = 1.30      # code values: the real captures' `noise` at the default options
FAR_FROM_LAMP_PX = 60.0        # the HDR speckle statistics' pixels
EDGE_EXPOSURE = 1500


def capture(cam, hdr: np.ndarray, params) -> np.ndarray:
    from glowsim.sensor.hdrio import to_hwc_uint8

    return to_hwc_uint8(cam.capture(hdr, params, seed=0).images[0])


def flat_mask(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The `noise` statistic's flat pixels (glowsim.sensor.stats) of the mean of frames a, b."""
    from glowsim.sensor import stats as st

    y = 0.5 * (st.luma(a) + st.luma(b))
    blown = st.blown_out(a) | st.blown_out(b)
    if blown.any():
        from scipy.ndimage import distance_transform_edt
        dist = distance_transform_edt(~blown)
    else:
        dist = np.full(y.shape, np.inf)
    grad = st.blurred_gradient(y)
    lo, hi = st.NOISE_LUMA
    return (dist > st.NEAR_LAMP_PX) & (y >= lo) & (y <= hi) & (grad < st.FLAT_GRADIENT)


def floor_stats(a: np.ndarray, b: np.ndarray) -> tuple[float, float, float, int]:
    """Of d = luma(a) − luma(b) over the flat pixels: (1.4826·MAD(d)/√2, median(d), std(d)/√2,
    the pixel count); NaNs without flat pixels. The MAD of 8-bit frames is 0 when most flat
    pixels agree exactly (quantisation), so std/√2, which also counts the fireflies' tails, is
    given too."""
    from glowsim.sensor import stats as st

    mask = flat_mask(a, b)
    if not mask.any():
        return float("nan"), float("nan"), float("nan"), 0
    d = (st.luma(a) - st.luma(b))[mask]
    m = float(np.median(d))
    return (float(st.MAD_TO_SIGMA * np.median(np.abs(d - m)) / np.sqrt(2.0)), m,
            float(d.std() / np.sqrt(2.0)), int(mask.sum()))


def speckle(hdr: np.ndarray, far: np.ndarray) -> tuple[float, float]:
    """(median relative deviation from the 7×7 median, firefly fraction) of the HDR's luma over
    the pixels `far` (bool (H, W)); NaN when there are none."""
    from scipy.ndimage import median_filter

    from glowsim.sensor.stats import luma

    lum = luma(hdr)
    med = median_filter(lum, size=7)
    sel = far & (med > 0)
    if not sel.any():
        return float("nan"), float("nan")
    rel = np.abs(lum[sel] - med[sel]) / med[sel]
    return float(np.median(rel)), float((lum[sel] > 3.0 * med[sel]).mean())


def edges_on(img: np.ndarray, dist: np.ndarray) -> float:
    """`edges` of img over a given distance map (the reference's): the same pixels for every
    render of a view, where the statistic's own map would also move with the stray blown-out
    pixels that fireflies make."""
    from glowsim.sensor import stats as st

    return st.edge_fraction(st.blurred_gradient(st.luma(img)), dist)


def far_from_lamp(img: np.ndarray) -> np.ndarray:
    from glowsim.sensor import stats as st

    dist = st.distance_from_blown(img, min_pixels=1)
    return np.ones(img.shape[:2], bool) if dist is None else dist > FAR_FROM_LAMP_PX


def med(values) -> float:
    v = [x for x in values if x == x]
    return float(statistics.median(v)) if v else float("nan")


#: The camera conditions the floor is measured in: (name, preset, sensor changes, exposure or
#: None for the default options). `d435-quiet` is the brief's: the shipped camera at its default
#: options with the sensor's noise off; `ideal` drops the glare veil too (which, as calibrated
#: today, covers the table and hides most of the render's noise), at the default options and at
#: the brightened exposure (the table lit as in the real frames, the veil aside).
QUIET = {"pixel.shot_noise": False, "pixel.read_noise": False, "pixel.fixed_pattern": False}
CONDITIONS = (("d435-quiet", "d435", QUIET, None), ("ideal", "ideal", {}, None),
              ("ideal-1500", "ideal", {}, EDGE_EXPOSURE))


def run_config(name: str, n_views: int, scene_arg: str | None, reference_spp: int,
               spp: int | None = None, max_depth: int | None = None) -> dict:
    from glowsim.bench.protocol import load_protocol
    from glowsim.bench.renders import protocol_poses
    from glowsim.scene.denoise import denoise_hdr
    from glowsim.scene.render import DENOISE_OPTIONS, RenderSettings, Renderer, view_seed
    from glowsim.sensor.camera import Camera
    from glowsim.sensor.params import CameraParams
    from glowsim.sensor.presets import preset
    from glowsim.sensor import stats as st
    from glowsim.sensor.stats import jpeg_round_trip, structure_stats

    proto = load_protocol(name)
    r = proto.render
    scene = Path(scene_arg) if scene_arg else proto.scene_paths()[0]
    poses = protocol_poses(proto)[:n_views]
    run_seeds = (proto.seed("render"), proto.seed("render") + 1)
    settings = RenderSettings(spp=spp or r.spp, resolution=tuple(r.resolution),
                              max_depth=max_depth or r.max_depth)
    rend = Renderer(scene, settings)
    cams = {c: (Camera(preset(p).replace(**ch)),
                CameraParams.default() if e is None else CameraParams.default().replace(exposure=e))
            for c, p, ch, e in CONDITIONS}
    quiet, default = cams["d435-quiet"]
    ideal, bright = cams["ideal-1500"]
    rend.render_rgb(poses[0], 12345)            # warm-up: JIT compilation of both kernels
    rend.render_aux(poses[0], 12345)
    ref_rend = None
    if reference_spp:
        import dataclasses
        ref_rend = Renderer(scene, dataclasses.replace(settings, spp=reference_spp))
    rows = []
    for pose in poses:
        t_rgb, t_aux, t_dn = [], [], []
        hdr, dn = [], []
        for s in run_seeds:
            vs = view_seed(s, pose.index)
            t0 = time.perf_counter()
            h = rend.render_rgb(pose, vs)
            t1 = time.perf_counter()
            albedo, normal = rend.render_aux(pose, vs)
            t2 = time.perf_counter()
            d = denoise_hdr(h, albedo, normal, **DENOISE_OPTIONS)   # as render_scene does
            t3 = time.perf_counter()
            t_rgb.append(t1 - t0), t_aux.append(t2 - t1), t_dn.append(t3 - t2)
            hdr.append(h), dn.append(d)
        row: dict = {"view": pose.index, "rgb_s": t_rgb, "aux_s": t_aux, "denoise_s": t_dn}
        far = far_from_lamp(capture(quiet, hdr[0], default))
        ref = None
        if ref_rend is not None:
            ref_hdr = ref_rend.render_rgb(pose, view_seed(run_seeds[0] + 2, pose.index))
            ref = capture(ideal, ref_hdr, bright)
            ref_j = jpeg_round_trip(ref)
            ref_dist = st.distance_from_blown(ref_j, min_pixels=1)
            if ref_dist is None:
                ref_dist = np.full(ref.shape[:2], np.inf)
            row["reference"] = {"edges": structure_stats(ref_j).edges, "spp": reference_spp,
                                "edges_ref_pixels": edges_on(ref_j, ref_dist)}
        for tag, pair in (("raw", hdr), ("denoised", dn)):
            out: dict = {}
            for c, (cam, prm) in cams.items():
                a, b = capture(cam, pair[0], prm), capture(cam, pair[1], prm)
                fl, bias, sd, n = floor_stats(a, b)
                out[c] = {"floor": fl, "bias": bias, "std": sd, "flat_pixels": n}
                if c == "d435-quiet":
                    out[c]["noise"] = structure_stats(jpeg_round_trip(a)).noise
                if c == "ideal-1500":
                    aj = jpeg_round_trip(a)
                    out[c]["edges"] = structure_stats(aj).edges
                    if ref is not None:
                        out[c]["edges_ref_pixels"] = edges_on(aj, ref_dist)
                        out[c]["rmse_vs_ref"] = float(np.sqrt(np.mean(
                            (a.astype(np.float64) - ref) ** 2)))
            sp, ff = speckle(pair[0], far)
            out["hdr"] = {"speckle": sp, "fireflies": ff,
                          "far_mean_ratio": float(pair[0][far].mean() / hdr[0][far].mean()),
                          "mean_ratio": float(pair[0].mean() / hdr[0].mean())}
            row[tag] = out
        rows.append(row)
        q, i = "d435-quiet", "ideal-1500"
        print(f"  {name} view {pose.index:3d}: floor {q} {row['raw'][q]['floor']:.3f} -> "
              f"{row['denoised'][q]['floor']:.3f}, {i} {row['raw'][i]['floor']:.3f} -> "
              f"{row['denoised'][i]['floor']:.3f}; edges {row['raw'][i]['edges']:.4f} -> "
              f"{row['denoised'][i]['edges']:.4f}"
              + (f" (ref {row['reference']['edges']:.4f})" if ref is not None else "")
              + f"; denoise {med(row['denoise_s']):.2f} s", flush=True)
    summary: dict = {"resolution": list(r.resolution), "spp": settings.spp,
                     "max_depth": settings.max_depth, "scene": str(scene),
                     "views": [p.index for p in poses], "reference_spp": reference_spp,
                     **{k: med(t for x in rows for t in x[k])
                        for k in ("rgb_s", "aux_s", "denoise_s")}}
    if reference_spp:
        summary["reference_edges"] = med(x["reference"]["edges"] for x in rows)
        summary["reference_edges_ref_pixels"] = med(x["reference"]["edges_ref_pixels"]
                                                    for x in rows)
    for tag in ("raw", "denoised"):
        summary[tag] = {grp: {k: med(x[tag][grp][k] for x in rows) for k in rows[0][tag][grp]}
                        for grp in rows[0][tag]}
    return {"summary": summary, "per_view": rows}


def print_tables(out: dict) -> None:
    print("\nRender noise floor, code values (1.4826·MAD/√2 of the two seeds' luma difference "
          "over flat pixels; in brackets std/√2), median over views:\n")
    print("| protocol | res, spp | camera | raw | denoised | bias raw / dn |")
    print("|---|---|---|---|---|---|")
    for name, res in out.items():
        s = res["summary"]
        w, h = s["resolution"]
        for c, _, _, _ in CONDITIONS:
            a, d = s["raw"][c], s["denoised"][c]
            print(f"| {name} | {w}×{h}, {s['spp']} | {c} | {a['floor']:.2f} ({a['std']:.2f}) | "
                  f"**{d['floor']:.2f}** ({d['std']:.2f}) | {a['bias']:+.2f} / {d['bias']:+.2f} |")
    print("\nStructure and cost, median over views:\n")
    print("| protocol | `noise` d435-quiet raw → dn | HDR speckle raw → dn | fireflies raw → dn | "
          "far-field mean dn/raw | `edges` ideal exp 1500: raw → dn (reference) | "
          "RMSE vs reference raw → dn | s/view: RGB + aux + denoise |")
    print("|---|---|---|---|---|---|---|---|")
    for name, res in out.items():
        s = res["summary"]
        a, d = s["raw"], s["denoised"]
        ref, rm = "", "–"
        if s["reference_spp"]:
            rm = f"{a['ideal-1500']['rmse_vs_ref']:.2f} → {d['ideal-1500']['rmse_vs_ref']:.2f}"
            ref = (f" ({s['reference_edges']:.4f} at {s['reference_spp']} spp)"
                   f"; on the reference's pixels {a['ideal-1500']['edges_ref_pixels']:.4f} → "
                   f"{d['ideal-1500']['edges_ref_pixels']:.4f} "
                   f"({s['reference_edges_ref_pixels']:.4f})")
        print(f"| {name} | {a['d435-quiet']['noise']:.2f} → {d['d435-quiet']['noise']:.2f} | "
              f"{a['hdr']['speckle']:.1%} → {d['hdr']['speckle']:.1%} | "
              f"{a['hdr']['fireflies']:.2%} → {d['hdr']['fireflies']:.2%} | "
              f"{d['hdr']['far_mean_ratio']:.3f} | {a['ideal-1500']['edges']:.4f} → "
              f"{d['ideal-1500']['edges']:.4f}{ref} | {rm} | {s['rgb_s']:.2f} + {s['aux_s']:.2f} + "
              f"{s['denoise_s']:.2f} |")
    print(f"\ngoal: floor below {REAL_NOISE_DEFAULT / 2:.2f} at the default options (half the "
          f"real captures' {REAL_NOISE_DEFAULT})")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--views", type=int, default=4, help="the first N views of each protocol")
    ap.add_argument("--configs", default="ci,paper", help="protocols, comma-separated")
    ap.add_argument("--scene", default=None, help="another scene than the protocols'")
    ap.add_argument("--reference-spp", type=int, default=256,
                    help="spp of a reference render per view for `edges` and the RMSE (0: none)")
    ap.add_argument("--spp", type=int, default=None, help="instead of the protocols' spp (e.g. 4: "
                    "the training data's renders)")
    ap.add_argument("--max-depth", type=int, default=None, help="instead of the protocols' max depth")
    ap.add_argument("--json", default=None, help="write the figures here too")
    args = ap.parse_args(argv)
    out = {}
    for name in [c for c in args.configs.split(",") if c]:
        out[name] = run_config(name, args.views, args.scene, args.reference_spp, args.spp,
                               args.max_depth)
    print_tables(out)
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
