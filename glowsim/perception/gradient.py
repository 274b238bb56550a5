"""The gradient image: pixel-level out-of-distribution information from the flow.

For an image I (float RGB in [0, 1], the scale of uint8 / 255) and features F(I):

    mode "log_p" (default, as in the authors' code):  G = mean_c | ∂ log p(F(I)) / ∂ I_c |
    mode "p":                                         G = mean_c | ∂ (p(F(I)) / p_ref) / ∂ I_c |
                                                        = (p / p_ref) · mean_c | ∂ log p / ∂ I_c |

p itself underflows in 256 dimensions (log p is hundreds of nats), so mode "p" is scaled by the
constant p_ref = exp(mean held-out log-likelihood) stored in the flow: the map has the shape of ∂p/∂I,
and vanishes for images far less likely than the training data (where log p gradients are large).
Both are per pixel, averaged over the three colour channels, at the resolution of the given image
(a 640×480 capture gets a 640×480 map, through the detector's internal resize), batched over B.

The ROI objective is the mean of G over the union of the detected boxes of the eight object classes
(the whole image when nothing is detected).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Literal

import torch
from torch import Tensor

from glowsim.perception.detector import (CenterNetDetector, Detections, Detector, area_downscale,
                                         to_unit_float)
from glowsim.perception.flow import FeatureFlow
from glowsim.scene.classes import DEFAULT_CLASSES

Mode = Literal["log_p", "p"]
MODES: tuple[str, ...] = ("log_p", "p")


@dataclass(frozen=True)
class GradientResult:
    """image: `(B, H, W)` float32 ≥ 0; log_prob: `(B,)` log p(F(I)) in nats; features `(B, D)`."""

    image: Tensor
    log_prob: Tensor
    features: Tensor


@dataclass(frozen=True)
class Analysis:
    """One pass of the inner loop: detections, gradient image and the ROI objective per image."""

    detections: list[Detections]
    gradient: GradientResult
    roi: Tensor   # (B,) mean gradient over the union of detected boxes


def _check_mode(mode: str) -> None:
    if mode not in MODES:
        raise ValueError(f"gradient mode must be one of {MODES}, got {mode!r}")


def _leaf(detector: Detector, images: Tensor) -> tuple[Tensor, int]:
    """The tensor to differentiate with respect to, and the factor k it was reduced by.

    For a `CenterNetDetector` and an input k× its working size (a 640×480 capture), the detector's
    first step is the k×k area mean; each full-resolution pixel's gradient is then exactly 1/k² of
    its block's, so the gradient is taken at the working size and expanded (about 15 % faster than
    differentiating through the reduction, and identical). Otherwise the image itself, k = 1.
    """
    x = to_unit_float(images).detach()
    if isinstance(detector, CenterNetDetector):
        k = detector.integer_factor(x.shape[-2], x.shape[-1])
        if k > 1:
            return area_downscale(x, k).requires_grad_(True), k
    return x.clone().requires_grad_(True), 1


def _grad_map(x: Tensor, log_prob: Tensor, flow: FeatureFlow, mode: str, k: int = 1) -> Tensor:
    (g,) = torch.autograd.grad(log_prob.sum(), x)
    gmap = g.abs().mean(dim=1)
    if k > 1:
        b, h, w = gmap.shape
        gmap = (gmap / (k * k))[:, :, None, :, None].expand(b, h, k, w, k).reshape(b, h * k, w * k)
    if mode == "p":
        rel = torch.exp((log_prob.detach() - flow.ref_log_prob).clamp(max=80.0))
        gmap = gmap * rel[:, None, None]
    return gmap


def gradient_image(detector: Detector, flow: FeatureFlow, images: Tensor,
                   mode: Mode = "log_p") -> GradientResult:
    """The gradient image of `images` (uint8 `(B, 3, H, W)` or float in [0, 1]); see module doc."""
    _check_mode(mode)
    x, k = _leaf(detector, images)
    with torch.enable_grad():
        f = detector.features(x)
        lp = flow.log_prob(f)
        gmap = _grad_map(x, lp, flow, mode, k)
    return GradientResult(gmap.detach(), lp.detach(), f.detach())


def box_union_mask(boxes: Tensor, height: int, width: int) -> Tensor:
    """Boolean `(H, W)` mask of the union of xyxy `boxes (N, 4)`; a pixel counts when its centre is
    inside a box."""
    centre_x = torch.arange(width, dtype=torch.float32, device=boxes.device) + 0.5
    centre_y = torch.arange(height, dtype=torch.float32, device=boxes.device) + 0.5
    in_x = (centre_x[None] >= boxes[:, 0:1]) & (centre_x[None] < boxes[:, 2:3])
    in_y = (centre_y[None] >= boxes[:, 1:2]) & (centre_y[None] < boxes[:, 3:4])
    return (in_y[:, :, None] & in_x[:, None, :]).any(dim=0)


def roi_mean(gradient: Tensor, detections: list[Detections], classes: Iterable[str],
             keep: Iterable[str] = DEFAULT_CLASSES) -> Tensor:
    """Mean of `gradient (B, H, W)` over the union of each image's boxes whose class (name from
    `classes`, the detector's label order) is in `keep`; the whole image when there are none."""
    names = tuple(classes)
    wanted = torch.tensor([n in set(keep) for n in names], dtype=torch.bool)
    b, h, w = gradient.shape
    out = torch.empty(b, dtype=gradient.dtype)
    for i, det in enumerate(detections):
        boxes = det.boxes[wanted[det.labels.cpu()].to(det.boxes.device)] if len(det) else det.boxes
        mask = box_union_mask(boxes.to(gradient.device), h, w) if len(boxes) else None
        if mask is None or not bool(mask.any()):
            out[i] = gradient[i].mean()
        else:
            out[i] = gradient[i][mask].mean()
    return out


def analyse(detector: Detector, flow: FeatureFlow, images: Tensor, mode: Mode = "log_p",
            score_threshold: float | None = None) -> Analysis:
    """Detect, compute the gradient image and the ROI objective for a batch of images.

    For `CenterNetDetector` this is one forward pass (detections and F(I) share the trunk) and one
    backward pass to the pixels; any other `Detector` gets `detect` and `features` separately.
    """
    _check_mode(mode)
    x, k = _leaf(detector, images)
    size = (images.shape[-1], images.shape[-2])
    with torch.enable_grad():
        if isinstance(detector, CenterNetDetector):
            raw, f = detector(x)
            thr = detector.config.score_threshold if score_threshold is None else score_threshold
            dets = detector.decode(raw.detach(), size, thr)
        else:
            dets = detector.detect(images)
            if score_threshold is not None:
                dets = [d.above(score_threshold) for d in dets]
            f = detector.features(x)
        lp = flow.log_prob(f)
        gmap = _grad_map(x, lp, flow, mode, k).detach()
    grad = GradientResult(gmap, lp.detach(), f.detach())
    return Analysis(dets, grad, roi_mean(gmap, dets, detector.classes))
