"""`glowsim data make`: the in-distribution training set (the role COCO plays in the paper).

For each of ceil(N / views_per_scene) members of the in-distribution scene family (normally lit
tables, random layouts, colours and lights; `glowsim.scene.family`, variant "train"):

1. write the member's scene XML and render `views_per_scene` random hemisphere views at 640×480
   (low spp: the 2×2 mean below quarters the path-tracing variance again);
2. per view, let the camera's auto-exposure and auto white balance converge from the device
   defaults, then perturb the converged options a little (`PERTURBATIONS`: ±~0.3 EV of exposure,
   a few gain, brightness, contrast, saturation, gamma, sharpness and hue codes), draw a white-
   balance error (`glowsim.perception.wb_error`: the camera set to one of Afifi & Brown's WB
   presets under an illuminant drawn from tungsten to shade, off the Planckian locus too, or no
   error), and capture once with the auto white balance's gains times the error's cast;
3. reduce the 640×480 capture to the detector's 320×240 working size with the same 2×2 area mean
   the detector applies to a 640×480 input, and write an 8-bit PNG and its boxes (scaled by ½).

Why 320×240: the detector works at 320×240 (so it meets its speed targets on 2 CPU cores), and
captures are made at the camera's native 640×480 so sensor noise, optics and ISP are exactly
those of the benchmark's captures; storing the reduced image makes training 4× cheaper in I/O and
memory and is bit-for-bit what the detector sees (up to the final rounding to 8 bits).

Scenes are split into train/val (by scene, `val_fraction` of them). Everything is derived from
`--seed` through `glowsim.rng.derive_seed`, so a run is deterministic; an interrupted run resumes
where it stopped (finished scenes are kept in DIR/parts/, each part sealed with its content's
sha256 and recording its images' sha256: a damaged part or image is made again, never reused).
"""
from __future__ import annotations

import json
import math
import os
import shutil
import time
from collections import Counter
from dataclasses import asdict, dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

from glowsim.errors import UserError, warn
from glowsim.io import (damage_note, damaged_files, ensure_writable_dir, read_sealed_json, seal,
                        write_json_atomic)
from glowsim.perception.dataset import write_index, write_png
from glowsim.perception.detector import area_downscale
from glowsim.rng import derive_seed, generator
from glowsim.scene.classes import DEFAULT_CLASSES
# the camera a data set was captured through, by the digest of its preset's constants (the config's
# `camera_config`; weights entries and bench runs record the same digest)
from glowsim.sensor.presets import preset_digest as camera_digest

# (option, kind, sigma): "log" multiplies by exp(N(0, sigma)), "add" adds N(0, sigma) option units.
PERTURBATIONS: tuple[tuple[str, str, float], ...] = (
    ("exposure", "log", 0.2),
    ("gain", "add", 4.0),
    ("brightness", "add", 4.0),
    ("contrast", "add", 4.0),
    ("saturation", "add", 5.0),
    ("gamma", "add", 12.0),
    ("sharpness", "add", 6.0),
    ("hue", "add", 2.0),
)
# (The white balance is not perturbed here: each capture draws a white-balance error instead,
# `glowsim.perception.wb_error`, applied as gains by the camera's white-balance stage.)


#: How a capture's exposure is chosen. "frame": the camera's own auto-exposure converged on the
#: whole frame. "objects": a person exposing for the objects, as one does with a lamp in view (the
#: frame's auto-exposure is fooled by the lamp and leaves the objects black): from the converged
#: options, backlight compensation on or off at random, the exposure (then the gain, once the
#: exposure is at its limit) is stepped in EV until the median luma of the objects' pixels is
#: nearest OBJECT_TARGET_LUMA (a code drawn in OBJECT_TARGET_RANGE per view). The perturbation
#: follows either way.
METERING: tuple[str, ...] = ("frame", "objects")
#: Per-view target of object metering: the median object luma (0-255) is brought near a code in
#: this range (log-uniform), a spread of well and less well exposed frames.
OBJECT_TARGET_RANGE = (70.0, 160.0)
#: The EV steps object metering tries, relative to the converged exposure (2^k).
OBJECT_EV_STEPS: tuple[float, ...] = tuple(k / 2 for k in range(-4, 15))


