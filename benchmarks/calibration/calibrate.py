"""Calibrate the d435 sensor preset against the real D435 captures of the backlit table.

    # renders the benchmark scene twice (its lamp on, and off) into WORK (cached), fits, writes
    # benchmarks/calibration/result.json and docs/figures/sensor_calibration.png
    python benchmarks/calibration/calibrate.py --render-views 24 --spp 16 --work out/calibration

    # the same from existing renders of the same views (glowsim render ... --seed S twice, the
    # second with lamp_radiance=0), and write the fit into glowsim/sensor/presets.py
    python benchmarks/calibration/calibrate.py --render DIR --ambient-render DIR0 --write-preset

    # develop without Mitsuba: synthetic stand-in views
    python benchmarks/calibration/calibrate.py --synthetic 8

Statistics (on 0–255 values, luma Y = 0.299 R + 0.587 G + 0.114 B; each is the median over views
of the per-image value): mean Y, the fraction of pixels with any channel ≥ 250 and the fraction
with Y < 25. Simulated captures are at the default options, auto modes off, as the reference.

The fit: a render is linear in the emitters, HDR = A + L·B (A: the ambient light alone, B: the
lamp per unit radiance), and so is the optics: PSF = (1 − η)·core + η·tail(β). Fitted: the
radiometric constant K, the glare fraction η and the glare tail exponent β (over a grid); with
--fit-lamp also the lamp radiance L (it trades almost exactly against K, so by default it stays at
the scene's value), with --fit-gamma also the tone-curve exponent at the default gamma
(`isp.gamma_reference`; by default the literal UVC reading, γ = gamma/100). The loss is the sum of squared log-errors of the three
statistics, plus a tenth weight each on the median and the standard deviation of Y (the
README's other two figures), minimised by bounded Nelder–Mead. Then the glare's colour (factors
on η for red and blue) is fitted to the colour of the visible part of the reference images (their
halo is pink), and K and η are refitted with it. The reference images are read,
never copied; the figure shows 320×240 thumbnails of four of them beside simulated captures.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import re
import sys
import time
from pathlib import Path

import numpy as np
import torch

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from glowsim.sensor.camera import Camera  # noqa: E402
from glowsim.sensor.errors import SensorInputError  # noqa: E402
from glowsim.sensor.optics import apply_psf, relative_illumination  # noqa: E402
from glowsim.sensor.params import CameraParams  # noqa: E402
from glowsim.sensor.presets import parse_change, preset  # noqa: E402
from glowsim.sensor.reference import CONDITIONS, default_root, load_captures  # noqa: E402
from glowsim.sensor.stats import (HALO_RINGS_PX, image_stats, jpeg_round_trip,  # noqa: E402
                                  median_blown_axes, structure_stats, summarise,
                                  summarise_halo, summarise_structure)

SCENE = REPO / "scenes" / "tabletop_backlit.xml"
REFERENCE = default_root() / CONDITIONS["default"]
AUTO_REFERENCE = REFERENCE.parent / CONDITIONS["auto"]
AUTO_README = {"mean_y": 109.3, "frac_clipped": 0.080, "frac_dark": 0.036, "red_green": 1.04,
               "blue_green": 0.99}
README_STATS = {"mean_y": 79.6, "frac_clipped": 0.065, "frac_dark": 0.160}
STATS = ("mean_y", "frac_clipped", "frac_dark")           # the three that must match within ±20 %
WEIGHTS = {"mean_y": 1.0, "frac_clipped": 1.0, "frac_dark": 1.0, "median_y": 0.1, "std_y": 0.1}
# With --fit-vignetting the lens's relative illumination (cos^n θ) is fitted as well, and the dark
# fraction of the frame's edges and corners enters the loss (without it n is not identified: the
# whole frame's dark fraction cannot tell where the dark pixels are)
OUTER_DARK_WEIGHT = 1.0
VIGNETTING_BOUNDS = (0.0, 4.0)
# `detail` (visible structure, glowsim.sensor.stats.detail) enters the loss only with
# --fit-detail W: without it, the veil and the room's light trade against each other at the same
# loss (the fit is degenerate in the ambient, docs/sensor-model.md)
# The structure statistics (glowsim.sensor.stats.structure_stats: detail away from the lamp, flat-
# region noise, far-field luma percentiles) enter the loss with --fit-structure W, each with
# weight W on its squared log-error: they say where the light falls, which the global statistics
# cannot (a veil and a lit table give the same mean). `lamp_off` is geometry (the views), reported.
STRUCTURE = ("edges", "noise", "far_p50", "far_p90")
BETAS = (1.75, 2.0, 2.25, 2.5)                             # glare tail exponents tried
CORES = (3.0,)                                             # glare core radii tried (px at 640)
# the optics constants a --no-fit measurement reads from the preset (what --sensor may change)
NO_FIT_OPTICS = ("glare_fraction", "glare_exponent", "glare_core_px", "halo_fraction", "halo_px",
                 "halo_exponent", "vignetting_exponent")
ETA_MAX = 0.5   # glare fraction bound: beyond it the "image" is mostly halo (the fit drifts there)
HALO_START = 0.15   # the wide halo's share where a fit with --halo starts it


# ----------------------------------------------------------------------------------- statistics
LOG_ERR_CAP = math.log(3.0)   # a term's log-error counts up to a factor of 3 (_log_err2)
HALO_WEIGHT = 0.5     # per ring, on the log-error of its median luma (default condition)


def halo_of(images: list[np.ndarray]) -> list[float]:
    return summarise_halo(images)["median_luma"]


def reference_images(folder: Path) -> list[np.ndarray]:
    try:
        return load_captures(folder)
    except SensorInputError:
        sys.exit(f"calibrate: no reference JPEGs in {folder}")


# ------------------------------------------------------------------------------------- the views
@dataclasses.dataclass
class View:
    """One view split into what the fit mixes: core- and tail-convolved sensor-plane irradiance
    of the ambient part A and of the lamp part B (camera raw, before vignetting, which `simulate`
    applies with the constants' exponent), and the view's focal length in pixels."""

    core_a: torch.Tensor
    tail_a: torch.Tensor
    core_b: torch.Tensor
    tail_b: torch.Tensor
    focal_px: float | None = None
    halo_a: torch.Tensor | None = None      # the wide halo's convolution of A and of B (None:
    halo_b: torch.Tensor | None = None      # the fit has no halo)


def preset_constants(lamp_radiance: float = 1.0) -> dict:
    """The shipped `d435` preset's constants in the form `simulate` takes (K, γ_ref, the glare's
    tint, the vignetting exponent), with the lamp part at `lamp_radiance`; the glare's share and
    shape are the caller's to add (the preset's, or the ones it scans)."""
    d = preset("d435")
    return {"radiometric_constant": d.pixel.radiometric_constant,
            "gamma_reference": d.isp.gamma_reference, "lamp_radiance": lamp_radiance,
            "glare_tint": tuple(d.optics.glare_tint),
            "vignetting_exponent": d.optics.vignetting_exponent}


def split_views(hdrs: list[np.ndarray], ambients: list[np.ndarray] | None, lamp0: float,
                focal: list[float | None], beta: float, core_px: float | None = None,
                halo: tuple[float, float] | None = None) -> list[View]:
    """``halo`` (radius px, exponent): also convolve each part with the wide halo's shape."""
    cfg = preset("d435")
    core_cfg = dataclasses.replace(cfg.optics, glare=False)
    tail_cfg = dataclasses.replace(cfg.optics, glare=True, glare_fraction=1.0, blur_sigma_px=0.0,
                                   glare_tint=(1.0, 1.0, 1.0), glare_exponent=beta,
                                   glare_core_px=cfg.optics.glare_core_px if core_px is None else core_px,
                                   halo_fraction=0.0)
    halo_cfg = None if halo is None else dataclasses.replace(tail_cfg, glare_core_px=halo[0],
                                                             glare_exponent=halo[1])
    cam = torch.as_tensor(cfg.isp.camera_matrix, dtype=torch.float32)
    views = []
    for i, hdr in enumerate(hdrs):
        amb = ambients[i] if ambients is not None else hdr
        lamp = (hdr - amb) / lamp0 if ambients is not None else np.zeros_like(hdr)
        (core_a, tail_a, halo_a), (core_b, tail_b, halo_b) = (
            _convolved(x, cam, core_cfg, tail_cfg, halo_cfg) for x in (amb, np.clip(lamp, 0.0, None)))
        views.append(View(core_a, tail_a, core_b, tail_b, focal[i], halo_a, halo_b))
    return views


