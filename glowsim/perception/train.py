"""`glowsim train detector` and `glowsim train flow`.

The detector: CenterNet loss, AdamW with a linear warm-up and cosine decay, geometric augmentation
— horizontal flips and a random zoom with crop or pad (`zoom_crop`, as CenterNet trains) — and,
with `photometric="yolov4"`, the photometric augmentation YOLOv4 trains with (`yolov4_photometric`:
darknet's hue/saturation/exposure jitter, and a random blur), pycocotools mAP on the validation
split every few epochs, the best checkpoint kept. The flow: as in the paper, Adam lr 1e-4,
weight decay 1e-5, 200 epochs, on F(I) of
the training split (features standardised first); the held-out mean log-likelihood is reported and
the epoch with the best one kept.

`tiny=True` is the CI mode: 8 training and 8 validation images, one epoch (flow: two), so it proves
the code path in seconds; it must be given an explicit output folder so it never overwrites the
shipped weights.
"""
from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np
import torch
from tqdm import tqdm

from glowsim.errors import UserError
from glowsim.paths import MODELS_DIR
from glowsim.perception.dataset import Sample, load_images, load_split, read_info
from glowsim.perception.detector import (EVAL_SCORE_THRESHOLD, STRIDE, CenterNetDetector,
                                         DetectorConfig)
from glowsim.perception.flow import FeatureFlow, FlowConfig
from glowsim.perception.metrics import coco_evaluate, recall
from glowsim.perception.targets import build_targets, centernet_loss, collate
from glowsim.perception.weights import DEFAULT_FILES, save_weights, sha256_file
from glowsim.rng import generator, seed_torch_global, torch_generator

TINY_IMAGES = 8
Log = Callable[[str], None]


@dataclass(frozen=True)
class DetectorTraining:
    epochs: int = 60
    batch_size: int = 16
    lr: float = 2e-3
    weight_decay: float = 1e-4
    warmup_iters: int = 300
    eval_every: int = 5
    seed: int = 0
    photometric: str = "none"


@dataclass(frozen=True)
class FlowTraining:
    epochs: int = 200
    batch_size: int = 128
    lr: float = 1e-4
    weight_decay: float = 1e-5
    eval_every: int = 5
    seed: int = 0


def _setup(out_dir: Path | None, tiny: bool, threads: int | None, device: str) -> tuple[Path, torch.device]:
    if tiny and out_dir is None:
        raise UserError("--tiny needs an explicit --out folder",
                        "a tiny model would otherwise replace the shipped weights in assets/models")
    if threads:
        torch.set_num_threads(threads)
    if device.startswith("cuda") and not torch.cuda.is_available():
        raise UserError(f"--device {device} asked for, but torch sees no CUDA device", "use --device cpu")
    return Path(out_dir) if out_dir is not None else MODELS_DIR, torch.device(device)


def _data_entry(data_dir: Path) -> dict[str, Any]:
    info = read_info(data_dir)
    entry = {"dir": str(data_dir), "seed": info.get("seed"), "hash": info.get("hash"),
             "kind": info.get("kind", "rendered"), "counts": info.get("counts")}
    # the camera the data set was captured through (its preset's digest): weights trained through
    # another preset read other frames than the benchmark's (tests/perception/test_weights.py)
    camera = (info.get("config") or {}).get("camera_config")
    if camera is not None:
        entry["camera_config"] = camera
    return entry


def _scaled(sample: Sample, cfg: DetectorConfig) -> np.ndarray:
    sx, sy = cfg.input_size[0] / sample.width, cfg.input_size[1] / sample.height
    return sample.boxes * np.array([sx, sy, sx, sy], np.float32)


