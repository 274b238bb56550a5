"""What saturates: the blown-out region of the shipped camera's frames split by what is seen there.

    python benchmarks/calibration/blown_sources.py [--views 20] [--housing 0.05] [--diffuser-cm 8]
        [--work DIR] [--json FILE]

For the first `--views` views of the `paper` protocol (the bench's renders, rendered if missing)
through the shipped `d435` camera at the default options, with its veiling glare and without it
(η = 0: what saturates by its own radiance, not by the veil), each blown-out pixel (any channel
≥ 250) is put in one of three classes by what the render shows there:

- the emitter: linear green radiance at least a quarter of the lamp's own (the diffuser, its
  partly covered rim pixels included);
- an object of the ground truth (the instance mask): the apple and the mouse beside the lamp;
- the rest: the lamp's white housing and the table, lit by the emitter.

Medians over frames of each class's share of the frame, and the blown-out region's length and
width (`blown_axes`) with and without the rest, beside the real captures' blown-out fraction and
axes. The real housing, past the emitter's ends, is seen unsaturated in the captures.

`--housing R` renders the same views again with the housing's diffuse reflectance R (the scene's
is 0.8), `--diffuser-cm W` with the diffuser stretched across the lamp to W cm (the scene's is
5.5; the real blown-out oval spans the housing's width), either or both (an ablation scene written
into the work folder, removed afterwards; `--work DIR` keeps its renders), and sets the
variant's split and its default and auto statistics beside the shipped scene's. An ablation, not a fit: nothing here changes the scene or the camera.
"""
from __future__ import annotations

import argparse
import re
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

EMITTER_SHARE = 0.25        # of the lamp's green radiance: the emitter's own pixels and its rim
HOUSING_RGB = "0.8, 0.8, 0.78"      # the benchmark scene's housing reflectance, as written there
STATS = (("mean_y", "mean Y"), ("frac_clipped", "blown out"), ("frac_dark", "dark"),
         ("lamp_length", "length px"), ("lamp_width", "width px"), ("edges", "`edges`"),
         ("far_p50", "`far_p50`"), ("far_p90", "`far_p90`"))


def classify(hdr: np.ndarray, instances: np.ndarray, frame: np.ndarray, lamp_g: float
             ) -> dict[str, np.ndarray]:
    """Masks of the blown-out pixels of `frame` (H×W×3, 0–255) by what the render (`hdr`, linear,
    and its instance mask, 0 = no object) shows there."""
    from glowsim.sensor.stats import blown_out

    blown = blown_out(frame)
    emitter = hdr[..., 1] >= EMITTER_SHARE * lamp_g
    obj = (instances > 0) & ~emitter
    return {"emitter": blown & emitter, "objects": blown & obj, "rest": blown & ~emitter & ~obj}


def axes_of(mask: np.ndarray) -> tuple[float, float]:
    """`blown_axes` of a mask (as a frame whose masked pixels are blown out); NaN when too small."""
    from glowsim.sensor.stats import blown_axes

    a = blown_axes(np.where(mask[..., None], 255, 0).astype(np.uint8))
    return (float("nan"), float("nan")) if a is None else a


def source_rows(hdrs, instances, frames, lamp_g: float) -> dict[str, float]:
    shares = {k: [] for k in ("blown", "emitter", "objects", "rest")}
    ax_all, ax_em = [], []
    for h, inst, f in zip(hdrs, instances, frames):
        m = classify(h, inst, f, lamp_g)
        for k in ("emitter", "objects", "rest"):
            shares[k].append(float(m[k].mean()))
        shares["blown"].append(float((m["emitter"] | m["objects"] | m["rest"]).mean()))
        ax_all.append(axes_of(m["emitter"] | m["objects"] | m["rest"]))
        ax_em.append(axes_of(m["emitter"]))
    out = {k: float(np.median(v)) for k, v in shares.items()}
    out["length_all"], out["width_all"] = (float(np.nanmedian([a[i] for a in ax_all])) for i in (0, 1))
    out["length_emitter"], out["width_emitter"] = (float(np.nanmedian([a[i] for a in ax_em]))
                                                   for i in (0, 1))
    return out