def _convolved(x: np.ndarray, cam: torch.Tensor, core_cfg, tail_cfg, halo_cfg
               ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor | None]:
    """One part of a view (linear sRGB, H×W×3) in camera raw, convolved with the core, the tail
    and (where given) the halo."""
    raw = torch.einsum("ij,jhw->ihw", cam, torch.from_numpy(np.ascontiguousarray(x)).permute(2, 0, 1))
    raw = raw.clamp_min(0.0)
    return (apply_psf(raw, core_cfg), apply_psf(raw, tail_cfg),
            None if halo_cfg is None else apply_psf(raw, halo_cfg))


def halo_shape(halo: tuple[float, float] | None) -> dict[str, float]:
    """The wide halo's fixed shape as constants (the preset's where the fit has no halo)."""
    o = preset("d435").optics
    return {"halo_px": halo[0], "halo_exponent": halo[1]} if halo else {
        "halo_px": o.halo_px, "halo_exponent": o.halo_exponent}


def vignetting_of(c: dict[str, float]) -> float:
    """The constants' vignetting exponent n (relative illumination cos^n θ), the preset's when
    they have none."""
    return float(c.get("vignetting_exponent", preset("d435").optics.vignetting_exponent))


def glared_irradiance(v: View, c: dict[str, float]) -> tuple[torch.Tensor, torch.Tensor]:
    """One view's sensor-plane irradiance (camera raw, before vignetting) for constants c: its
    parts mixed by `mixing(c)`, with the near tail and (where the view has it and c's
    `halo_fraction` > 0) the haze; and its core-only image, the same light without glare."""
    eta, eta_h, lamp, amb = mixing(c)
    core = amb * v.core_a + lamp * v.core_b
    irr = (1 - eta) * core + eta * (amb * v.tail_a + lamp * v.tail_b)
    if v.halo_a is not None and c.get("halo_fraction", 0.0) > 0:
        irr = irr + eta_h * (amb * (v.halo_a - v.core_a) + lamp * (v.halo_b - v.core_b))
    return irr, core


def mixing(c: dict[str, float]) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, float]:
    """The constants' glare shares per raw channel (η, η_h, tinted), the lamp's light per raw
    channel and the room's factor, as `simulate` mixes a view's parts."""
    tint = torch.tensor(tuple(c.get("glare_tint", (1.0, 1.0, 1.0))), dtype=torch.float32)
    eta = (c["glare_fraction"] * tint).clamp(0, 1).view(3, 1, 1)
    eta_h = (c.get("halo_fraction", 0.0) * tint).clamp(0, 1).view(3, 1, 1)
    colour = torch.tensor(c.get("lamp_colour_raw", (1.0, 1.0, 1.0)), dtype=torch.float32).view(3, 1, 1)
    return eta, eta_h, c["lamp_radiance"] * colour, c.get("ambient_scale", 1.0)   # lamp per raw channel; room vs the render's


def simulate(views: list[View], c: dict[str, float], auto: bool = False,
             changes: dict | None = None) -> list[np.ndarray]:
    """Captures at the default options (seed = view index) for constants c (K, L, η, γ_ref); with
    `auto`, after the auto-exposure and auto white balance converged (the `auto` condition).
    `changes` (``section.field`` → value) are applied to the preset after c's constants (an
    ablation of any other constant, e.g. ``isp.tone_epsilon``)."""
    tint = tuple(c.get("glare_tint", (1.0, 1.0, 1.0)))
    cfg = preset("d435").replace(**{"pixel.radiometric_constant": c["radiometric_constant"],
                                    "optics.glare_fraction": c["glare_fraction"],
                                    "optics.halo_fraction": c.get("halo_fraction", 0.0),
                                    "optics.glare_tint": tint,
                                    "isp.gamma_reference": c["gamma_reference"],
                                    "optics.vignetting_exponent": vignetting_of(c)})
    cfg = cfg.replace(**(changes or {}))
    cam = Camera(cfg)
    out = []
    for i, v in enumerate(views):
        irr, _ = glared_irradiance(v, c)
        irr = irr * relative_illumination(irr.shape[1], irr.shape[2], cfg.optics, v.focal_px)
        prep = cam.prepare_irradiance(irr)
        p = CameraParams.default()
        if auto:
            p = cam.auto_converge(prep, p.replace(auto_exposure=True, auto_white_balance=True), seed=i)
        img = cam.capture(prep, p, seed=i).images[0]
        out.append(img.permute(1, 2, 0).numpy())
    return out


def measure(imgs: list[np.ndarray], jpeg: bool = False) -> dict:
    """The statistics of a set of captures (real or simulated), the halo profile and the structure
    statistics included; ``jpeg``: encode each as the real captures were (JPEG quality 95, 4:2:0)
    before measuring the structure (simulated frames)."""
    out = summarise([image_stats(im) for im in imgs])
    out["halo"] = halo_of(imgs)
    out["lamp_length"], out["lamp_width"], _ = median_blown_axes(imgs)
    out.update(summarise_structure(jpeg_round_trip(im) if jpeg else im for im in imgs))
    return out


def stats_of(views: list[View], c: dict[str, float], auto: bool = False) -> dict:
    return measure(simulate(views, c, auto), jpeg=True)


