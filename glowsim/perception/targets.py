"""CenterNet training targets and loss (Zhou et al., "Objects as Points", 2019).

Per object: a Gaussian peak on its class's heatmap at the box centre (radius from the CenterNet
rule: the box can shift by the radius and keep IoU ≥ 0.7), and at the centre cell the regression
targets log(w / 8), log(h / 8) and the sub-cell offset. Objects flagged `ignore` (too occluded to
count) get no peak, and their class's heatmap is not penalised inside their box either.
"""
from __future__ import annotations

import math

import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor

from glowsim.perception.detector import STRIDE


def gaussian_radius(h: float, w: float, min_overlap: float = 0.7) -> float:
    """The CenterNet radius (in cells) for a box of h×w cells."""
    a1, b1, c1 = 1, h + w, w * h * (1 - min_overlap) / (1 + min_overlap)
    r1 = (b1 + math.sqrt(b1 ** 2 - 4 * a1 * c1)) / 2
    a2, b2, c2 = 4, 2 * (h + w), (1 - min_overlap) * w * h
    r2 = (b2 + math.sqrt(b2 ** 2 - 4 * a2 * c2)) / 2
    a3, b3, c3 = 4 * min_overlap, -2 * min_overlap * (h + w), (min_overlap - 1) * w * h
    r3 = (b3 + math.sqrt(b3 ** 2 - 4 * a3 * c3)) / 2
    return min(r1, r2, r3)


def _splat(heat: np.ndarray, cx: int, cy: int, radius: int) -> None:
    sigma = (2 * radius + 1) / 6
    h, w = heat.shape
    x0, x1 = max(0, cx - radius), min(w, cx + radius + 1)
    y0, y1 = max(0, cy - radius), min(h, cy + radius + 1)
    ys, xs = np.mgrid[y0:y1, x0:x1]
    g = np.exp(-((xs - cx) ** 2 + (ys - cy) ** 2) / (2 * sigma ** 2))
    np.maximum(heat[y0:y1, x0:x1], g, out=heat[y0:y1, x0:x1])


def build_targets(boxes: np.ndarray, labels: np.ndarray, ignore: np.ndarray, num_classes: int,
                  out_hw: tuple[int, int]) -> dict[str, np.ndarray]:
    """Targets for one image; `boxes` xyxy in pixels of the detector's working size."""
    oh, ow = out_hw
    heat = np.zeros((num_classes, oh, ow), np.float32)
    weight = np.ones((num_classes, oh, ow), np.float32)
    reg = np.zeros((4, oh, ow), np.float32)
    mask = np.zeros((oh, ow), np.float32)
    for (x0, y0, x1, y1), lab, ign in zip(boxes / STRIDE, labels, ignore):
        bw, bh = x1 - x0, y1 - y0
        if bw <= 0 or bh <= 0:
            continue
        if ign:
            weight[lab, max(0, int(y0)):int(math.ceil(y1)), max(0, int(x0)):int(math.ceil(x1))] = 0.0
            continue
        cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
        ix, iy = min(int(cx), ow - 1), min(int(cy), oh - 1)
        _splat(heat[lab], ix, iy, max(0, int(gaussian_radius(bh, bw))))
        reg[:, iy, ix] = (math.log(bw), math.log(bh), cx - ix - 0.5, cy - iy - 0.5)
        mask[iy, ix] = 1.0
    weight[heat >= 1.0] = 1.0
    return {"heat": heat, "weight": weight, "reg": reg, "mask": mask}


def collate(targets: list[dict[str, np.ndarray]], device: torch.device | str = "cpu") -> dict[str, Tensor]:
    return {k: torch.from_numpy(np.stack([t[k] for t in targets])).to(device) for k in targets[0]}


def centernet_loss(raw: Tensor, tgt: dict[str, Tensor], size_weight: float = 1.0,
                   offset_weight: float = 1.0) -> tuple[Tensor, dict[str, float]]:
    """Penalty-reduced focal loss on the heatmap plus L1 on log size and offset at the centres."""
    nc = tgt["heat"].shape[1]
    logits = raw[:, :nc]
    gt = tgt["heat"]
    pos = (gt >= 1.0).float()
    log_p, log_1mp = F.logsigmoid(logits), F.logsigmoid(-logits)
    p = torch.sigmoid(logits)
    pos_loss = (log_p * (1 - p) ** 2 * pos).sum()
    neg_loss = (log_1mp * p ** 2 * (1 - gt) ** 4 * (1 - pos) * tgt["weight"]).sum()
    n_pos = pos.sum().clamp(min=1.0)
    heat_loss = -(pos_loss + neg_loss) / n_pos
    m = tgt["mask"][:, None]
    reg = raw[:, nc:]
    l1 = (reg - tgt["reg"]).abs() * m
    size_loss = l1[:, :2].sum() / n_pos
    off_loss = l1[:, 2:].sum() / n_pos
    total = heat_loss + size_weight * size_loss + offset_weight * off_loss
    return total, {"heat": float(heat_loss.detach()), "size": float(size_loss.detach()),
                   "offset": float(off_loss.detach())}