#: Zoom range of the scale augmentation (log-uniform) and the probability it is applied.
ZOOM = (0.8, 1.25)
ZOOM_P = 0.5
#: An object cut by the crop to less than this fraction of its box is marked ignore.
CROP_KEEP = 0.5
#: The photometric augmentations `train_detector` knows: none, or YOLOv4's.
PHOTOMETRIC = ("none", "yolov4")
#: YOLOv4's colour jitter, from its training configuration (darknet `yolov4.cfg`: hue=.1,
#: saturation=1.5, exposure=1.5): the hue shifted by up to ±0.1 of a turn, saturation and value
#: each scaled by a factor log-uniform in [1/1.5, 1.5] (darknet's `rand_scale`), applied to every
#: training image.
HSV_JITTER = (0.1, 1.5, 1.5)
#: darknet's `blur` option, as YOLOv4 configurations use it: a Gaussian blur (sigma uniform in
#: BLUR_SIGMA pixels at the working size) on this fraction of the images.
BLUR_P = 0.1
BLUR_SIGMA = (0.5, 1.5)


def rgb_to_hsv(x: torch.Tensor) -> torch.Tensor:
    """(..., 3, H, W) RGB in [0, 1] to HSV, hue in turns [0, 1) (the hexcone model, as darknet
    and colour-science's RGB_to_HSV define it; tested against the latter). Written in torch, on
    whole batches, because colour-science's conversion costs ~0.2 s per 320×240 image, more than
    a training step."""
    r, g, b = x.unbind(-3)
    v = x.amax(-3)
    c = v - x.amin(-3)
    safe = torch.where(c > 0, c, torch.ones_like(c))
    h = torch.where(v == r, ((g - b) / safe) % 6.0,
                    torch.where(v == g, (b - r) / safe + 2.0, (r - g) / safe + 4.0))
    h = torch.where(c > 0, h / 6.0, torch.zeros_like(h))
    s = torch.where(v > 0, c / torch.where(v > 0, v, torch.ones_like(v)), torch.zeros_like(v))
    return torch.stack([h, s, v], -3)


def hsv_to_rgb(hsv: torch.Tensor) -> torch.Tensor:
    """The inverse of `rgb_to_hsv`."""
    h, s, v = (t.unsqueeze(-3) for t in hsv.unbind(-3))
    n = torch.tensor([5.0, 3.0, 1.0], dtype=hsv.dtype).view(3, 1, 1)
    k = (n + h * 6.0) % 6.0
    return v - v * s * torch.clamp(torch.minimum(k, 4.0 - k), 0.0, 1.0)


def _blur(img: torch.Tensor, sigma: float) -> torch.Tensor:
    """(3, H, W) blurred by a separable Gaussian of `sigma` pixels (edges replicated)."""
    r = max(1, math.ceil(3 * sigma))
    t = torch.arange(-r, r + 1, dtype=torch.float32)
    k = torch.exp(-0.5 * (t / sigma) ** 2)
    k = k / k.sum()
    x = img[:, None]   # (3, 1, H, W): each channel alone
    x = torch.nn.functional.conv2d(torch.nn.functional.pad(x, (r, r, 0, 0), mode="replicate"),
                                   k.view(1, 1, 1, -1))
    x = torch.nn.functional.conv2d(torch.nn.functional.pad(x, (0, 0, r, r), mode="replicate"),
                                   k.view(1, 1, -1, 1))
    return x[:, 0]


