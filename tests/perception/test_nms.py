"""Box IoU and class-aware NMS."""
from __future__ import annotations

import torch

from glowsim.perception.nms import batched_nms, box_iou, nms


def test_box_iou_hand_values():
    a = torch.tensor([[0.0, 0.0, 10.0, 10.0]])
    b = torch.tensor([[0.0, 0.0, 10.0, 10.0], [5.0, 0.0, 15.0, 10.0], [20.0, 20.0, 30.0, 30.0]])
    assert torch.allclose(box_iou(a, b), torch.tensor([[1.0, 50 / 150, 0.0]]))


def test_nms_keeps_best_of_overlapping_same_class():
    boxes = torch.tensor([[0.0, 0, 10, 10], [1.0, 1, 11, 11], [50.0, 50, 60, 60]])
    scores = torch.tensor([0.8, 0.9, 0.3])
    assert nms(boxes, scores, 0.5).tolist() == [1, 2]


def test_batched_nms_is_class_aware():
    boxes = torch.tensor([[0.0, 0, 10, 10], [1.0, 1, 11, 11], [0.5, 0.5, 10.5, 10.5]])
    scores = torch.tensor([0.9, 0.8, 0.7])
    labels = torch.tensor([0, 1, 0])
    keep = batched_nms(boxes, scores, labels, 0.5)
    assert keep.tolist() == [0, 1]          # box 2 suppressed by box 0 (same class), box 1 survives


def test_nms_threshold_is_strict_and_chains_correctly():
    # 0 suppresses 1; 1 would suppress 2, but 1 is gone, so 2 stays (greedy, not transitive).
    boxes = torch.tensor([[0.0, 0, 10, 10], [4.0, 0, 14, 10], [8.0, 0, 18, 10]])
    scores = torch.tensor([0.9, 0.8, 0.7])
    assert nms(boxes, scores, 0.4).tolist() == [0, 2]


def test_nms_empty():
    e = torch.zeros(0, 4)
    assert nms(e, torch.zeros(0), 0.5).numel() == 0
    assert batched_nms(e, torch.zeros(0), torch.zeros(0, dtype=torch.long), 0.5).numel() == 0
