"""mAP through pycocotools on a hand-made case, and greedy matching."""
from __future__ import annotations

import pytest
import torch

from glowsim.perception.detector import Detections
from glowsim.perception.metrics import coco_evaluate, match, recall


def _gt():
    def ann(i, img, cat, box, ignore=0):
        return {"id": i, "image_id": img, "category_id": cat, "bbox": box,
                "area": box[2] * box[3], "iscrowd": 0, "ignore": ignore}
    return {"images": [{"id": 1, "width": 100, "height": 100}, {"id": 2, "width": 100, "height": 100}],
            "categories": [{"id": 1, "name": "apple"}, {"id": 2, "name": "banana"},
                           {"id": 3, "name": "book"}],
            "annotations": [ann(1, 1, 1, [10, 10, 20, 20]), ann(2, 2, 1, [50, 50, 20, 20]),
                            ann(3, 1, 2, [60, 10, 30, 10]),
                            ann(4, 2, 2, [0, 0, 30, 30], ignore=1)]}


def _det(rows):
    t = torch.tensor(rows, dtype=torch.float32).reshape(-1, 6)
    return Detections(t[:, :4], t[:, 4], t[:, 5].long())


def test_hand_made_map():
    # apple (label 0): scores 0.9 hit, 0.8 miss, 0.7 hit -> precision 1, 1/2, 2/3 at recall .5, .5, 1.
    # 101-point interpolated AP = (51 * 1 + 50 * 2/3) / 101.
    # banana (label 1): one hit; a detection on the ignored (crowd) box is neither TP nor FP -> 1.
    dets = {1: _det([[10, 10, 30, 30, 0.9, 0], [80, 80, 95, 95, 0.8, 0], [60, 10, 90, 20, 0.85, 1]]),
            2: _det([[50, 50, 70, 70, 0.7, 0], [0, 0, 30, 30, 0.95, 1]])}
    m = coco_evaluate(_gt(), dets)
    ap_apple = (51 + 50 * 2 / 3) / 101
    assert m["per_class_ap50"]["apple"] == pytest.approx(ap_apple, abs=1e-6)
    assert m["per_class_ap50"]["banana"] == pytest.approx(1.0)
    assert m["per_class_ap50"]["book"] is None          # no ground truth: left out of the mean
    assert m["map50"] == pytest.approx((ap_apple + 1.0) / 2, abs=1e-6)
    assert m["map50_95"] <= m["map50"]


def test_no_detections_is_zero_map():
    m = coco_evaluate(_gt(), {1: Detections.empty(), 2: Detections.empty()})
    assert m["map50"] == 0.0 and m["per_class_ap50"]["apple"] == 0.0


def test_match_greedy_same_class():
    det = _det([[0, 0, 10, 10, 0.9, 0], [0, 0, 10, 10, 0.8, 0], [20, 20, 30, 30, 0.7, 1]])
    gt_b = torch.tensor([[0.0, 0, 10, 10], [20, 20, 30, 30]])
    correct, found = match(det, gt_b, torch.tensor([0, 0]))
    assert correct.tolist() == [True, False, False]     # duplicate and wrong class are incorrect
    assert found.tolist() == [True, False]
    assert recall([det], [gt_b], [torch.tensor([0, 0])]) == 0.5