def yolov4_photometric(x: torch.Tensor, rng: np.random.Generator) -> torch.Tensor:
    """A batch (N, 3, H, W, float in [0, 1]) jittered as YOLOv4 trains, each image with its own
    draws: hue, saturation and value in HSV (HSV_JITTER), then, with probability BLUR_P, a
    Gaussian blur."""
    n = x.shape[0]
    dh, ds, dv = HSV_JITTER
    draws = [(rng.uniform(-dh, dh), math.exp(rng.uniform(-math.log(ds), math.log(ds))),
              math.exp(rng.uniform(-math.log(dv), math.log(dv))),
              rng.uniform(*BLUR_SIGMA) if rng.random() < BLUR_P else 0.0) for _ in range(n)]
    f = torch.tensor([d[:3] for d in draws], dtype=x.dtype).view(n, 3, 1, 1)
    hsv = rgb_to_hsv(x)
    hsv = torch.stack([(hsv[:, 0] + f[:, 0]) % 1.0, (hsv[:, 1] * f[:, 1]).clamp(0.0, 1.0),
                       (hsv[:, 2] * f[:, 2]).clamp(0.0, 1.0)], 1)
    out = hsv_to_rgb(hsv)
    for i, d in enumerate(draws):
        if d[3] > 0.0:
            out[i] = _blur(out[i], d[3])
    return out.clamp_(0.0, 1.0)


def zoom_crop(image: torch.Tensor, boxes: np.ndarray, ignore: np.ndarray, zoom: float,
              offset: tuple[float, float]) -> tuple[torch.Tensor, np.ndarray, np.ndarray]:
    """Scale `image` (C, H, W, uint8) by `zoom` (bilinear), then crop (zoom > 1) or pad with
    black (zoom < 1) back to H×W, the window placed by `offset` in [0, 1]² of the free range.
    Boxes (xyxy, pixels) follow and are clipped; a box left with less than CROP_KEEP of its area
    inside the frame becomes ignore (it is neither a positive nor a negative)."""
    c, h, w = image.shape
    nh, nw = max(1, round(h * zoom)), max(1, round(w * zoom))
    big = torch.nn.functional.interpolate(image[None].float(), size=(nh, nw), mode="bilinear",
                                          align_corners=False)[0]
    out = torch.zeros((c, h, w), dtype=torch.float32)
    # placement of the scaled image in the output frame: dx, dy (negative = cropped)
    dx = round(offset[0] * (w - nw)) if nw != w else 0
    dy = round(offset[1] * (h - nh)) if nh != h else 0
    sx0, sy0 = max(0, -dx), max(0, -dy)
    tx0, ty0 = max(0, dx), max(0, dy)
    cw, ch = min(nw - sx0, w - tx0), min(nh - sy0, h - ty0)
    out[:, ty0:ty0 + ch, tx0:tx0 + cw] = big[:, sy0:sy0 + ch, sx0:sx0 + cw]
    sxf, syf = nw / w, nh / h
    b = boxes.astype(np.float64) * np.array([sxf, syf, sxf, syf]) + np.array([dx, dy, dx, dy])
    area = np.clip(b[:, 2] - b[:, 0], 0, None) * np.clip(b[:, 3] - b[:, 1], 0, None)
    cb = b.copy()
    cb[:, [0, 2]] = cb[:, [0, 2]].clip(0, w)
    cb[:, [1, 3]] = cb[:, [1, 3]].clip(0, h)
    inside = np.clip(cb[:, 2] - cb[:, 0], 0, None) * np.clip(cb[:, 3] - cb[:, 1], 0, None)
    frac = np.where(area > 0, inside / np.maximum(area, 1e-9), 0.0)
    ign = ignore.astype(bool) | (frac < CROP_KEEP)
    return out.round().clamp(0, 255).to(torch.uint8), cb.astype(np.float32), ign