@dataclass(frozen=True)
class DataConfig:
    images: int
    seed: int
    views_per_scene: int = 8
    spp: int = 16
    render_resolution: tuple[int, int] = (640, 480)
    resolution: tuple[int, int] = (320, 240)
    val_fraction: float = 0.1
    camera: str = "d435"
    family_variant: str = "train"
    max_depth: int = 6
    metering: str = "frame"
    #: The camera's view band (distance to the target in metres, elevation in degrees).
    radius: tuple[float, float] = (0.35, 0.60)
    elevation: tuple[float, float] = (40.0, 85.0)
    #: Probability that a capture trades exposure for analog gain (same brightness, the noise of
    #: a random gain: `trade_gain`).
    gain_trade: float = 0.0
    #: Denoise each render (OIDN with albedo and normal, as the benchmark's renders are:
    #: glowsim.scene.render.RenderSettings.denoise) before the camera sees it. Off in the data sets
    #: made before it; `make_dataset` turns it on.
    denoise: bool = False
    #: The size the camera captures at: the render upsampled by an integer factor (each render
    #: pixel a k×k block of the same radiance) before the camera model sees it, so that a render
    #: at the stored size passes through the camera at the benchmark's 640×480 — its glare, its
    #: per-pixel noise and clipping, then the detector's own area mean — at a fraction of the
    #: render and denoise cost. None: the render's own size.
    capture_resolution: tuple[int, int] | None = None

    @property
    def capture_size(self) -> tuple[int, int]:
        return tuple(self.capture_resolution or self.render_resolution)

    def validate(self) -> None:
        if self.images < 2:
            raise UserError(f"--images must be at least 2 (one per split), got {self.images}")
        if self.views_per_scene < 1:
            raise UserError(f"--views-per-scene must be positive, got {self.views_per_scene}")
        if not 0.0 < self.val_fraction < 1.0:
            raise UserError(f"--val-fraction must be in (0, 1), got {self.val_fraction}")
        rw, rh = self.render_resolution
        w, h = self.resolution
        from glowsim.scene.views import validate_band

        validate_band(self.radius, self.elevation)
        if not 0.0 <= self.gain_trade <= 1.0:
            raise UserError(f"--gain-trade must be a probability in [0, 1], got {self.gain_trade}")
        if self.metering not in METERING:
            raise UserError(f"unknown --metering {self.metering!r}", f"choose one of {', '.join(METERING)}")
        if rw % w or rh % h or rw // w != rh // h:
            raise UserError(f"render resolution {rw}x{rh} must be an integer multiple of the "
                            f"output resolution {w}x{h}", "use e.g. --resolution 320x240")
        cw, ch = self.capture_size
        if cw % rw or ch % rh or cw // rw != ch // rh:
            raise UserError(f"capture resolution {cw}x{ch} must be an integer multiple of the "
                            f"render resolution {rw}x{rh}",
                            "use e.g. --render-resolution 320x240 --capture-resolution 640x480")

    def to_dict(self) -> dict[str, Any]:
        from glowsim.perception import wb_error

        d = {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}
        # defaults added later are left out, so that data sets made before them still match
        for key, default in (("metering", "frame"), ("radius", [0.35, 0.60]),
                             ("elevation", [40.0, 85.0]), ("gain_trade", 0.0),
                             ("denoise", False), ("capture_resolution", None)):
            if d[key] == default:
                del d[key]
        # the white-balance errors change every capture: a folder made before them (with
        # ±250 K of white balance among the perturbations) does not match
        d["white_balance_error"] = wb_error.describe()
        # the camera's constants (a refit of the preset changes every capture): a folder made
        # through another camera is another data set, not one to resume
        d["camera_config"] = camera_digest(self.camera)
        return d


    @property
    def scenes(self) -> int:
        return math.ceil(self.images / self.views_per_scene)


