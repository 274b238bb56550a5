"""``nf_grad_per_object``: the paper's future work — options chosen per object region, detections
fused over the frames.

1. **Proposals.** One frame at the camera defaults (one evaluation); its detections of the eight
   classes at the detector's own threshold are the object proposals. Each box is grown by
   :data:`GROW` of its size; boxes whose grown versions overlap form one cluster (union-find),
   and a cluster's region is the bounding box of its members plus a :data:`MARGIN` margin,
   clipped to the image. At most :data:`MAX_REGIONS` regions are kept, highest summed score
   first. No proposal: one region, the whole image (then this is ``nf_grad`` with one more frame).
2. **Per region.** The protocol's optimiser minimises the nf_grad objective *restricted to the
   region*: the mean of the gradient image ``|∂ log p / ∂I|`` over the region's pixels (the
   region is fixed; it is not re-detected per frame). The budget left after the first frame is
   split evenly: each region gets ``b`` evaluations for its search and one frame for its answer.
   The GA is scaled to ``b`` (population ``max(2, round(P · b / budget))``, the rest iterations);
   any other optimiser gets ``budget = b``. Each region's search draws from its own stream
   (``context.rng("optimizer", i)``).
3. **Fusion.** One new frame per region at its best options. From region i's frame the detections
   (down to the scoring threshold) whose box centre lies in region i are kept; from the first
   frame those whose centre lies in no region. These are fused with class-aware NMS
   (``glowsim.perception.nms.batched_nms``, the detector's IoU threshold).

Every frame counts: ``evaluations = 1 + Σ b + regions <= the protocol's budget``. The answer is
the fused detections (``StrategyResult.detections``, which the runner scores instead of detecting
on its final frame) and, as ``x``, the options of the largest region (the runner's final frame and
gradient image are taken there, for the images only).
"""
from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import torch

from glowsim.strategies.base import Strategy, StrategyContext, StrategyResult, minimize
from glowsim.strategies.objectives import finite_or_inf
from glowsim.strategies.paper import perception_of
from glowsim.strategies.registry import STRATEGIES, make_optimizer

MAX_REGIONS = 4
GROW = 0.25
MARGIN = 0.10
DEFAULT_NMS_IOU = 0.6


def cluster_regions(boxes: np.ndarray, scores: np.ndarray, width: int, height: int,
                    max_regions: int = MAX_REGIONS) -> list[np.ndarray]:
    """Regions (xyxy float arrays) from proposal boxes (N, 4): clusters of boxes whose grown
    versions overlap, each the members' bounding box plus a margin, best summed score first."""
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    n = len(boxes)
    if n == 0:
        return []
    size = np.stack([boxes[:, 2] - boxes[:, 0], boxes[:, 3] - boxes[:, 1]], 1)
    grown = np.concatenate([boxes[:, :2] - GROW * size, boxes[:, 2:] + GROW * size], 1)
    parent = list(range(n))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for i in range(n):
        for j in range(i + 1, n):
            a, b = grown[i], grown[j]
            if a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]:
                parent[find(i)] = find(j)
    groups: dict[int, list[int]] = {}
    for i in range(n):
        groups.setdefault(find(i), []).append(i)
    out = []
    for members in groups.values():
        m = boxes[members]
        box = np.array([m[:, 0].min(), m[:, 1].min(), m[:, 2].max(), m[:, 3].max()])
        pad = MARGIN * np.array([box[2] - box[0], box[3] - box[1]])
        box = np.array([max(0.0, box[0] - pad[0]), max(0.0, box[1] - pad[1]),
                        min(float(width), box[2] + pad[0]), min(float(height), box[3] + pad[1])])
        out.append((float(np.sum(np.asarray(scores)[members])), min(members), box))
    out.sort(key=lambda t: (-t[0], t[1]))
    return [box for _, _, box in out[:max_regions]]


def region_mask(box: np.ndarray, height: int, width: int) -> torch.Tensor:
    from glowsim.perception.gradient import box_union_mask

    return box_union_mask(torch.tensor(np.asarray(box, np.float32)[None]), height, width)


def centres_in(boxes: torch.Tensor, region: np.ndarray) -> torch.Tensor:
    cx = (boxes[:, 0] + boxes[:, 2]) / 2
    cy = (boxes[:, 1] + boxes[:, 3]) / 2
    return (cx >= region[0]) & (cx < region[2]) & (cy >= region[1]) & (cy < region[3])


