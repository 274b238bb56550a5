"""Detection metrics: COCO mAP through pycocotools (the reference implementation) and simple
IoU matching for recall and for the correlate experiment.

Ground truth is a COCO dict (`images`, `annotations`, `categories`). Annotations with `ignore: 1`
(objects too occluded to count) are passed to pycocotools as `iscrowd: 1`: pycocotools overwrites
its own `ignore` field from `iscrowd`, and a crowd region neither rewards nor penalises detections
that fall on it — the behaviour the ignore flag asks for.
"""
from __future__ import annotations

import contextlib
import copy
import io
from typing import Any, Mapping, Sequence

import numpy as np
import torch
from torch import Tensor

from glowsim.perception.detector import Detections
from glowsim.perception.nms import box_iou


def detections_to_coco(image_id: int, det: Detections) -> list[dict[str, Any]]:
    """COCO result records (category id = label + 1, bbox xywh) for one image."""
    out = []
    for box, score, label in zip(det.boxes.tolist(), det.scores.tolist(), det.labels.tolist()):
        x0, y0, x1, y1 = box
        out.append({"image_id": int(image_id), "category_id": int(label) + 1,
                    "bbox": [x0, y0, x1 - x0, y1 - y0], "score": float(score)})
    return out


def _prepared_gt(gt: Mapping[str, Any]) -> dict[str, Any]:
    gt = copy.deepcopy(dict(gt))
    for i, ann in enumerate(gt["annotations"]):
        ann.setdefault("id", i + 1)
        ann.setdefault("area", float(ann["bbox"][2] * ann["bbox"][3]))
        ann["iscrowd"] = int(bool(ann.get("iscrowd", 0) or ann.get("ignore", 0)))
    gt.setdefault("info", {})
    return gt


def coco_evaluate(gt: Mapping[str, Any], detections: Mapping[int, Detections]) -> dict[str, Any]:
    """mAP@0.5, mAP@[0.5:0.95] and per-class AP@0.5 of `detections` (image id → Detections).

    Classes without ground truth in `gt` get AP None and are left out of the mean (as pycocotools
    does). Evaluation runs on the images listed in `gt`.
    """
    from pycocotools.coco import COCO
    from pycocotools.cocoeval import COCOeval

    gt = _prepared_gt(gt)
    names = {c["id"]: c["name"] for c in gt["categories"]}
    results = [r for iid, det in detections.items() for r in detections_to_coco(iid, det)]
    per_class: dict[str, float | None] = {n: None for n in names.values()}
    with contextlib.redirect_stdout(io.StringIO()):
        coco_gt = COCO()
        coco_gt.dataset = gt
        coco_gt.createIndex()
        if not results:
            present = {a["category_id"] for a in gt["annotations"] if not a["iscrowd"]}
            for cid in present:
                per_class[names[cid]] = 0.0
            return {"map50": 0.0 if present else None, "map50_95": 0.0 if present else None,
                    "per_class_ap50": per_class, "images": len(gt["images"]),
                    "detections": 0}
        coco_dt = coco_gt.loadRes(results)
        ev = COCOeval(coco_gt, coco_dt, iouType="bbox")
        ev.params.imgIds = [img["id"] for img in gt["images"]]
        ev.evaluate()
        ev.accumulate()
        ev.summarize()
    # precision: [iou thresholds, recall points, categories, area ranges, max dets]
    prec = ev.eval["precision"]
    for k, cid in enumerate(ev.params.catIds):
        p = prec[0, :, k, 0, -1]
        p = p[p > -1]
        per_class[names[cid]] = float(p.mean()) if p.size else None
    def _stat(v: float) -> float | None:
        return None if v < 0 else float(v)
    return {"map50": _stat(ev.stats[1]), "map50_95": _stat(ev.stats[0]),
            "per_class_ap50": per_class, "images": len(gt["images"]), "detections": len(results)}


def match(det: Detections, gt_boxes: Tensor, gt_labels: Tensor, iou_threshold: float = 0.5,
          ) -> tuple[Tensor, Tensor]:
    """Greedy matching, highest score first: a detection is correct when it overlaps an unmatched
    ground-truth box of the same class with IoU ≥ `iou_threshold`.

    Returns (`(N,)` bool: detection is correct, `(M,)` bool: ground truth was found).
    """
    n, m = len(det), int(gt_boxes.shape[0])
    correct = torch.zeros(n, dtype=torch.bool)
    found = torch.zeros(m, dtype=torch.bool)
    if n == 0 or m == 0:
        return correct, found
    iou = box_iou(det.boxes.float(), gt_boxes.float())
    same = det.labels[:, None] == gt_labels[None, :]
    iou = torch.where(same, iou, torch.zeros_like(iou))
    for i in torch.argsort(det.scores, descending=True).tolist():
        cand = torch.where(found, torch.full_like(iou[i], -1.0), iou[i])
        j = int(cand.argmax())
        if cand[j] >= iou_threshold:
            correct[i] = True
            found[j] = True
    return correct, found


def recall(dets: Sequence[Detections], gt_boxes: Sequence[Tensor], gt_labels: Sequence[Tensor],
           iou_threshold: float = 0.5) -> float:
    """Fraction of ground-truth boxes found over a set of images (NaN when there are none)."""
    hits = total = 0
    for d, b, l in zip(dets, gt_boxes, gt_labels):
        _, found = match(d, b, l, iou_threshold)
        hits += int(found.sum())
        total += int(found.numel())
    return hits / total if total else float(np.nan)