def _batch(samples: list[Sample], cfg: DetectorConfig, rng: np.random.Generator | None,
           device: torch.device, photometric: str = "none"
           ) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    images = load_images(samples)
    w, h = cfg.input_size
    out_hw = (h // STRIDE, w // STRIDE)
    targets = []
    for i, s in enumerate(samples):
        boxes, ignore = _scaled(s, cfg), s.ignore
        if rng is not None and rng.random() < 0.5:
            images[i] = images[i].flip(-1)
            boxes = boxes.copy()
            boxes[:, [0, 2]] = w - boxes[:, [2, 0]]
        if rng is not None and rng.random() < ZOOM_P and len(boxes):
            zoom = float(np.exp(rng.uniform(np.log(ZOOM[0]), np.log(ZOOM[1]))))
            sx = images.shape[-1] / w   # stored images may be larger than the working size
            images[i], b, ignore = zoom_crop(images[i], boxes * sx, ignore, zoom,
                                             (float(rng.random()), float(rng.random())))
            boxes = b / sx
        targets.append(build_targets(boxes, s.labels, ignore, len(cfg.classes), out_hw))
    x = images.float().div_(255.0)
    if rng is not None and photometric == "yolov4":
        x = yolov4_photometric(x, rng)
    x = x.to(device)
    if x.shape[-2:] != (h, w):
        x = torch.nn.functional.interpolate(x, size=(h, w), mode="area")
    return x, collate(targets, device)


@torch.no_grad()
def evaluate_detector(model: CenterNetDetector, samples: list[Sample], coco: dict[str, Any],
                      batch_size: int = 16, device: torch.device | str = "cpu") -> dict[str, Any]:
    """pycocotools mAP on `coco` plus the recall of non-ignored objects at the confidence threshold."""
    model.eval()
    dets = {}
    for i in range(0, len(samples), batch_size):
        chunk = samples[i:i + batch_size]
        x = load_images(chunk).to(device)
        for s, d in zip(chunk, model.detect(x, score_threshold=EVAL_SCORE_THRESHOLD)):
            dets[s.image_id] = type(d)(d.boxes.cpu(), d.scores.cpu(), d.labels.cpu())
    metrics = coco_evaluate(coco, dets)
    thr = model.config.score_threshold
    keep = [~s.ignore for s in samples]
    metrics["recall_at_threshold"] = recall(
        [dets[s.image_id].above(thr) for s in samples],
        [torch.from_numpy(s.boxes[k]) for s, k in zip(samples, keep)],
        [torch.from_numpy(s.labels[k]) for s, k in zip(samples, keep)])
    metrics["score_threshold"] = thr
    return metrics


def _lr_at(it: int, total: int, base: float, warmup: int) -> float:
    if it < warmup:
        return base * (it + 1) / warmup
    return base * 0.5 * (1 + math.cos(math.pi * min(1.0, (it - warmup) / max(1, total - warmup))))


def train_detector(data_dir: Path, out_dir: Path | None = None, *, epochs: int = 60,
                   batch_size: int = 16, lr: float = 2e-3, seed: int = 0, tiny: bool = False,
                   device: str = "cpu", threads: int | None = None, eval_every: int = 5,
                   also_train: tuple[Path, ...] = (), init: Path | None = None,
                   photometric: str = "none", input_size: tuple[int, int] | None = None,
                   log: Log = print) -> dict[str, Any]:
    """Train the detector on `data_dir`; write detector.pt and its manifest entry to `out_dir`
    (default assets/models). Returns the manifest entry.

    `input_size`: the network's working (width, height), default DetectorConfig's 320×240; the
    stored images must be at least that large and of its aspect ratio (larger ones are reduced by
    the area mean, as the detector reduces a frame at run time).

    `also_train`: more data sets whose *training* splits are added (the validation split, and so
    the reported mAP, stays `data_dir`'s). `init`: detector weights to start from (fine-tuning;
    loaded through the manifest check of `load_detector`)."""
    if photometric not in PHOTOMETRIC:
        raise UserError(f"unknown --photometric {photometric!r}", f"choose one of {', '.join(PHOTOMETRIC)}")
    out, dev = _setup(out_dir, tiny, threads, device)
    data_dir = Path(data_dir)
    data = _data_entry(data_dir)
    limit = TINY_IMAGES if tiny else None
    train, extra = _training_split(data_dir, also_train, limit)
    val, val_coco = load_split(data_dir, "val", limit)
    if not train or not val:
        raise UserError(f"{data_dir} has {len(train)} training and {len(val)} validation images; "
                        "both splits need at least one", "make a larger data set with --images")
    if tiny:
        epochs, batch_size, eval_every = 1, 4, 1
    tc = DetectorTraining(epochs=epochs, batch_size=batch_size, lr=lr, seed=seed, eval_every=eval_every,
                          photometric=photometric, warmup_iters=min(300, max(1, epochs * len(train) // batch_size // 10)))
    seed_torch_global(seed)
    cfg = DetectorConfig() if input_size is None else DetectorConfig(input_size=tuple(input_size))
    _check_input_size(cfg.input_size, train + val, data_dir)
    model = CenterNetDetector(cfg)
    if init is not None:
        from glowsim.perception.weights import load_detector

        start = load_detector(Path(init))
        # the network is fully convolutional: weights of another input size are a valid start
        if {**start.config.to_dict(), "input_size": None} != {**cfg.to_dict(), "input_size": None}:
            raise UserError(f"--init {init}: its configuration differs from this detector's",
                            "fine-tune from weights made by this version of glowsim")
        model.load_state_dict(start.state_dict())
    model = model.to(dev)
    decay = [p for n, p in model.named_parameters() if p.ndim > 1]
    no_decay = [p for n, p in model.named_parameters() if p.ndim <= 1]
    opt = torch.optim.AdamW([{"params": decay, "weight_decay": tc.weight_decay},
                             {"params": no_decay, "weight_decay": 0.0}], lr=lr)
    rng = generator(seed)
    per_epoch = math.ceil(len(train) / batch_size)
    total, it = epochs * per_epoch, 0
    best: tuple[float, dict[str, Any], dict[str, torch.Tensor]] | None = None
    history = []
    t0 = time.time()
    for epoch in range(1, epochs + 1):
        model.train()
        order = rng.permutation(len(train))
        bar = tqdm(range(per_epoch), desc=f"detector epoch {epoch}/{epochs}", leave=False,
                   disable=tiny, unit="batch")
        run = 0.0
        for b in bar:
            chunk = [train[j] for j in order[b * batch_size:(b + 1) * batch_size]]
            x, tgt = _batch(chunk, cfg, rng, dev, tc.photometric)
            for g in opt.param_groups:
                g["lr"] = _lr_at(it, total, lr, tc.warmup_iters)
            raw, _ = model(x)
            loss, parts = centernet_loss(raw, tgt)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(model.parameters(), 10.0)
            opt.step()
            it += 1
            lv = float(loss.detach())
            run = 0.9 * run + 0.1 * lv if b else lv
            bar.set_postfix(loss=f"{run:.3f}", heat=f"{parts['heat']:.3f}")
        if epoch % eval_every == 0 or epoch == epochs:
            m = evaluate_detector(model, val, val_coco, device=dev)
            history.append({"epoch": epoch, "loss": run, "map50": m["map50"]})
            log(f"epoch {epoch}: loss {run:.3f}, val mAP@0.5 {m['map50'] or 0:.3f}, "
                f"mAP@[.5:.95] {m['map50_95'] or 0:.3f} ({time.time() - t0:.0f} s)")
            score = m["map50"] if m["map50"] is not None else -1.0
            if best is None or score > best[0]:
                best = (score, {**m, "epoch": epoch}, copy.deepcopy(model.state_dict()))
    assert best is not None
    command = (f"glowsim train detector --data {data_dir} --epochs {epochs} --batch-size {batch_size} "
               f"--lr {lr} --seed {seed}" + (" --tiny" if tiny else "")
               + "".join(f" --also-train {d}" for d in also_train)
               + (f" --init {init}" if init is not None else "")
               + (f" --photometric {photometric}" if photometric != "none" else "")
               + (f" --input-size {cfg.input_size[0]}x{cfg.input_size[1]}"
                  if cfg.input_size != DetectorConfig().input_size else "")
               + (f" --out {out_dir}" if out_dir is not None else ""))
    entry = {"command": command, "config": cfg.to_dict(), "training": {**tc.__dict__, "device": device,
             "train_images": len(train), "val_images": len(val), "seconds": round(time.time() - t0, 1),
             "history": history, "init": None if init is None else _init_record(Path(init))},
             "data": data, "also_train": extra, "metrics": best[1]}
    return save_weights(out / DEFAULT_FILES["detector"], "detector", cfg.to_dict(), best[2], entry)


def _check_input_size(size: tuple[int, int], samples: list[Sample], data_dir: Path) -> None:
    """A one-line error for an input size the data set cannot feed: larger than its images, or
    of another aspect ratio."""
    w, h = size
    if w < 32 or h < 32 or w % STRIDE or h % STRIDE:
        raise UserError(f"--input-size {w}x{h}: each side must be a multiple of {STRIDE}, at least 32",
                        "write e.g. --input-size 640x480")
    for s in samples:
        if s.width < w or s.height < h or s.width * h != s.height * w:
            raise UserError(f"--input-size {w}x{h} does not fit {data_dir}'s {s.width}x{s.height} images",
                            f"make the data set at that size (glowsim data make --resolution {w}x{h} "
                            f"--render-resolution {w}x{h}) or choose a smaller input size")


def _training_split(data_dir: Path, also_train: tuple[Path, ...], limit: int | None
                    ) -> tuple[list[Sample], list[dict[str, Any]]]:
    """The training split of `data_dir` with those of `also_train` appended, and the manifest
    entries (`_data_entry`) of the added sets."""
    train, _ = load_split(data_dir, "train", limit)
    extra = [_data_entry(Path(d)) for d in also_train]
    for d in also_train:
        train = train + load_split(Path(d), "train", limit)[0]
    return train, extra


def _init_record(path: Path) -> dict[str, Any]:
    """What a fine-tune started from: the weights' path, sha256 and the command that made them
    (from their manifest), so the chain of trainings behind shipped weights stays on record."""
    from glowsim.perception.weights import read_manifest

    entry = read_manifest(path.parent)["files"].get(path.name, {})
    return {"path": str(path), "sha256": entry.get("sha256"), "command": entry.get("command"),
            "init": (entry.get("training") or {}).get("init")}


@torch.no_grad()
def extract_features(detector: CenterNetDetector, samples: list[Sample], batch_size: int = 32,
                     device: torch.device | str = "cpu", desc: str = "features") -> torch.Tensor:
    """F(I) `(N, D)` of the samples' images (no augmentation)."""
    detector.eval()
    out = []
    for i in tqdm(range(0, len(samples), batch_size), desc=desc, leave=False, unit="batch",
                  disable=len(samples) <= batch_size):
        x = load_images(samples[i:i + batch_size]).to(device)
        out.append(detector.features(x).cpu())
    return torch.cat(out)


def train_flow(data_dir: Path, out_dir: Path | None = None, *, detector_path: Path | None = None,
               epochs: int = 200, batch_size: int = 128, lr: float = 1e-4, weight_decay: float = 1e-5,
               seed: int = 0, tiny: bool = False, device: str = "cpu", threads: int | None = None,
               also_train: tuple[Path, ...] = (), log: Log = print) -> dict[str, Any]:
    """Train the flow on F(I) of `data_dir`'s training split, F from the detector at
    `detector_path` (default: `out_dir`/detector.pt); write flow.pt and its manifest entry.
    `also_train`: more data sets whose training splits are added (e.g. the detector's whole
    training distribution); the held-out log-likelihood stays that of `data_dir`'s validation split."""
    from glowsim.perception.weights import load_detector

    out, dev = _setup(out_dir, tiny, threads, device)
    data_dir = Path(data_dir)
    data = _data_entry(data_dir)
    det_path = Path(detector_path) if detector_path is not None else out / DEFAULT_FILES["detector"]
    detector = load_detector(det_path).to(dev)
    limit = TINY_IMAGES if tiny else None
    train, extra = _training_split(data_dir, also_train, limit)
    val, _ = load_split(data_dir, "val", limit)
    if len(train) < 2 or not val:
        raise UserError(f"{data_dir} has {len(train)} training and {len(val)} validation images; the "
                        "flow needs at least 2 and 1", "make a larger data set with --images")
    if tiny:
        epochs = 2
    tc = FlowTraining(epochs=epochs, batch_size=batch_size, lr=lr, weight_decay=weight_decay, seed=seed)
    f_train = extract_features(detector, train, device=dev, desc="train features")
    f_val = extract_features(detector, val, device=dev, desc="val features")
    seed_torch_global(seed)
    cfg = FlowConfig(dim=f_train.shape[1])
    flow = FeatureFlow(cfg)
    flow.set_standardisation(f_train)
    flow.to(dev)
    f_train, f_val = f_train.to(dev), f_val.to(dev)
    opt = torch.optim.Adam(flow.parameters(), lr=lr, weight_decay=weight_decay)
    gen = torch_generator(seed)
    best: tuple[float, int, dict[str, torch.Tensor]] | None = None
    history = []
    t0 = time.time()
    for epoch in tqdm(range(1, epochs + 1), desc="flow", unit="epoch", disable=tiny):
        flow.train()
        perm = torch.randperm(len(f_train), generator=gen).to(dev)
        for i in range(0, len(perm), batch_size):
            nll = -flow.log_prob(f_train[perm[i:i + batch_size]]).mean()
            opt.zero_grad(set_to_none=True)
            nll.backward()
            opt.step()
        if epoch % tc.eval_every == 0 or epoch == epochs:
            flow.eval()
            with torch.no_grad():
                val_ll = float(flow.log_prob(f_val).mean())
                train_ll = float(flow.log_prob(f_train).mean())
            history.append({"epoch": epoch, "train_log_prob": train_ll, "val_log_prob": val_ll})
            if best is None or val_ll > best[0]:
                best = (val_ll, epoch, copy.deepcopy(flow.state_dict()))
    assert best is not None
    flow.load_state_dict(best[2])
    flow.ref_log_prob.fill_(best[0])
    flow.eval()
    with torch.no_grad():
        lp_train, lp_val = flow.log_prob(f_train).cpu(), flow.log_prob(f_val).cpu()
    metrics = {"val_mean_log_prob": float(lp_val.mean()), "val_median_log_prob": float(lp_val.median()),
               "train_mean_log_prob": float(lp_train.mean()), "best_epoch": best[1],
               "val_log_prob_per_dim": float(lp_val.mean()) / cfg.dim}
    log(f"flow: held-out mean log-likelihood {metrics['val_mean_log_prob']:.1f} nats "
        f"(train {metrics['train_mean_log_prob']:.1f}), best epoch {best[1]} "
        f"({time.time() - t0:.0f} s)")
    command = (f"glowsim train flow --data {data_dir} --epochs {epochs} --batch-size {batch_size} "
               f"--lr {lr} --seed {seed}" + (" --tiny" if tiny else "")
               + "".join(f" --also-train {d}" for d in also_train)
               + (f" --out {out_dir}" if out_dir is not None else "")
               + (f" --detector {detector_path}" if detector_path is not None else ""))
    entry = {"command": command, "config": cfg.to_dict(),
             "training": {**tc.__dict__, "device": device, "train_images": len(train),
                          "val_images": len(val), "seconds": round(time.time() - t0, 1),
                          "history": history},
             "data": data, "also_train": extra, "detector": str(det_path),
             "detector_sha256": sha256_file(det_path), "metrics": metrics}
    return save_weights(out / DEFAULT_FILES["flow"], "flow", cfg.to_dict(),
                        {k: v.cpu() for k, v in flow.state_dict().items()}, entry)