def print_sources(glare: dict, no_glare: dict) -> None:
    print("| camera | blown out | emitter | objects | housing and table | length, all / emitter | "
          "width, all / emitter |\n|---|---|---|---|---|---|---|")
    for r, label in ((glare, "shipped"), (no_glare, "glare off")):
        print(f"| {label} | {r['blown']:.4f} | {r['emitter']:.4f} | {r['objects']:.4f} | {r['rest']:.4f} "
              f"| {r['length_all']:.0f} / {r['length_emitter']:.0f} | {r['width_all']:.0f} / "
              f"{r['width_emitter']:.0f} |")


def scene_variant(scene: Path, mesh_dir: Path, housing: float | None = None,
                  diffuser_cm: float | None = None) -> Path:
    """The benchmark scene with the housing's diffuse reflectance replaced (`housing`) and/or the
    diffuser widened or narrowed to `diffuser_cm` across (its mesh stretched across the lamp's
    axis, written to `mesh_dir`), written into `mesh_dir` (the shipped meshes and textures resolve
    from assets/ wherever the file is; nothing is written beside the scene, so an interrupted run
    leaves nothing in scenes/); the caller removes it."""
    text = scene.read_text()
    if housing is not None:
        pat = re.compile(r'(<shape type="ply" id="lamp_housing">.*?<rgb name="diffuse_reflectance" value=")'
                         + re.escape(HOUSING_RGB) + '"', re.S)
        text, n = pat.subn(lambda m: m.group(1) + f'{housing:g}, {housing:g}, {housing:g}"', text)
        if n != 1:
            sys.exit(f"blown_sources: {scene} has no housing of reflectance {HOUSING_RGB}; "
                     "update HOUSING_RGB to the scene's value")
    if diffuser_cm is not None:
        ref = 'value="meshes/lamp_diffuser.ply"'
        if text.count(ref) != 1:
            sys.exit(f"blown_sources: {scene} does not use meshes/lamp_diffuser.ply once")
        mesh = stretched_diffuser(diffuser_cm / 100.0)
        path = Path(mesh_dir).resolve() / f"lamp_diffuser_{diffuser_cm:g}cm.ply"
        path.parent.mkdir(parents=True, exist_ok=True)
        from glowsim.scene.meshes_core import ply_bytes

        path.write_bytes(ply_bytes(mesh))
        text = text.replace(ref, f'value="{path}"')
    Path(mesh_dir).mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix="ablation_", suffix=".xml", dir=mesh_dir)
    with open(fd, "w") as fh:
        fh.write(text)
    return Path(name)