def _log_err2(sim: float, ref: float) -> float:
    """Squared log-error, each capped at ``LOG_ERR_CAP``: a statistic the model cannot reach (a
    fraction the simulation leaves at 0) costs a bounded amount instead of ruling the fit."""
    return min(abs(math.log(max(sim, 1e-4) / ref)), LOG_ERR_CAP) ** 2


def loss_of(sim: dict, ref: dict, detail_weight: float = 0.0, outer_dark: bool = False,
            structure_weight: float = 0.0) -> float:
    err = sum(w * _log_err2(sim[n], ref[n]) for n, w in WEIGHTS.items())
    if structure_weight:
        err += structure_weight * sum(_log_err2(sim[n], ref[n]) for n in STRUCTURE if np.isfinite(sim[n]))
    if outer_dark:
        err += OUTER_DARK_WEIGHT * _log_err2(sim["frac_dark_outer"], ref["frac_dark_outer"])
    if detail_weight:
        err += detail_weight * _log_err2(sim["detail"], ref["detail"])
    if sim.get("halo") and ref.get("halo"):
        err += HALO_WEIGHT * sum(_log_err2(max(a, 1.0), b) for a, b in zip(sim["halo"], ref["halo"]))
    return err


def fit(views: list[View], ref: dict[str, float], lamp0: float, fit_lamp: bool, fit_gamma: bool,
        start: dict[str, float], max_evals: int, fit_ambient: bool = False,
        detail_weight: float = 0.0, fit_vignetting: bool = False,
        structure_weight: float = 0.0, ref_auto: dict | None = None, auto_weight: float = 0.0,
        fit_halo: bool = False, fit_glare: bool = True
        ) -> tuple[dict[str, float], dict[str, float], float]:
    """Bounded Nelder–Mead on (log K, η[, γ_ref][, log L][, log ambient scale][, n][, η_h]); returns
    constants, statistics, loss. With ``auto_weight`` the auto condition's statistics against
    ``ref_auto`` enter the loss too (the same terms, times that weight): the camera's own
    auto-exposure sees where the light falls as the default options cannot."""
    from scipy.optimize import minimize

    k_gamma = 1 + int(fit_glare)           # z: log K[, η][, γ_ref][, log L][, log amb][, n][, η_h]
    k_lamp = k_gamma + int(fit_gamma)
    k_amb = k_lamp + int(fit_lamp)
    k_vig = k_amb + int(fit_ambient)
    k_halo = k_vig + int(fit_vignetting)

    def unpack(z):
        return {"radiometric_constant": math.exp(z[0]),
                "glare_fraction": z[1] if fit_glare else start["glare_fraction"],
                "gamma_reference": z[k_gamma] if fit_gamma else start["gamma_reference"],
                "lamp_radiance": math.exp(z[k_lamp]) if fit_lamp else start.get("lamp_radiance", lamp0),
                "ambient_scale": math.exp(z[k_amb]) if fit_ambient else start.get("ambient_scale", 1.0),
                "glare_tint": start.get("glare_tint", (1.0, 1.0, 1.0)),
                "lamp_colour_raw": start.get("lamp_colour_raw", (1.0, 1.0, 1.0)),
                "vignetting_exponent": z[k_vig] if fit_vignetting else vignetting_of(start),
                "halo_fraction": z[k_halo] if fit_halo else start.get("halo_fraction", 0.0)}

    def loss(z):
        c = unpack(z)
        s = stats_of(views, c)
        err = loss_of(s, ref, detail_weight, fit_vignetting, structure_weight)
        if auto_weight and ref_auto is not None:
            sa = stats_of(views, c, auto=True)
            err += auto_weight * loss_of(sa, ref_auto, detail_weight, fit_vignetting, structure_weight)
            print(f"  auto: edges {sa['edges']:.3f} noise {sa['noise']:.2f} far {sa['far_p50']:.0f}/"
                  f"{sa['far_p90']:.0f} mean Y {sa['mean_y']:5.1f} clipped {sa['frac_clipped']:.4f} "
                  f"dark {sa['frac_dark']:.4f} dark outer {sa['frac_dark_outer']:.3f}", flush=True)
        print(f"  edges {s['edges']:.3f} noise {s['noise']:.2f} far {s['far_p50']:.0f}/"
              f"{s['far_p90']:.0f}  K={c['radiometric_constant']:9.0f} eta={c['glare_fraction']:.3f} "
              f"n={c['vignetting_exponent']:.2f} dark outer {s['frac_dark_outer']:.3f} "
              f"gref={c['gamma_reference']:.2f} L={c['lamp_radiance']:7.2f} amb={c['ambient_scale']:.2f} "
              f"eta_h={c['halo_fraction']:.3f} "
              f"mean Y {s['mean_y']:5.1f} detail {s['detail']:.2f} "
              f"clipped {s['frac_clipped']:.4f} dark {s['frac_dark']:.4f} median {s['median_y']:5.1f} "
              f"std {s['std_y']:5.1f} halo {[round(h) if math.isfinite(h) else None for h in s['halo']]}  loss {err:.4f}", flush=True)
        return err

    z0, bounds, steps = [math.log(start["radiometric_constant"])], [(math.log(10.0), math.log(1e8))], [0.7]
    if fit_glare:
        z0.append(start["glare_fraction"])
        bounds.append((0.005, ETA_MAX))
        steps.append(0.08)
    if fit_gamma:
        z0.append(start["gamma_reference"])
        bounds.append((2.0, 4.5))
        steps.append(0.5)
    if fit_lamp:
        z0.append(math.log(start.get("lamp_radiance", lamp0)))
        bounds.append((math.log(lamp0 / 30), math.log(lamp0 * 30)))
        steps.append(0.7)
    if fit_ambient:
        z0.append(math.log(start.get("ambient_scale", 1.0)))
        bounds.append((math.log(1 / 30), math.log(100)))
        steps.append(0.7)
    if fit_vignetting:
        z0.append(vignetting_of(start))
        bounds.append(VIGNETTING_BOUNDS)
        steps.append(-0.8)
    if fit_halo:
        z0.append(start.get("halo_fraction", 0.0) or HALO_START)
        bounds.append((0.0, ETA_MAX))
        steps.append(0.1)
    simplex = np.vstack([z0] + [np.asarray(z0) + np.eye(len(z0))[i] * steps[i] for i in range(len(z0))])
    res = minimize(loss, z0, method="Nelder-Mead", bounds=bounds,
                   options={"maxfev": max_evals, "xatol": 1e-3, "fatol": 1e-5, "initial_simplex": simplex})
    c = unpack(res.x)
    return c, stats_of(views, c), float(res.fun)