def split_budget(budget: int, n_regions: int) -> tuple[int, int]:
    """(regions, evaluations per region search) for a budget including the first frame and one
    answer frame per region; (0, 0) when there is no room for any search."""
    left = int(budget) - 1
    r = min(n_regions, max(1, left // 3))
    if left < 3 or r < 1:
        return 0, 0
    return r, (left - r) // r


@STRATEGIES.register()
class NfGradPerObjectStrategy(Strategy):
    name = "nf_grad_per_object"
    description = ("the paper's future work: nf_grad optimised per object region (proposals of a "
                   "first frame), one frame per region, detections fused by class-aware NMS")
    base_options: ClassVar[dict[str, Any]] = {}
    frame_cost = 1.5      # nf_grad's objective

    def run(self, context: StrategyContext) -> StrategyResult:
        from glowsim.perception.detector import Detections
        from glowsim.perception.nms import batched_nms
        from glowsim.scene.classes import DEFAULT_CLASSES

        perception = perception_of(context, self.name)
        settings = context.settings
        budget = int(settings.budget)
        n = len(context.space.names)
        x0 = np.array(context.defaults, dtype=np.float64)
        first = context.capture(x0[None, :])
        height, width = int(first.shape[-2]), int(first.shape[-1])
        (proposals,) = perception.analyse(first).detections
        classes = perception.classes
        keep = [i for i in range(len(proposals))
                if classes[int(proposals.labels[i])] in DEFAULT_CLASSES]
        regions = cluster_regions(proposals.boxes[keep].cpu().numpy(),
                                  proposals.scores[keep].cpu().numpy(), width, height)
        if not regions:
            regions = [np.array([0.0, 0.0, float(width), float(height)])]
        n_regions, per = split_budget(budget, len(regions))
        (first_dets,) = perception.detect_for_scoring(first)
        if n_regions == 0:
            return StrategyResult(x=x0, evaluations=context.frames, detections=first_dets,
                                  notes=("no budget for a region search",))
        regions = regions[:n_regions]
        best_x, trace = [], []
        for i, region in enumerate(regions):
            mask = region_mask(region, height, width)

            def evaluate(x: np.ndarray, mask=mask) -> np.ndarray:
                grad = perception.analyse(context.capture(x)).gradient.image
                m = mask.to(grad.device)
                return finite_or_inf(grad[:, m].mean(dim=1).double().cpu().numpy())

            if settings.name == "ga":
                pop = max(2, int(round(settings.population * per / max(budget, 1))))
                pop = min(pop, per)
                kw = {"population": pop, "iterations": per - pop,
                      "mutation_prob": settings.mutation_prob}
            else:
                kw = {"budget": per}
            opt = make_optimizer(settings.name, n, context.rng("optimizer", i), x0=x0, **kw)
            res = minimize(evaluate, opt)
            best_x.append(res.x)
            trace.extend(opt.history()[1].tolist())
        finals = context.capture(np.stack(best_x))
        dets = perception.detect_for_scoring(finals)
        parts_b, parts_s, parts_l = [], [], []
        for region, d in zip(regions, dets):
            m = centres_in(d.boxes, region)
            parts_b.append(d.boxes[m])
            parts_s.append(d.scores[m])
            parts_l.append(d.labels[m])
        outside = torch.ones(len(first_dets), dtype=torch.bool)
        for region in regions:
            outside &= ~centres_in(first_dets.boxes, region)
        parts_b.append(first_dets.boxes[outside])
        parts_s.append(first_dets.scores[outside])
        parts_l.append(first_dets.labels[outside])
        boxes = torch.cat([b.float().reshape(-1, 4) for b in parts_b])
        scores = torch.cat([s.float().reshape(-1) for s in parts_s])
        labels = torch.cat([lab.long().reshape(-1) for lab in parts_l])
        cfg = getattr(perception.detector, "config", None)
        iou = float(getattr(cfg, "iou_threshold", DEFAULT_NMS_IOU))
        kept = batched_nms(boxes, scores, labels, iou)
        fused = Detections(boxes[kept].contiguous(), scores[kept].contiguous(),
                           labels[kept].contiguous())
        areas = [(r[2] - r[0]) * (r[3] - r[1]) for r in regions]
        report = getattr(context, "report", None)
        if report is not None:
            report(trace=trace)
        return StrategyResult(x=np.clip(best_x[int(np.argmax(areas))], 0.0, 1.0),
                              evaluations=context.frames, detections=fused,
                              notes=(f"{len(regions)} regions, {per} evaluations each",))