def stretched_diffuser(width_m: float):
    """The shipped diffuser mesh scaled across the lamp's axis (y) to `width_m` (at most the
    housing's width), its normals transformed with it."""
    from glowsim.scene.meshes_core import Mesh
    from glowsim.scene.meshes_scenery import LAMP_DIFFUSER, LAMP_HOUSING, lamp_diffuser

    if not 0.0 < width_m <= LAMP_HOUSING[1]:
        sys.exit(f"blown_sources: --diffuser-cm {100 * width_m:g} must be within the housing's "
                 f"width (0–{100 * LAMP_HOUSING[1]:g} cm)")
    m = lamp_diffuser()
    f = np.array([1.0, width_m / LAMP_DIFFUSER[1], 1.0])
    n = None
    if m.normals is not None:
        n = m.normals / f
        n /= np.linalg.norm(n, axis=1, keepdims=True)
    return Mesh(m.vertices * f, m.faces.copy(), n, None if m.uv is None else m.uv.copy())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--views", type=int, default=20, help="the first N views of `paper`")
    ap.add_argument("--housing", type=float, default=None,
                    help="also render the views with this housing reflectance (0–1) and compare")
    ap.add_argument("--diffuser-cm", type=float, default=None,
                    help="also render the views with the diffuser this wide (cm; shipped 5.5)")
    ap.add_argument("--work", type=Path, default=None,
                    help="keep the variant's renders under this folder (default: a temporary one)")
    ap.add_argument("--json", type=Path, default=None, help="write the figures here")
    args = ap.parse_args()
    if args.views < 1:
        sys.exit("blown_sources: --views must be at least 1")
    if args.housing is not None and not 0.0 <= args.housing <= 1.0:
        sys.exit(f"blown_sources: --housing {args.housing} is not a reflectance; give 0–1")
    if args.diffuser_cm is not None:
        stretched_diffuser(args.diffuser_cm / 100.0)     # a width outside the housing: one line now

    import calibrate as cal
    from PIL import Image

    from glowsim.io import write_json_atomic
    from glowsim.sensor.presets import preset
    from glowsim.sensor.reference import load_captures

    t0 = time.perf_counter()
    folder = cal.protocol_renders("paper")
    hdrs, metas = cal.load_hdrs(folder, args.views)
    inst = [np.asarray(Image.open(p)) for p in sorted(folder.glob("view_*/instances.png"))[:args.views]]
    focal = cal.focal_lengths(metas, hdrs)
    lamp_g = float(cal.scene_lamp_radiance(cal.SCENE).split(",")[1])
    d = preset("d435")
    halo = cal.preset_halo(d.optics)
    c = dict(cal.preset_constants(), glare_fraction=d.optics.glare_fraction,
             halo_fraction=d.optics.halo_fraction, glare_tint=tuple(d.optics.glare_tint))
    views = cal.split_views(hdrs, None, 1.0, focal, d.optics.glare_exponent, d.optics.glare_core_px, halo)
    ref = cal.measure(load_captures("default"))
    out = {"views": len(hdrs), "scene_hash": metas[0].get("scene_hash"),
           "real": {"blown": ref["frac_clipped"], "length": ref["lamp_length"], "width": ref["lamp_width"]}}
    for name, eta in (("glare", d.optics.glare_fraction), ("no_glare", 0.0)):
        frames = cal.simulate(views, dict(c, glare_fraction=eta, halo_fraction=eta and c["halo_fraction"]))
        out[name] = source_rows(hdrs, inst, frames, lamp_g)
    print(f"real: blown out {ref['frac_clipped']:.4f}, length {ref['lamp_length']:.0f} px, "
          f"width {ref['lamp_width']:.0f} px")
    print_sources(out["glare"], out["no_glare"])

    if args.housing is not None or args.diffuser_cm is not None:
        label = ", ".join(t for t in (
            None if args.housing is None else f"housing {args.housing:g}",
            None if args.diffuser_cm is None else f"diffuser {args.diffuser_cm:g} cm") if t)
        with tempfile.TemporaryDirectory() as tmp:
            work = Path(args.work or tmp) / label.replace(" ", "_").replace(",", "")
            variant = scene_variant(cal.SCENE, work, args.housing, args.diffuser_cm)
            try:
                rdir = cal.paper_view_renders(variant, work / "renders", args.views)
                hv, hm = cal.load_hdrs(rdir, args.views)
                inst_v = [np.asarray(Image.open(q))
                          for q in sorted(Path(rdir).glob("view_*/instances.png"))[:args.views]]
            finally:
                variant.unlink(missing_ok=True)
        vv = cal.split_views(hv, None, 1.0, cal.focal_lengths(hm, hv), d.optics.glare_exponent,
                             d.optics.glare_core_px, halo)
        for name, eta in (("glare", d.optics.glare_fraction), ("no_glare", 0.0)):
            out[f"variant_{name}"] = source_rows(
                hv, inst_v, cal.simulate(vv, dict(c, glare_fraction=eta, halo_fraction=eta and c["halo_fraction"])),
                lamp_g)
        print(f"\n{label}:")
        print_sources(out["variant_glare"], out["variant_no_glare"])
        ref_a = cal.measure(load_captures("auto"))
        table = {}
        for name, vs in (("shipped", views), (label, vv)):
            table[name] = {}
            for cond in ("default", "auto"):
                s = cal.stats_of(vs, c, auto=cond == "auto")
                table[name][cond] = {k: float(s[k]) for k, _ in STATS}
        out["variant"] = {"housing": args.housing, "diffuser_cm": args.diffuser_cm, "rows": table}
        print("\n| scene | condition | " + " | ".join(n for _, n in STATS) + " |\n|"
              + "---|" * (2 + len(STATS)))
        for cond, rr in (("default", ref), ("auto", ref_a)):
            print(f"| real | {cond} | " + " | ".join(f"{rr[k]:.3g}" for k, _ in STATS) + " |")
        for label, row in table.items():
            for cond in ("default", "auto"):
                print(f"| {label} | {cond} | " + " | ".join(f"{row[cond][k]:.3g}" for k, _ in STATS) + " |")
    out["seconds"] = round(time.perf_counter() - t0, 1)
    out["command"] = "python " + " ".join(sys.argv)
    if args.json:
        write_json_atomic(args.json, out)


if __name__ == "__main__":
    main()