def fit_colour(views: list[View], ref: dict[str, float], c: dict[str, float], max_evals: int
               ) -> dict[str, float]:
    """The lamp's colour as this camera sees it: factors (red, 1, blue) on the lamp's light in
    camera raw that match the colour of the mid-tones of the reference images (their pink cast is
    the lamp's light, direct and scattered, under the fixed 4600 K white balance)."""
    from scipy.optimize import minimize

    def loss(z):
        s = stats_of(views, dict(c, lamp_colour_raw=(math.exp(z[0]), 1.0, math.exp(z[1]))))
        err = (math.log(s["red_green"] / ref["red_green"]) ** 2
               + math.log(s["blue_green"] / ref["blue_green"]) ** 2)
        print(f"  lamp colour ({math.exp(z[0]):.3f}, 1, {math.exp(z[1]):.3f})  R/G {s['red_green']:.3f} "
              f"B/G {s['blue_green']:.3f}  loss {err:.5f}", flush=True)
        return err

    t0 = c.get("lamp_colour_raw", (1.0, 1.0, 1.0))
    z0 = [math.log(t0[0]), math.log(t0[2])]
    res = minimize(loss, z0, method="Nelder-Mead", bounds=[(math.log(0.2), math.log(8.0))] * 2,
                   options={"maxfev": max_evals, "xatol": 1e-3, "fatol": 1e-6,
                            "initial_simplex": np.array([z0, [z0[0] + 0.5, z0[1]], [z0[0], z0[1] + 0.5]])})
    return dict(c, lamp_colour_raw=(round(math.exp(res.x[0]), 4), 1.0, round(math.exp(res.x[1]), 4)))


def lamp_rgb(values: dict, base: tuple[float, float, float] = (1.0, 1.0, 1.0)
             ) -> tuple[float, float, float]:
    """The scene's lamp radiance (linear sRGB, as `<default name="lamp_radiance">`) whose light has
    the fitted raw colour: M⁻¹ · diag(colour) · M · base, times the fitted radiance. ``base`` is the
    lamp the renders had per unit of the fit's lamp part: grey for a grey-lamp render, the scene's
    own colour for a render of the scene as it ships."""
    m = np.asarray(preset("d435").isp.camera_matrix, dtype=np.float64)
    raw = np.asarray(values.get("lamp_colour_raw", (1.0, 1.0, 1.0))) * (m @ np.asarray(base, dtype=np.float64))
    rgb = np.linalg.solve(m, raw) * values["lamp_radiance"]
    return tuple(float(v) for v in rgb)


# ------------------------------------------------------------------------------------- loading
def load_hdrs(folder: Path, limit: int | None) -> tuple[list[np.ndarray], list[dict]]:
    from glowsim.imageio import read_exr

    dirs = sorted(p for p in Path(folder).glob("view_*") if (p / "hdr.exr").exists())[:limit]
    if not dirs:
        sys.exit(f"calibrate: no view_*/hdr.exr in {folder}")
    metas = [json.loads((d / "meta.json").read_text()) for d in dirs]
    return [read_exr(d / "hdr.exr") for d in dirs], metas


def focal_lengths(metas: list[dict], hdrs: list[np.ndarray]) -> list[float | None]:
    """Each view's focal length in pixels at the width its HDR has (from its ``meta.json``, by the
    package's one rule, `focal_px_from_meta`)."""
    from glowsim.sensor.camera import focal_px_from_meta

    return [focal_px_from_meta(m, h.shape[1]) for m, h in zip(metas, hdrs)]


def scene_lamp_radiance(scene: Path) -> str:
    m = re.search(r'<default\s+name="lamp_radiance"\s+value="([^"]+)"', scene.read_text())
    if not m:
        sys.exit(f"calibrate: {scene} has no <default name=\"lamp_radiance\" .../>")
    return m.group(1)


def lamp_scale(value: str) -> float:
    """The radiance a render's lamp had, as the unit of the fit's lamp part: a grey value as it is;
    a colour (the scene's calibrated lamp) counts as 1, so the lamp part is its light as rendered."""
    parts = [float(v) for v in value.split(",")]
    return parts[0] if len(parts) == 1 else 1.0


def render_lamp_scale(metas: list[dict], scene: Path = SCENE) -> float:
    """`lamp_scale` of the lamp a render folder's views were rendered with (their `params`), the
    scene's own when they name none."""
    return lamp_scale(str(metas[0].get("params", {}).get("lamp_radiance", scene_lamp_radiance(scene))))


def preset_halo(optics) -> tuple[float, float] | None:
    """The wide haze's (radius px, exponent) of an OpticsConfig, as `split_views` takes it; None
    when its share is 0 (the views then carry no haze)."""
    return (optics.halo_px, optics.halo_exponent) if optics.halo_fraction else None


GREY_LAMP = 100.0


def paper_poses(count: int, seed: int) -> list:
    """``count`` views drawn as the `paper` protocol draws its own (band, look-at target), from
    ``seed``: the calibration views are the benchmark's kind of view."""
    from glowsim.bench.protocol import load_protocol
    from glowsim.bench.renders import protocol_poses

    proto = load_protocol("paper")
    views = dataclasses.replace(proto.views, count=count, seed=seed)
    return protocol_poses(dataclasses.replace(proto, views=views))


def protocol_renders(name: str) -> Path:
    """The bench's render folder of a protocol's views of the benchmark scene (what `glowsim
    bench --protocol NAME` renders and reuses)."""
    from glowsim.bench.protocol import load_protocol
    from glowsim.bench.renders import ensure_renders
    from glowsim.scene.load import read_spec

    proto = load_protocol(name)
    scene = REPO / proto.scenes[0]
    return ensure_renders(proto, scene, read_spec(scene).content_hash, progress=True)


def paper_view_renders(scene: Path, out: Path, count: int, params: dict | None = None) -> Path:
    """The first `count` views of the `paper` protocol rendered from `scene` as the protocol
    renders them (its render seed, spp, resolution, depth and denoising), with `params`, into
    `out` (the render cache reuses them)."""
    from glowsim.bench.protocol import load_protocol
    from glowsim.bench.renders import protocol_poses
    from glowsim.scene.render import render_scene

    proto = load_protocol("paper")
    return Path(render_scene(scene, out, views=protocol_poses(proto)[:count], seed=proto.seed("render"),
                             spp=proto.render.spp, resolution=tuple(proto.render.resolution),
                             max_depth=proto.render.max_depth, denoise=proto.render.denoise,
                             params=params or {}))


def tuples(values: dict) -> dict:
    """A result.json's constants with its JSON lists back as tuples (the glare's tint, the lamp's
    raw colour)."""
    return {k: (tuple(v) if isinstance(v, list) else v) for k, v in values.items()}


def paper_denoise() -> bool:
    """Whether the `paper` protocol's renders are denoised (its [render] denoise)."""
    from glowsim.bench.protocol import load_protocol

    return bool(getattr(load_protocol("paper").render, "denoise", False))


