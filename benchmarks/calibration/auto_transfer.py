"""How the camera's code values move from the default options to the converged auto modes, real
against simulated, at the same poses.

The real captures of the two conditions were taken at one pose each, 1.4 s apart
(`glowsim.sensor.reference.paired_files`): between a pair only the camera's options changed, so the
luma ratio pixel by pixel (`glowsim.sensor.stats.exposure_transfer`) is the camera's own response
to its auto modes, whatever the scene's light. The simulated pairs are the `paper` views, each
captured at the default options and after the auto modes converged, JPEG-95 encoded as the
captures were. Two numbers per condition pair: how far the auto modes brightened the mid-tones
(``mid_ratio``, luma 40-80 in the default frame), and how the dark and bright levels moved against
that (``relative_ratio`` per bin of the default frame's luma; a pure power-law tone curve gives 1
everywhere). `--sensor SECTION.FIELD=VALUE` measures the preset with one constant changed.

    python benchmarks/calibration/auto_transfer.py --json out/auto_transfer.json
    python benchmarks/calibration/auto_transfer.py --views 30 --sensor isp.tone_epsilon=1e-4
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from glowsim.io import write_json_atomic  # noqa: E402
from glowsim.sensor.errors import SensorInputError  # noqa: E402
from glowsim.sensor.presets import parse_change, preset  # noqa: E402
from glowsim.sensor.reference import FIX, default_root, paired_files, read_capture  # noqa: E402
from glowsim.sensor.stats import exposure_transfer, jpeg_round_trip, luma  # noqa: E402

#: `low_shares`: luma levels of the default frame (the auto frames' dark level, 25, maps to about
#: 15 of the real default frames and 13 of the simulated ones: 25 / (mid-tone ratio × the dark
#: bins' relative ratio))
LOW_LEVELS = (13.0, 15.0, 25.0)


def low_shares(pairs, levels=LOW_LEVELS) -> dict[str, float]:
    """The median over the pairs of the share of each pair's first (default) frame darker than
    each level."""
    per = np.array([[float((luma(a) < t).mean()) for t in levels] for a, _ in pairs])
    return {f"{t:g}": float(v) for t, v in zip(levels, np.median(per, 0))}


def simulated_pairs(views: int, changes: dict) -> list[tuple[np.ndarray, np.ndarray]]:
    """The first `views` `paper` views at the default options and converged auto modes (seed =
    view index), through the `d435` preset with `changes`, JPEG-95 encoded."""
    import calibrate as cal

    d = preset("d435").replace(**changes)
    hdrs, metas = cal.load_hdrs(cal.protocol_renders("paper"), views)
    lamp0 = cal.render_lamp_scale(metas)
    split = cal.split_views(hdrs, None, lamp0, cal.focal_lengths(metas, hdrs), d.optics.glare_exponent,
                            d.optics.glare_core_px, cal.preset_halo(d.optics))
    c = dict(cal.preset_constants(lamp0), glare_fraction=d.optics.glare_fraction,
             halo_fraction=d.optics.halo_fraction, glare_tint=tuple(d.optics.glare_tint))
    frames = [cal.simulate(split, c, auto=auto, changes=changes) for auto in (False, True)]
    return [(jpeg_round_trip(a), jpeg_round_trip(b)) for a, b in zip(*frames)]


def table(real: dict, sim: dict) -> str:
    rows = ["| default frame's luma | real | simulated |", "|---|---|---|"]
    fmt = lambda v: "–" if v is None else f"{v:.3f}"   # noqa: E731
    for (lo, hi), a, b in zip(real["bins"], real["relative_ratio"], sim["relative_ratio"]):
        rows.append(f"| {lo:g}–{hi:g} | {fmt(a)} | {fmt(b)} |")
    q = lambda r: " / ".join(f"{x:.2f}" for x in r["mid_ratio_quartiles"])  # noqa: E731
    rows.append(f"| mid-tone ratio auto / default (quartiles) | {q(real)} | {q(sim)} |")
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--reference", type=Path, default=default_root(),
                    help="the d435-backlit folder (default_options/ and auto_exposure/)")
    ap.add_argument("--views", type=int, default=83, help="simulated `paper` views (default: all 83)")
    ap.add_argument("--sensor", action="append", default=[], metavar="SECTION.FIELD=VALUE",
                    help="measure the preset with this constant changed (repeatable)")
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    if args.views < 1:
        sys.exit(f"auto_transfer: --views {args.views}: give at least 1 view (all 83: --views 83)")
    try:
        changes = dict(parse_change(t) for t in args.sensor)
        preset("d435").replace(**changes)
        files = paired_files("default_options", "auto_exposure", root=args.reference)
    except SensorInputError as exc:
        sys.exit(f"auto_transfer: {exc}")
    if not files:
        sys.exit(f"auto_transfer: no capture of {args.reference}/default_options has an auto capture "
                 f"within seconds of it; {FIX}")
    t0 = time.perf_counter()
    real_pairs = [(read_capture(a), read_capture(b)) for a, b in files]
    sim_pairs = simulated_pairs(args.views, changes)
    real, sim = exposure_transfer(real_pairs), exposure_transfer(sim_pairs)
    real["default_below"], sim["default_below"] = low_shares(real_pairs), low_shares(sim_pairs)
    print(table(real, sim))
    print("default frames darker than luma " + ", ".join(
        f"{k}: real {real['default_below'][k]:.4f}, simulated {sim['default_below'][k]:.4f}" for k in real["default_below"]))
    print(f"({real['pairs_used']} real pairs, {sim['pairs_used']} simulated; {time.perf_counter() - t0:.0f} s)")
    if args.json:
        write_json_atomic(args.json, {"real": real, "simulated": sim, "sensor_changes": args.sensor,
                                      "views": args.views})
    return 0


if __name__ == "__main__":
    sys.exit(main())