def perturb(params: Any, rng: np.random.Generator) -> Any:
    """`params` (a CameraParams) with every option in PERTURBATIONS randomly moved (the white
    balance stays: see `glowsim.perception.wb_error`); the auto modes are switched off so the
    capture uses exactly these options."""
    changes: dict[str, Any] = {"auto_exposure": False, "auto_white_balance": False}
    for name, kind, sigma in PERTURBATIONS:
        v = float(getattr(params, name))
        changes[name] = v * math.exp(rng.normal(0.0, sigma)) if kind == "log" else v + rng.normal(0.0, sigma)
    return params.replace(**changes)


def trade_gain(params: Any, rng: np.random.Generator, pixel: Any) -> Any:
    """`params` with the exposure traded for analog gain: the gain drawn uniform over the device's
    range, the exposure scaled so that exposure x analog gain (`glowsim.sensor.pixel.analog_gain`
    of the camera's `pixel` config) is unchanged (within the exposure's limits) — the frame keeps
    its brightness and gets the shot and read noise of a random gain, as photos in a data set come
    from cameras at every ISO."""
    from glowsim.sensor.params import option
    from glowsim.sensor.pixel import analog_gain

    g_opt, e_opt = option("gain"), option("exposure")
    g = float(rng.uniform(g_opt.lo, g_opt.hi))
    amp = analog_gain(params.gain, pixel) * params.exposure
    e = min(max(amp / analog_gain(g, pixel), e_opt.lo), e_opt.hi)
    return params.replace(gain=g, exposure=e)


def split_scenes(n_scenes: int, val_fraction: float, seed: int) -> set[int]:
    """The scene indices that form the validation split (at least one, fewer than all)."""
    n_val = min(max(1, round(n_scenes * val_fraction)), n_scenes - 1) if n_scenes > 1 else 0
    return set(generator(derive_seed(seed, "data", "split")).permutation(n_scenes)[:n_val].tolist())