def render_pair(work: Path, views: int, spp: int, seed: int, scene_lamp: bool = False,
                scene: Path = SCENE) -> tuple[Path, Path]:
    """The views with the lamp and without it. For a fit the lamp is grey, of known radiance (the
    fit scales its light per raw channel: the lamp's colour); with `scene_lamp` it is the scene's
    own calibrated lamp (to check the calibration on the scene as it ships, `--no-fit`)."""
    from glowsim.scene.render import render_scene

    poses, dn = paper_poses(views, seed), paper_denoise()
    params = {} if scene_lamp else {"lamp_radiance": GREY_LAMP}
    lit = render_scene(scene, work / ("lit_scene" if scene_lamp else "lit"), views=poses, seed=seed,
                       spp=spp, params=params, denoise=dn)
    dark = render_scene(scene, work / "ambient", views=poses, seed=seed, spp=spp,
                        params={"lamp_radiance": 0}, denoise=dn)
    return lit, dark


# -------------------------------------------------------------------------------------- outputs
def far_crop(img: np.ndarray, w: int = 320, h: int = 240) -> np.ndarray:
    """A full-resolution w×h crop of the frame's corner farthest from the lamp (the blown-out
    region's centroid; the frame centre when nothing is blown out): the table away from it."""
    from glowsim.sensor.stats import blown_out

    H, W = img.shape[:2]
    ys, xs = np.nonzero(blown_out(img))
    cy, cx = (ys.mean(), xs.mean()) if len(ys) else (H / 2, W / 2)
    y0 = 0 if cy > H / 2 else H - h
    x0 = 0 if cx > W / 2 else W - w
    return img[max(0, y0):max(0, y0) + h, max(0, x0):max(0, x0) + w]


def figure(rows: dict[str, list[np.ndarray]], path: Path) -> None:
    """Per condition: a row of four 320×240 thumbnails, each with its structure statistics under
    it (the simulated ones after the JPEG round trip the real captures had), and a row of the same
    frames' full-resolution crops of the table away from the lamp. Columns at matching poses (the
    real folders pair by time stamp; the simulated views are the benchmark's, so poses are similar
    in kind, not identical)."""
    from PIL import Image, ImageDraw

    tw, th, pad, head, foot = 320, 240, 4, 22, 16
    n = min(4, *(len(v) for v in rows.values()))
    block = 2 * th + head + 2 * foot
    sheet = Image.new("RGB", (n * (tw + pad) + pad, len(rows) * block + pad), "white")
    draw = ImageDraw.Draw(sheet)
    for row, (label, imgs) in enumerate(rows.items()):
        y0 = row * block
        draw.text((pad, y0 + 5), f"{label} (below: full-resolution crop away from the lamp)",
                  fill="black")
        picks = np.linspace(0, len(imgs) - 1, n).round().astype(int)
        for j, k in enumerate(picks):
            x = pad + j * (tw + pad)
            img = imgs[k] if label.startswith("real") else jpeg_round_trip(imgs[k])
            sheet.paste(Image.fromarray(img).resize((tw, th), Image.BILINEAR), (x, y0 + head))
            st = structure_stats(img)
            draw.text((x, y0 + head + th + 2),
                      f"edges {st.edges:.3f}  noise {st.noise:.2f}  far {st.far_p50:.0f}/"
                      f"{st.far_p90:.0f}  lamp {st.lamp_off:.2f}", fill="black")
            sheet.paste(Image.fromarray(np.ascontiguousarray(far_crop(img))),
                        (x, y0 + head + th + foot))
    path.parent.mkdir(parents=True, exist_ok=True)
    from glowsim.io import atomic_path

    with atomic_path(path) as tmp:
        sheet.save(tmp, format="PNG")


TOLERANCE = {"detail": ("rel", 0.20), "mean_y": ("rel", 0.20), "frac_clipped": ("rel", 0.20), "frac_dark": ("rel", 0.20),
             "frac_dark_outer": ("rel", 0.20),
             "red_green": ("abs", 0.10), "blue_green": ("abs", 0.10), "halo": ("rel", 0.20),
             "edges": ("rel", 0.30), "noise": ("rel", 0.30), "far_p50": ("rel", 0.30),
             "far_p90": ("rel", 0.30), "lamp_off": ("abs", 0.08),
             "lamp_length": ("rel", 0.20), "lamp_width": ("rel", 0.20)}


#: Statistics the table reports against the real ones without being a bar of the calibration (the
#: issue's bars are the others): the visible structure, and where the dark pixels are
REPORTED_ONLY = ("detail", "frac_dark_outer", "halo", "lamp_length", "lamp_width")


def comparison(ref: dict, sim: dict, ref_auto: dict, sim_auto: dict) -> list[dict]:
    """Every statistic, real against simulated, for both conditions, with its tolerance: ±20 %
    for luma and fractions and each halo ring, ±0.1 for the colour ratios."""
    rows = []
    for cond, r, m in (("default", ref, sim), ("auto", ref_auto, sim_auto)):
        names = [(n, r[n], m[n]) for n in ("mean_y", "frac_clipped", "frac_dark", "frac_dark_outer",
                                           "red_green", "blue_green", "detail", *STRUCTURE,
                                           "lamp_off", "lamp_length", "lamp_width")]
        names += [(f"halo {lo}-{hi} px", a, b) for (lo, hi), a, b in
                  zip(HALO_RINGS_PX, r["halo"] or [], m["halo"] or [])]
        for name, real_v, sim_v in names:
            kind, tol = TOLERANCE["halo" if name.startswith("halo") else name]
            err = (sim_v / real_v - 1.0) if kind == "rel" else (sim_v - real_v)
            rows.append({"condition": cond, "statistic": name, "real": round(float(real_v), 4),
                         "simulated": round(float(sim_v), 4),
                         "error": round(float(err), 4), "tolerance": f"±{tol:.0%}" if kind == "rel" else f"±{tol}",
                         "ok": bool(abs(err) <= tol),
                         "bar": name.split()[0] not in REPORTED_ONLY})
    return rows