class Capturer:
    """The camera, loaded once: auto-exposure convergence, a change of options, one capture at
    the capture size (`DataConfig.capture_size`, by default the render's: 640×480; a smaller
    render is upsampled to it first), reduction to the working size by the detector's own k×k
    area mean.

    `mode` says which options the capture uses:
    - "perturbed": the auto-converged options, perturbed (`perturb`), with the auto white
      balance's gains times a drawn white-balance error's cast (`glowsim.perception.wb_error`)
      — the training distribution;
    - "default": the device defaults (`CameraParams.default()`, auto modes off), as the paper's
      "default parameters" captures;
    - a number f: the auto-converged options with the exposure multiplied by f (f = 1/16, 16: the
      strongly under- and over-exposed sets of the OOD experiment).
    """

    def __init__(self, cfg: DataConfig | None = None) -> None:
        from glowsim.sensor.camera import Camera
        from glowsim.sensor.params import CameraParams

        cfg = cfg or DataConfig(images=2, seed=0)
        self.cam = Camera(cfg.camera)
        self.defaults = CameraParams.default()
        self.start = self.defaults.replace(auto_exposure=True, auto_white_balance=True)
        self.up = cfg.capture_size[0] // cfg.render_resolution[0]
        self.k = cfg.capture_size[0] // cfg.resolution[0]
        self.metering = cfg.metering
        self.gain_trade = cfg.gain_trade

    def meter_objects(self, prep: Any, converged: Any, objects: np.ndarray, seed: int) -> Any:
        """`converged` re-exposed for the pixels `objects` (bool H×W at the capture size): see
        METERING. Returns the options (auto modes off)."""
        from glowsim.sensor.isp import luma601
        from glowsim.sensor.params import option
        from glowsim.sensor.pixel import analog_gain, gain_code_of

        rng = generator(derive_seed(seed, "meter"))
        lo, hi = OBJECT_TARGET_RANGE
        target = math.exp(math.log(lo) + (math.log(hi) - math.log(lo)) * rng.random())
        base = converged.replace(auto_exposure=False, auto_white_balance=False,
                                 backlight_compensation=int(rng.random() < 0.5))
        e_max, g_max = option("exposure").hi, option("gain").hi
        pixel = self.cam.config.pixel
        mask = torch.from_numpy(np.ascontiguousarray(objects))
        frame_seed = derive_seed(seed, "meter", "frame")
        cache: dict[int, tuple[float, Any]] = {}

        def median_at(k: int) -> float:   # the objects' median luma at step k (captured once)
            if k not in cache:
                e = base.exposure * 2.0 ** OBJECT_EV_STEPS[k]
                g = base.gain
                if e > e_max:   # exposure at its limit: the rest of the step in analog gain
                    a = analog_gain(g, pixel) * e / e_max
                    e, g = e_max, min(g_max, gain_code_of(a, pixel))
                p = base.replace(exposure=e, gain=g)
                cap = self.cam.capture(prep, p, frame_seed)
                img = cap.images[0].float()
                luma = luma601(img)
                eff = cap.effective[0] if getattr(cap, "effective", None) else p
                cache[k] = (max(float(luma[mask].median()), 0.5), eff)
            return cache[k][0]

        # the median rises with the exposure: bisect for the first step at or above the target,
        # then take whichever of it and the step below is nearer (in log) to the target
        lo_k, hi_k = 0, len(OBJECT_EV_STEPS) - 1
        while lo_k < hi_k:
            mid = (lo_k + hi_k) // 2
            if median_at(mid) >= target:
                hi_k = mid
            else:
                lo_k = mid + 1
        near = [k for k in (lo_k - 1, lo_k) if k >= 0]
        best = min(near, key=lambda k: abs(math.log(median_at(k) / target)))
        return cache[best][1]

    def _options(self, prep: Any, seed: int, mode: str | float,
                 objects: np.ndarray | None = None) -> tuple[Any, Any, dict[str, Any] | None]:
        """The converged options, the options the capture uses, and its white-balance error
        (the error's fields and the gains applied; None: the options' own white balance)."""
        from glowsim.perception import wb_error

        if mode == "default":
            return self.defaults, self.defaults, None
        converged, awb = self.cam.auto_state(prep, self.start, derive_seed(seed, "ae"))
        if mode == "perturbed":
            chosen = converged
            if self.metering == "objects" and objects is not None and int(objects.sum()) >= 64:
                chosen = self.meter_objects(prep, converged, objects, seed)
            params = perturb(chosen, generator(derive_seed(seed, "perturb")))
            if self.gain_trade > 0.0:
                rng = generator(derive_seed(seed, "gain_trade"))
                if rng.random() < self.gain_trade:
                    params = trade_gain(params, rng, self.cam.config.pixel)
            error = wb_error.draw(generator(derive_seed(seed, "wb_error")))
            gains = wb_error.camera_gains(awb, error, self.cam.config.isp.camera_matrix)
            return converged, params, {**error.to_dict(), "gains": list(gains)}
        if isinstance(mode, (int, float)) and not isinstance(mode, bool) and mode > 0:
            return converged, converged.replace(exposure=converged.exposure * float(mode),
                                                auto_exposure=False, auto_white_balance=False), None
        raise ValueError(f"capture mode must be 'perturbed', 'default' or a positive exposure "
                         f"factor, got {mode!r}")

    def __call__(self, hdr: np.ndarray, seed: int, mode: str | float = "perturbed",
                 objects: np.ndarray | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """uint8 H×W×3 at the working size, and the options (converged and used). `objects`
        (bool H×W, the objects' pixels) is what object metering meters on. Both are at the render's
        size; with a larger capture size they are upsampled to it first."""
        if self.up > 1:
            hdr = upsample_nearest(hdr, self.up)
            if objects is not None:
                objects = upsample_nearest(objects, self.up)
        prep = self.cam.prepare(hdr)
        converged, params, wb = self._options(prep, seed, mode, objects)
        cap = self.cam.capture(prep, params, derive_seed(seed, "capture"),
                               wb_gains=None if wb is None else [tuple(wb["gains"])])
        img = cap.images[0:1].float()
        if self.k > 1:
            img = area_downscale(img, self.k)
        arr = img[0].round().clamp(0, 255).to(torch.uint8).permute(1, 2, 0).numpy()
        eff = cap.effective[0] if getattr(cap, "effective", None) else params
        record = {"converged": converged.to_dict(), "params": eff.to_dict()}
        return arr, record if wb is None else {**record, "white_balance_error": wb}


def upsample_nearest(a: np.ndarray, k: int) -> np.ndarray:
    """An H×W(×C) array with each pixel repeated into a k×k block: (kH)×(kW)(×C)."""
    return np.repeat(np.repeat(a, k, axis=0), k, axis=1)


def _scale_ann(ann: dict[str, Any], s: float, cat_ids: dict[str, int], names: tuple[str, ...]) -> dict[str, Any] | None:
    name = names[ann["category_id"] - 1]
    if name not in cat_ids:
        return None
    x, y, w, h = ann["bbox"]
    keep = {k: ann[k] for k in ("visible_pixels", "visible_fraction", "instance_id", "shape_id")
            if k in ann}
    return {"category_id": cat_ids[name], "bbox": [x * s, y * s, w * s, h * s],
            "area": float(ann.get("area", w * h)) * s * s, "iscrowd": int(ann.get("iscrowd", 0)),
            "ignore": int(ann.get("ignore", 0)), **keep}


def _make_scene(i: int, n_views: int, cfg: DataConfig, out: Path, capturer: Capturer,
                val: set[int], bar: tqdm) -> list[dict[str, Any]]:
    from glowsim.scene.dataset import load_render
    from glowsim.scene.family import family_scene, write_family_scene
    from glowsim.scene.family_draw import emitter_contrast
    from glowsim.scene.render import render_scene

    scene_seed = scene_seeds(cfg)[i]
    work = out / ".work" / f"scene_{i:05d}"
    shutil.rmtree(work, ignore_errors=True)
    try:
        xml = write_family_scene(scene_seed, work / "scene.xml", variant=cfg.family_variant)
        described = family_scene(scene_seed, cfg.family_variant)
        lighting = {"lighting": described.lighting,
                    "emitter_contrast": round(emitter_contrast(described), 3)}
        render_scene(xml, work / "render", views=n_views, seed=scene_seed, spp=cfg.spp,
                     resolution=cfg.render_resolution, max_depth=cfg.max_depth,
                     radius=tuple(cfg.radius), elevation_deg=tuple(cfg.elevation),
                     denoise=cfg.denoise, progress=False)   # through the shared render cache: a re-run re-captures only
        views = load_render(work / "render")
        cat_ids = {n: k + 1 for k, n in enumerate(DEFAULT_CLASSES)}
        s = cfg.resolution[0] / cfg.render_resolution[0]     # annotations are the render's
        records = []
        for v in views:
            arr, cam = capturer(v.hdr, derive_seed(cfg.seed, "data", "capture", i, v.index),
                                objects=v.instances > 0)
            name = f"images/s{i:05d}_v{v.index:02d}.png"
            digest = write_png(out / name, arr)
            anns = [a for a in (_scale_ann(a, s, cat_ids, v.categories) for a in v.annotations) if a]
            records.append({"file_name": name, "width": cfg.resolution[0], "height": cfg.resolution[1],
                            "scene": i, "scene_seed": scene_seed, "view": v.index, "sha256": digest,
                            "pose": {k: v.meta["pose"][k] for k in ("radius", "elevation_deg", "azimuth_deg")},
                            "camera": cam, **lighting,
                            "split": "val" if i in val else "train", "annotations": anns})
            bar.update(1)
        return records
    finally:
        shutil.rmtree(work, ignore_errors=True)


@lru_cache(maxsize=8)
def scene_seeds(cfg: DataConfig) -> tuple[int, ...]:
    """The family seed of each scene of the set. For the ``general`` variant the benchmark's
    condition (``glowsim.scene.family_draw.is_severe``) is capped at SEVERE_MAX_FRACTION of the
    scenes: a severe member beyond the cap is replaced by the next redraw that is not severe, so
    the rule holds for every set, whatever its seed and size (docs/perception.md)."""
    from glowsim.scene.family import family_scene
    from glowsim.scene.family_draw import SEVERE_MAX_FRACTION, is_severe

    cap = math.floor(SEVERE_MAX_FRACTION * cfg.scenes)
    seeds, severe = [], 0
    for i in range(cfg.scenes):
        seed = derive_seed(cfg.seed, "data", "scene", i) % (2 ** 31)
        if cfg.family_variant == "general":
            k = 0
            while severe >= cap and is_severe(family_scene(seed, "general")):
                k += 1
                seed = derive_seed(cfg.seed, "data", "scene", i, "redraw", k) % (2 ** 31)
            severe += is_severe(family_scene(seed, "general"))
        seeds.append(seed)
    return tuple(seeds)


def lighting_counts(records: list[dict[str, Any]]) -> dict[str, Any]:
    """Images per lighting kind and the fraction of images of the benchmark's condition."""
    from glowsim.scene.family_draw import SEVERE_CONTRAST

    kinds = Counter(r.get("lighting", "?") for r in records)
    severe = sum(1 for r in records if r.get("emitter_contrast", 0.0) >= SEVERE_CONTRAST)
    return {"images": dict(sorted(kinds.items())), "severe_images": severe,
            "severe_fraction": round(severe / max(1, len(records)), 4),
            "severe_contrast": SEVERE_CONTRAST}


def _views_of(cfg: DataConfig, i: int) -> int:
    """Images of scene i: views_per_scene, fewer for the last scene."""
    return min(cfg.views_per_scene, cfg.images - i * cfg.views_per_scene)


def _scene_jobs(out: Path, cfg: DataConfig, val: set[int], indices: list[int],
                threads: int | None, bar: tqdm | None, parent: int | None = None) -> None:
    """Make the scenes `indices` that have no part file yet (in this process or a worker).

    `parent`: the pid of the process that started this worker; when it is gone (killed: a
    SIGTERM skips the pool's shutdown), the worker stops before its next scene instead of
    rendering on as an orphan. Finished scenes are kept (parts/), so a rerun resumes."""
    if threads is not None:   # a worker sharing the cores with others: one thread each
        torch.set_num_threads(threads)
        try:
            import drjit as dr
            dr.set_thread_count(threads)
        except (ImportError, AttributeError):
            pass
    capturer = Capturer(cfg)
    parts = out / "parts"
    null = bar if bar is not None else tqdm(disable=True)
    for i in indices:
        if parent is not None and os.getppid() != parent:
            return
        records = _make_scene(i, _views_of(cfg, i), cfg, out, capturer, val, null)
        write_json_atomic(parts / f"scene_{i:05d}.json", seal({"records": records}))


def _legacy_part(part: Path) -> list[dict[str, Any]] | None:
    try:
        records = json.loads(part.read_text())
    except (OSError, ValueError):
        return None
    return records if isinstance(records, list) else None


def _part_records(out: Path, i: int) -> list[dict[str, Any]] | None:
    """Scene i's records if its part file and its images are intact; None when it is to be made
    (missing, or damaged: one line says so)."""
    part = out / "parts" / f"scene_{i:05d}.json"
    obj, why = read_sealed_json(part)
    legacy = _legacy_part(part) if why is not None else None   # made before parts were sealed
    if legacy is not None:
        obj, why = {"records": legacy}, None    # its images are still verified below
    if obj is not None:
        bad = damaged_files(out, {r["file_name"]: r["sha256"] for r in obj["records"]})
        why = damage_note(bad) if bad else None
    if why is not None:
        warn(f"{part} is damaged ({why}); making scene {i} again")
        return None
    return None if obj is None else obj["records"]


#: Start method of the workers of `--jobs` > 1: "spawn", because Dr.Jit's and torch's thread
#: pools do not survive a fork (tests switch to "fork" so that their fakes reach the workers).
MP_CONTEXT = "spawn"


def _run_parallel(out: Path, cfg: DataConfig, val: set[int], todo: list[int], jobs: int,
                  bar: tqdm) -> None:
    """`jobs` spawned workers, scene i to worker i mod jobs; the bar follows the part files."""
    from concurrent.futures import ProcessPoolExecutor, wait, FIRST_EXCEPTION
    from multiprocessing import get_context

    parts = out / "parts"
    counted: set[str] = set()

    def poll() -> None:   # a part's image count follows from its scene index: no need to read it
        for p in parts.glob("scene_*.json"):
            if p.name not in counted:
                counted.add(p.name)
                bar.update(_views_of(cfg, int(p.stem.split("_")[1])))

    poll()
    with ProcessPoolExecutor(max_workers=jobs, mp_context=get_context(MP_CONTEXT)) as ex:
        futs = [ex.submit(_scene_jobs, out, cfg, val, todo[w::jobs], 1, None, os.getpid())
                for w in range(jobs)]
        pending = set(futs)
        while pending:
            _, pending = wait(pending, timeout=2.0, return_when=FIRST_EXCEPTION)
            poll()
            for f in futs:
                if f.done() and f.exception() is not None:
                    raise f.exception()
    poll()


def make_dataset(out: Path, images: int, seed: int, *, views_per_scene: int = 8, spp: int = 16,
                 resolution: tuple[int, int] = (320, 240), val_fraction: float = 0.1,
                 progress: bool = True, jobs: int = 1, family_variant: str = "train",
                 metering: str | None = None, radius: tuple[float, float] = (0.35, 0.60),
                 elevation: tuple[float, float] = (40.0, 85.0),
                 gain_trade: float = 0.0,
                 render_resolution: tuple[int, int] | None = None,
                 denoise: bool = True,
                 capture_resolution: tuple[int, int] | None = None) -> dict[str, Any]:
    """Render and capture the in-distribution data set into `out`; returns dataset.json's content.

    The scenes are rendered and captured at `render_resolution` (default twice `resolution`, so
    640×480 as the benchmark's frames for the default 320×240) and area-reduced to `resolution`;
    `render_resolution == resolution` stores the captures unreduced (a 640×480 set serves a
    detector of either input size: its training reduces a larger image by the same area mean).
    `capture_resolution` (default: the render's size), an integer multiple of the render's, is
    the size the camera captures at: the render upsampled to it (`DataConfig.capture_resolution`),
    e.g. 320×240 renders captured at 640×480, a quarter of the path tracer's and the denoiser's
    work for the same camera.
    `denoise` (default on): each render is denoised as the benchmark's are, so that the training
    frames carry the camera's noise and not the path tracer's (at 4 spp its speckle is several
    times the sensor's; docs/perception.md).

    `jobs` > 1 makes scenes in that many worker processes (one thread each): rendering a family
    member at low spp and the sensor's per-image work each keep about one core busy, so two
    workers on two cores nearly double the throughput. The result is identical for any `jobs`
    (every seed derives from the scene index, not from the order of work). `metering` (METERING)
    defaults to "objects" for the "lamp" family variant and "frame" otherwise."""
    if jobs < 1:
        raise UserError(f"--jobs must be at least 1, got {jobs}")
    from glowsim.scene.family import VARIANTS

    if family_variant not in VARIANTS:
        raise UserError(f"unknown --family-variant {family_variant!r}",
                        f"choose one of {', '.join(VARIANTS)}")
    twice = (2 * resolution[0], 2 * resolution[1])     # the default render size
    render = twice if render_resolution is None else tuple(render_resolution)
    cfg = DataConfig(images=images, seed=seed, views_per_scene=views_per_scene, spp=spp,
                     resolution=tuple(resolution), val_fraction=val_fraction,
                     render_resolution=render,
                     family_variant=family_variant,
                     metering=metering or ("objects" if family_variant == "lamp" else "frame"),
                     radius=tuple(float(x) for x in radius),
                     elevation=tuple(float(x) for x in elevation), gain_trade=float(gain_trade),
                     denoise=bool(denoise),
                     capture_resolution=None if capture_resolution is None
                     or tuple(capture_resolution) == render else tuple(capture_resolution))
    cfg.validate()
    out = ensure_writable_dir(Path(out))
    cfg_path = out / "config.json"
    if cfg_path.exists():
        old = json.loads(cfg_path.read_text())
        if old != cfg.to_dict():
            raise UserError(f"{out} holds a data set made with other settings ({cfg_path})",
                            "choose another --out, or delete the folder to start again")
    else:
        write_json_atomic(cfg_path, cfg.to_dict())
    val = split_scenes(cfg.scenes, cfg.val_fraction, seed)
    t0 = time.time()       # (parts/ is made by the first part's atomic write)
    todo = [i for i in range(cfg.scenes) if _part_records(out, i) is None]
    with tqdm(total=cfg.images, desc="data", unit="image", disable=not progress) as bar:
        if jobs > 1 and len(todo) > 1:
            _run_parallel(out, cfg, val, todo, min(jobs, len(todo)), bar)
        else:
            bar.update(cfg.images - sum(_views_of(cfg, i) for i in todo))
            _scene_jobs(out, cfg, val, todo, None, bar)
    records: list[dict[str, Any]] = []
    for i in range(cfg.scenes):
        part = _part_records(out, i)
        if part is None:
            raise UserError(f"scene {i} of {out} was damaged during the run",
                            "rerun the same command: it makes the scene again")
        records.extend(part)
    shutil.rmtree(out / ".work", ignore_errors=True)
    info = {"kind": "rendered", "seed": seed, "config": cfg.to_dict(),
            "command": (f"glowsim data make --out {out} --images {images} --seed {seed} "
                        f"--views-per-scene {views_per_scene} --spp {spp} "
                        f"--resolution {resolution[0]}x{resolution[1]} --val-fraction {val_fraction}"
                        + (f" --render-resolution {cfg.render_resolution[0]}x{cfg.render_resolution[1]}"
                           if cfg.render_resolution != twice else "")
                        + (f" --family-variant {family_variant}" if family_variant != "train" else "")
                        + (f" --metering {metering}" if metering else "")
                        + (f" --radius {cfg.radius[0]:g},{cfg.radius[1]:g}"
                           f" --elevation {cfg.elevation[0]:g},{cfg.elevation[1]:g}"
                           if {"radius", "elevation"} & cfg.to_dict().keys() else "")
                        + (f" --gain-trade {cfg.gain_trade:g}" if cfg.gain_trade else "")
                        + ("" if cfg.denoise else " --no-denoise")
                        + (f" --capture-resolution {cfg.capture_size[0]}x{cfg.capture_size[1]}"
                           if cfg.capture_resolution else "")),
            "perturbations": [list(p) for p in PERTURBATIONS],
            "white_balance_error": cfg.to_dict()["white_balance_error"],
            "lighting": lighting_counts(records),
            "seconds": round(time.time() - t0, 1)}
    return write_index(out, records, info)