def markdown_table(rows: list[dict]) -> str:
    lines = ["| condition | statistic | real | simulated | error | tolerance | within |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        err = f"{r['error']:+.1%}" if r["tolerance"].endswith("%") else f"{r['error']:+.3f}"
        within = "yes" if r["ok"] else "**no**"
        if not r.get("bar", True):
            within += " (reported)"
        lines.append(f"| {r['condition']} | {r['statistic']} | {r['real']:.3f} | {r['simulated']:.3f} | "
                     f"{err} | {r['tolerance']} | {within} |")
    return "\n".join(lines)


def write_preset(values: dict[str, float]) -> None:
    """Rewrite the calibrated block of glowsim/sensor/presets.py."""
    path = REPO / "glowsim" / "sensor" / "presets.py"
    text = path.read_text()
    for name, key in (("D435_RADIOMETRIC_CONSTANT", "radiometric_constant"),
                      ("D435_GLARE_FRACTION", "glare_fraction"), ("D435_GLARE_EXPONENT", "glare_exponent"),
                      ("D435_GLARE_CORE_PX", "glare_core_px"),
                      ("D435_GAMMA_REFERENCE", "gamma_reference"), ("D435_GLARE_TINT", "glare_tint"),
                      ("D435_VIGNETTING_EXPONENT", "vignetting_exponent"),
                      ("D435_HALO_FRACTION", "halo_fraction"), ("D435_HALO_PX", "halo_px"),
                      ("D435_HALO_EXPONENT", "halo_exponent")):
        value = values[key]
        literal = f"({', '.join(f'{v:.4g}' for v in value)})" if isinstance(value, tuple) else f"{value:.6g}"
        text, n = re.subn(rf"^{name} = .*$", f"{name} = {literal}", text, flags=re.M)
        if n != 1:
            sys.exit(f"calibrate: cannot find {name} in {path}")
    path.write_text(text)


def scene_ambient(scene: Path) -> tuple[float, float, float]:
    """The scene's room light, linear sRGB (a grey value as three equal ones)."""
    m = re.search(r'<default\s+name="ambient"\s+value="([^"]+)"', scene.read_text())
    if not m:
        sys.exit(f"calibrate: {scene} has no <default name=\"ambient\" .../>")
    v = [float(x) for x in m.group(1).split(",")]
    if len(v) not in (1, 3):
        sys.exit(f"calibrate: {scene}: ambient {m.group(1)!r} is neither a grey value nor an RGB triple")
    return (v[0],) * 3 if len(v) == 1 else (v[0], v[1], v[2])


def write_scene(values: dict, scene: Path, base: tuple[float, float, float],
                ambient0: tuple[float, float, float], k_camera: float
                ) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """Put the fitted light into the scene file with the camera's radiometric constant held at
    ``k_camera`` (the preset's): a render is linear in its emitters and the camera in K, so K·L
    is what the fit determines, and holding K keeps every other scene's exposure as it was. The
    lamp becomes ``lamp_rgb(values, base)`` × K_fit / k_camera, the room's ambient ``ambient0`` ×
    the fitted factor × K_fit / k_camera. Returns (lamp, ambient) as written."""
    f = values["radiometric_constant"] / k_camera
    lamp = tuple(v * f for v in lamp_rgb(values, base))
    amb = tuple(a * values.get("ambient_scale", 1.0) * f for a in ambient0)
    text = scene.read_text()
    text, n1 = re.subn(r'(<default\s+name="lamp_radiance"\s+value=")[^"]+(")',
                       lambda m: m.group(1) + ", ".join(f"{v:.4g}" for v in lamp) + m.group(2), text)
    text, n2 = re.subn(r'(<default\s+name="ambient"\s+value=")[^"]+(")',
                       lambda m: m.group(1) + ", ".join(f"{v:.4g}" for v in amb) + m.group(2), text)
    if n1 != 1 or n2 != 1:
        sys.exit(f"calibrate: cannot find the lamp_radiance and ambient defaults in {scene}")
    scene.write_text(text)
    values["radiometric_constant"] = k_camera
    values["ambient_scale"] = 1.0
    return lamp, amb


def stated_loss(views: list[View], values: dict, ref: dict, ref_auto: dict, args) -> float:
    """The loss as the main fit states it, at fixed constants: the default condition's terms and,
    with --fit-auto W, W times the auto condition's."""
    loss = loss_of(stats_of(views, values), ref, args.fit_detail, args.fit_vignetting, args.fit_structure)
    if args.fit_auto:
        loss += args.fit_auto * loss_of(stats_of(views, values, auto=True), ref_auto,
                                        args.fit_detail, args.fit_vignetting, args.fit_structure)
    return loss


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    src = ap.add_mutually_exclusive_group(required=True)
    src.add_argument("--render", type=Path, help="glowsim render folder of the benchmark scene")
    src.add_argument("--protocol", help="the views of this protocol (e.g. paper: all 83), from the "
                                        "bench's render folder, rendered if missing")
    src.add_argument("--render-views", type=int, help="render this many views (twice) into --work")
    src.add_argument("--synthetic", type=int, help="use this many synthetic stand-in views")
    ap.add_argument("--ambient-render", type=Path, help="the same views rendered with lamp_radiance=0")
    ap.add_argument("--scene", type=Path, default=SCENE,
                    help="the scene to render (default: the benchmark scene; others for ablations)")
    ap.add_argument("--work", type=Path, default=REPO / "out" / "calibration")
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--seed", type=int, default=2024)
    ap.add_argument("--views", type=int, default=None, help="use at most this many views")
    ap.add_argument("--reference", type=Path, default=REFERENCE)
    ap.add_argument("--max-evals", type=int, default=120)
    ap.add_argument("--out", type=Path, default=REPO / "benchmarks" / "calibration" / "result.json")
    ap.add_argument("--figure", type=Path, default=REPO / "docs" / "figures" / "sensor_calibration.png")
    ap.add_argument("--write-preset", action="store_true", help="write the fit into presets.py")
    ap.add_argument("--write-scene", action="store_true",
                    help="with --write-preset: write the fitted lamp and ambient into the scene file "
                         "and keep the preset's radiometric constant (every other scene's exposure "
                         "stays as it was)")
    ap.add_argument("--fit-lamp", action="store_true", help="fit the lamp radiance too (needs --ambient-render)")
    ap.add_argument("--fit-gamma", action="store_true", help="fit isp.gamma_reference too")
    ap.add_argument("--fit-ambient", action="store_true",
                    help="fit the room's ambient light too (a factor on the scene's; needs --ambient-render)")
    ap.add_argument("--fit-detail", type=float, default=0.0, metavar="W",
                    help="weight of the detail statistic in the loss (default 0: reported only)")
    ap.add_argument("--fit-structure", type=float, default=0.0, metavar="W",
                    help="weight W on each structure statistic (edges, noise, far p50 / p90) in the loss")
    ap.add_argument("--halo", type=float, nargs=2, default=None, metavar=("RADIUS_PX", "EXPONENT"),
                    help="fit a second, wide glare component of this shape too (its share η_h)")
    ap.add_argument("--fit-auto", type=float, default=0.0, metavar="W",
                    help="put the auto condition's statistics in the loss too, with weight W")
    ap.add_argument("--fit-vignetting", action="store_true",
                    help="fit the lens's relative illumination cos^n θ too, with the dark fraction of "
                         "the frame's edges and corners (beyond 0.75 of the half diagonal) in the loss")
    ap.add_argument("--hold-camera", action="store_true",
                    help="hold the camera (the glare's share and shape, the vignetting) at the preset: "
                         "only the scene's light (K·L, and with --fit-ambient the room's) moves, so "
                         "the data set and the detector trained through the camera stay valid")
    ap.add_argument("--no-tint", action="store_true", help="keep the lamp grey (no colour fit)")
    ap.add_argument("--colour-only", action="store_true",
                    help="fit only the lamp's colour, at the constants of --start-from --start-all "
                         "(after a change of the scene's surfaces, whose colour the lamp's was fitted through)")
    ap.add_argument("--start-from", type=Path, default=None,
                    help="start the fit from the lamp radiance and colour of an earlier result.json")
    ap.add_argument("--start-all", action="store_true",
                    help="with --start-from: start from its K, η and ambient factor too")
    ap.add_argument("--no-fit", action="store_true",
                    help="fit nothing: measure the preset and the scene as they are (table, figure)")
    ap.add_argument("--apply", type=Path, default=None, metavar="RESULT",
                    help="fit nothing: measure the constants of an earlier result.json (its glare's "
                         "shape too) and, with --write-preset [--write-scene], write them")
    ap.add_argument("--sensor", action="append", default=[], metavar="optics.FIELD=VALUE",
                    help="with --no-fit: measure the preset with this optics constant changed, an "
                         "ablation of the glare or the vignetting (repeatable; fields: "
                         + ", ".join(NO_FIT_OPTICS) + "), e.g. optics.halo_exponent=8")
    ap.add_argument("--beta", type=float, nargs="+", default=None,
                    help=f"glare tail exponents to try (default: {BETAS})")
    ap.add_argument("--core-px", type=float, nargs="+", default=None,
                    help=f"glare core radii to try, px at 640 wide (default: {CORES})")
    args = ap.parse_args()
    if args.colour_only and (not (args.start_from and args.start_all) or args.no_fit or args.no_tint):
        sys.exit("calibrate: --colour-only needs --start-from FILE --start-all (the constants it "
                 "keeps), and neither --no-fit nor --no-tint")
    if args.apply is not None and (args.no_fit or args.colour_only):
        sys.exit("calibrate: --apply measures an earlier result's constants; drop --no-fit and --colour-only")
    applied = None
    if args.apply is not None:
        try:
            applied = json.loads(args.apply.read_text())["fitted"]
        except (OSError, ValueError, KeyError, TypeError) as e:
            sys.exit(f"calibrate: --apply {args.apply}: not a calibrate.py result.json with its "
                     f"\"fitted\" constants ({e.__class__.__name__})")
    if args.sensor and not args.no_fit:
        sys.exit("calibrate: --sensor changes the preset that --no-fit measures; add --no-fit")
    try:
        changes = dict(parse_change(t) for t in args.sensor)
    except SensorInputError as exc:
        sys.exit(f"calibrate: --sensor {exc}")
    for key in changes:
        if key not in {f"optics.{name}" for name in NO_FIT_OPTICS}:
            sys.exit(f"calibrate: --sensor {key}: --no-fit measures only the glare and the vignetting; "
                     f"change one of optics.{', optics.'.join(NO_FIT_OPTICS)}")
    if args.halo is not None and min(args.halo) <= 0:
        sys.exit(f"calibrate: --halo {args.halo[0]:g} {args.halo[1]:g}: the halo's radius and "
                 "exponent must both be positive (e.g. --halo 150 3)")
    torch.manual_seed(0)
    t0 = time.perf_counter()

    real = reference_images(args.reference)
    ref = measure(real)
    real_auto = reference_images(args.reference.parent / AUTO_REFERENCE.name)
    ref_auto = measure(real_auto)
    print(f"reference ({ref['images']} images): mean Y {ref['mean_y']:.1f}, clipped "
          f"{ref['frac_clipped']:.4f}, dark {ref['frac_dark']:.4f}, median Y {ref['median_y']:.1f}, "
          f"std Y {ref['std_y']:.1f} (README: {README_STATS})")

    scene = args.scene
    if not scene.is_file():
        sys.exit(f"calibrate: no scene file {scene}; pass an existing Mitsuba XML with --scene")
    source: dict = {}
    if args.synthetic:
        from glowsim.sensor.synthetic import backlit_hdr

        lamp0 = 100.0
        hdrs = [backlit_hdr(480, 640, seed=i, lamp_radiance=lamp0) for i in range(args.synthetic)]
        ambients = [backlit_hdr(480, 640, seed=i, lamp_radiance=0.0, ambient=0.02) for i in range(args.synthetic)]
        focal = [None] * len(hdrs)
        source = {"synthetic_views": args.synthetic, "note": "stand-in, not the benchmark scene"}
    else:
        render_dir, ambient_dir = args.render, args.ambient_render
        if args.protocol:
            render_dir = protocol_renders(args.protocol)
        if args.render_views:
            render_dir, ambient_dir = render_pair(args.work, args.render_views, args.spp, args.seed,
                                                  scene_lamp=args.no_fit, scene=scene)
        hdrs, metas = load_hdrs(render_dir, args.views)
        lamp0 = render_lamp_scale(metas, scene)
        ambients = load_hdrs(ambient_dir, args.views)[0] if ambient_dir else None
        if ambients is not None and len(ambients) != len(hdrs):
            sys.exit("calibrate: the two renders have different numbers of views")
        focal = focal_lengths(metas, hdrs)
        source = {"render": str(render_dir), "ambient_render": str(ambient_dir) if ambient_dir else None,
                  "scene_hash": metas[0].get("scene_hash"), "spp": metas[0].get("spp"),
                  "views": len(hdrs), "scene_lamp_radiance": lamp0}
    if len(hdrs) < 20:
        print(f"calibrate: warning: {len(hdrs)} views; the medians need at least 20 to be stable")

    d = preset("d435").replace(**changes)     # --sensor: an ablation of the preset (--no-fit only)
    start = {"radiometric_constant": d.pixel.radiometric_constant,
             "glare_fraction": min(max(d.optics.glare_fraction, 0.02), ETA_MAX * 0.9),
             "gamma_reference": d.isp.gamma_reference, "lamp_radiance": lamp0,
             "glare_tint": (1.0, 1.0, 1.0)}
    if args.start_from:
        earlier = json.loads(args.start_from.read_text())["fitted"]
        start.update({k: v for k, v in tuples(earlier).items()
                      if k in ("lamp_radiance", "lamp_colour_raw")
                      or (args.start_all and k in ("radiometric_constant", "glare_fraction", "halo_fraction",
                                                   "ambient_scale", "vignetting_exponent"))})
    if args.hold_camera:            # the camera as it ships; the fit moves the scene's light only
        if args.fit_vignetting or args.halo is not None or args.beta or args.core_px:
            sys.exit("calibrate: --hold-camera holds the glare and the vignetting; drop --fit-vignetting, "
                     "--halo, --beta and --core-px")
        start.update(glare_fraction=d.optics.glare_fraction, halo_fraction=d.optics.halo_fraction,
                     glare_tint=tuple(d.optics.glare_tint),
                     vignetting_exponent=d.optics.vignetting_exponent)
        args.beta, args.core_px = [d.optics.glare_exponent], [d.optics.glare_core_px]
    best = None
    if args.no_fit:                 # evaluate the preset as it is: the table and the figure
        beta = d.optics.glare_exponent
        views = split_views(hdrs, ambients, lamp0, focal, beta, d.optics.glare_core_px,
                            preset_halo(d.optics))
        values = dict(start, glare_exponent=beta, glare_core_px=d.optics.glare_core_px,
                      halo_fraction=d.optics.halo_fraction, halo_px=d.optics.halo_px,
                      halo_exponent=d.optics.halo_exponent,
                      glare_fraction=d.optics.glare_fraction, glare_tint=tuple(d.optics.glare_tint),
                      vignetting_exponent=d.optics.vignetting_exponent)
        sim = stats_of(views, values)
        best = (values, sim, loss_of(sim, ref, args.fit_detail, args.fit_vignetting,
                                     args.fit_structure), views)
    if args.colour_only:            # the start's constants, its glare shape; only the colour moves
        fitted = json.loads(args.start_from.read_text())["fitted"]
        shape = {k: fitted[k] for k in ("glare_exponent", "glare_core_px", "halo_px", "halo_exponent")}
        halo = (shape["halo_px"], shape["halo_exponent"]) if start.get("halo_fraction") else None
        views = split_views(hdrs, ambients, lamp0, focal, shape["glare_exponent"],
                            shape["glare_core_px"], halo)
        values = dict(start, **shape)
        best = (values, None, float("nan"), views)
    if applied is not None:         # an earlier fit's constants, measured (and written) as they are
        values = tuples(applied)
        halo = (values["halo_px"], values["halo_exponent"]) if values.get("halo_fraction") else None
        views = split_views(hdrs, ambients, lamp0, focal, values["glare_exponent"],
                            values["glare_core_px"], halo)
        if abs(values.get("ambient_scale", 1.0) - 1.0) > 1e-9 and ambients is None:
            sys.exit(f"calibrate: --apply {args.apply}: its room light is scaled "
                     f"(ambient_scale {values['ambient_scale']:.4g}); give the views' lamp-off "
                     "render with --ambient-render")
        best = (values, None, stated_loss(views, values, ref, ref_auto, args), views)
    grid = [] if (args.no_fit or args.colour_only or applied is not None) else [(b, r) for b in (args.beta or BETAS)
                                                          for r in (args.core_px or CORES)]
    for beta, core in grid:
        print(f"glare exponent {beta}, core {core} px:")
        views = split_views(hdrs, ambients, lamp0, focal, beta, core, args.halo)
        values, sim, loss = fit(views, ref, lamp0, args.fit_lamp and ambients is not None,
                                args.fit_gamma, start, args.max_evals,
                                args.fit_ambient and ambients is not None, args.fit_detail,
                                args.fit_vignetting, args.fit_structure, ref_auto, args.fit_auto,
                                args.halo is not None, fit_glare=not args.hold_camera)
        values.update(glare_exponent=beta, glare_core_px=core, **halo_shape(args.halo))
        print(f"  -> loss {loss:.4f}")
        if best is None or loss < best[2]:
            best = (values, sim, loss, views)
    values, sim, loss, views = best
    if args.colour_only:
        print("lamp colour:")
        values = fit_colour(views, ref, values, args.max_evals)
        loss = stated_loss(views, values, ref, ref_auto, args)
    elif not (args.no_tint or args.no_fit or applied is not None):
        print(f"lamp colour (glare exponent {values['glare_exponent']}):")
        values = fit_colour(views, ref, values, args.max_evals // 2)
        print("refit with the lamp colour:")
        beta, core = values["glare_exponent"], values["glare_core_px"]
        values, sim, loss = fit(views, ref, lamp0, args.fit_lamp and ambients is not None,
                                args.fit_gamma, values, args.max_evals // 2,
                                args.fit_ambient and ambients is not None, args.fit_detail,
                                args.fit_vignetting, args.fit_structure, ref_auto, args.fit_auto,
                                args.halo is not None, fit_glare=not args.hold_camera)
        values.update(glare_exponent=beta, glare_core_px=core, **halo_shape(args.halo))
    sim_imgs, auto_imgs = simulate(views, values), simulate(views, values, auto=True)
    sim, sim_auto = measure(sim_imgs, jpeg=True), measure(auto_imgs, jpeg=True)  # the figure's
    table = comparison(ref, sim, ref_auto, sim_auto)
    ok = all(row["ok"] for row in table if row["bar"])     # the calibration's bars
    result = {"reference": ref, "reference_auto": ref_auto, "readme": README_STATS,
              "readme_auto": AUTO_README, "simulated": sim, "simulated_auto": sim_auto,
              "table": table, "all_within_tolerance": ok, "loss": loss, "fitted": values, "fixed": {
                  "options": CameraParams.default().to_dict(),
                  "auto": dataclasses.asdict(d.auto)},
              "source": source, "seconds": round(time.perf_counter() - t0, 1),
              "command": "python " + " ".join(sys.argv)}
    from glowsim.io import write_json_atomic

    write_json_atomic(args.out, result)
    figure({"real D435, default options": real, "glowsim, default options": sim_imgs,
            "real D435, auto-exposure + auto white balance": real_auto,
            "glowsim, auto-exposure + auto white balance": auto_imgs}, args.figure)
    print(markdown_table(table))
    print(json.dumps({"fitted": values, "all_within_tolerance": ok}, indent=2))
    if args.write_preset:
        if args.synthetic:
            sys.exit("calibrate: not writing a preset fitted to synthetic views")
        if args.write_scene:
            scene_lamp = [float(v) for v in scene_lamp_radiance(scene).split(",")]
            base = tuple(scene_lamp) if (lamp0 == 1.0 and len(scene_lamp) == 3) else (1.0, 1.0, 1.0)
            lamp, amb = write_scene(values, scene, base, scene_ambient(scene),
                                    d.pixel.radiometric_constant)
            print(f"wrote lamp_radiance {', '.join(f'{v:.4g}' for v in lamp)} and ambient "
                  f"{', '.join(f'{v:.4g}' for v in amb)} "
                  f"into {scene}")
        write_preset(values)
        print("wrote the calibrated constants into glowsim/sensor/presets.py")
    if not (args.no_fit or (args.write_preset and args.write_scene)):
        scene_lamp = [float(v) for v in scene_lamp_radiance(scene).split(",")]
        own = lamp0 == 1.0 and len(scene_lamp) == 3    # the scene's own lamp, as rendered
        rgb = ", ".join(f"{v:.4g}" for v in lamp_rgb(values, tuple(scene_lamp) if own else (1.0, 1.0, 1.0)))
        print(f'set the scene\'s lamp: <default name="lamp_radiance" value="{rgb}"/>')
        if abs(values.get("ambient_scale", 1.0) - 1.0) > 0.005:
            print(f"scale the scene's ambient by {values['ambient_scale']:.4g}")


if __name__ == "__main__":
    main()
