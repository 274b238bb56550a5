"""Matching and scores on hand-made cases; mAP@0.5 against a hand-computed value."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from glowsim.bench.scoring import (CORRECT, FALSE, IGNORED, UNSCORED, DetectionSet, GroundTruth,
                                   box_iou, coco_map50, match_detections, score_views)

CLASSES = ("apple", "banana", "cup")


def gt(*objs):
    """objs: (label, box) or (label, box, ignore)."""
    return GroundTruth.make([o[1] for o in objs], [o[0] for o in objs],
                            [bool(o[2]) if len(o) > 2 else False for o in objs])


def dets(*items):
    """items: (label, box, score)."""
    return DetectionSet.make([i[1] for i in items], [i[0] for i in items], [i[2] for i in items])


BOX = (0.0, 0.0, 10.0, 10.0)


def test_iou_basics():
    iou = box_iou([BOX, (5, 0, 15, 10), (20, 20, 30, 30)], [BOX])
    np.testing.assert_allclose(iou[:, 0], [1.0, 50 / 150, 0.0])
    assert box_iou(np.zeros((0, 4)), [BOX]).shape == (0, 1)


@pytest.mark.parametrize("y1, expected", [(5.0, CORRECT), (4.99, FALSE), (5.01, CORRECT)])
def test_iou_threshold_inclusive_just_below_and_above(y1, expected):
    # IoU = y1 / 10: exactly 0.5 counts, 0.499 does not, 0.501 does.
    m = match_detections(dets(("cup", (0, 0, 10, y1), 0.9)), gt(("cup", BOX)))
    assert m.status.tolist() == [expected]
    assert m.fn == (0 if expected == CORRECT else 1)


def test_duplicates_greedy_by_confidence():
    # The more confident detection takes the object even with the lower IoU.
    d = dets(("cup", (0, 0, 10, 9), 0.6), ("cup", (0, 0, 10, 6), 0.9), ("cup", BOX, 0.3))
    m = match_detections(d, gt(("cup", BOX)))
    assert m.status.tolist() == [FALSE, CORRECT, FALSE]
    assert m.gt_index.tolist() == [-1, 0, -1]
    assert (m.tp, m.fp, m.fn) == (1, 2, 0)


def test_highest_iou_object_among_free_ones():
    g = gt(("cup", (0, 0, 10, 10)), ("cup", (2, 0, 12, 10)))
    m = match_detections(dets(("cup", (2, 0, 12, 10), 0.9), ("cup", (1, 0, 11, 10), 0.8)), g)
    assert m.gt_index.tolist() == [1, 0] and m.tp == 2


def test_wrong_class_is_false_and_object_missed():
    m = match_detections(dets(("banana", BOX, 0.9)), gt(("apple", BOX)))
    assert m.status.tolist() == [FALSE] and (m.tp, m.fp, m.fn) == (0, 1, 1)


def test_ignored_object_neither_missed_nor_makes_detection_false():
    g = gt(("cup", BOX, True), ("apple", (50, 50, 60, 60), True))
    m = match_detections(dets(("cup", BOX, 0.9), ("cup", (0, 0, 10, 9), 0.8)), g)
    # First matches the ignored cup: ignored. The duplicate is false, as for any object.
    assert m.status.tolist() == [IGNORED, FALSE]
    assert (m.tp, m.fp, m.fn, m.n_objects) == (0, 1, 0, 0)


def test_non_ignored_object_preferred_over_ignored():
    g = gt(("cup", BOX, True), ("cup", (0, 0, 10, 8)))
    m = match_detections(dets(("cup", BOX, 0.9)), g)  # IoU 1.0 with ignored, 0.8 with the other
    assert m.status.tolist() == [CORRECT] and m.gt_index.tolist() == [1]


def test_confidence_threshold_inclusive_and_vocabulary():
    d = dets(("cup", BOX, 0.5), ("cup", BOX, 0.49), ("person", BOX, 0.99))
    m = match_detections(d, gt(("cup", BOX)), confidence=0.5, classes=CLASSES)
    assert m.status.tolist() == [CORRECT, UNSCORED, UNSCORED]


def test_empty_detections_and_empty_ground_truth():
    m = match_detections(dets(), gt(("cup", BOX), ("apple", BOX)))
    assert (m.tp, m.fp, m.fn) == (0, 0, 2)
    s = score_views([dets()], [gt(("cup", BOX))], CLASSES)
    assert (s.recall, s.precision, s.f1, s.map50) == (0.0, 0.0, 0.0, 0.0)
    s = score_views([dets()], [GroundTruth.make(np.zeros((0, 4)), [])], CLASSES)
    assert s.correct_total == 0 and s.map50 == 0.0 and s.ap50_per_class == {}
    s = score_views([], [], CLASSES)
    assert s.objects_total == 0 and s.f1 == 0.0


def test_score_views_totals_per_class():
    views_gt = [gt(("apple", BOX), ("cup", (20, 20, 30, 30))), gt(("banana", BOX), ("cup", BOX, 1))]
    views_dt = [dets(("apple", BOX, 0.9), ("cup", (20, 20, 30, 30), 0.8), ("cup", BOX, 0.7)),
                dets(("apple", BOX, 0.9), ("cup", BOX, 0.9))]
    s = score_views(views_dt, views_gt, CLASSES, confidence=0.5)
    assert s.correct_per_class == {"apple": 1, "banana": 0, "cup": 1}
    assert s.false_per_class == {"apple": 1, "banana": 0, "cup": 1}
    assert s.objects_per_class == {"apple": 1, "banana": 1, "cup": 1}
    assert (s.correct_total, s.false_total, s.missed_total, s.objects_total) == (2, 2, 1, 3)
    assert s.recall == pytest.approx(2 / 3) and s.precision == pytest.approx(0.5)
    assert s.f1 == pytest.approx(2 * 0.5 * (2 / 3) / (0.5 + 2 / 3))
    assert set(s.to_dict()) >= {"correct_per_class", "recall", "map50"}


def test_map50_hand_computed(capsys):
    # apple: 3 objects; detections by score: TP, FP, TP, FP -> recall 1/3, 1/3, 2/3, 2/3 and
    # precision 1, 1/2, 2/3, 1/2. Interpolated (101 points): 1 for recall 0..0.33 (34 points),
    # 2/3 for 0.34..0.66 (33 points), 0 beyond: AP = (34 + 33 * 2/3) / 101 = 56 / 101.
    # An extra detection on an ignored apple changes nothing. banana: one object, one TP: AP 1.
    # cup: no objects, one detection: no AP, left out of the mean.
    a1, a2, a3 = (0, 0, 10, 10), (20, 0, 30, 10), (40, 0, 50, 10)
    g = [gt(("apple", a1), ("apple", a2), ("apple", a3), ("apple", (80, 80, 90, 90), True)),
         gt(("banana", a1))]
    d = [dets(("apple", a1, 0.9), ("apple", (100, 100, 110, 110), 0.8), ("apple", a2, 0.7),
              ("apple", (120, 100, 130, 110), 0.6), ("apple", (80, 80, 90, 90), 0.85)),
         dets(("banana", a1, 0.5), ("cup", a1, 0.4))]
    m, per_class = coco_map50(d, g, CLASSES)
    assert per_class["apple"] == pytest.approx(56 / 101)
    assert per_class["banana"] == pytest.approx(1.0)
    assert "cup" not in per_class
    assert m == pytest.approx((56 / 101 + 1.0) / 2)
    assert capsys.readouterr().out == ""  # pycocotools silenced


def test_from_coco_and_coerce():
    anns = [{"id": 1, "image_id": 0, "category_id": 2, "bbox": [1, 2, 3, 4], "ignore": 0},
            {"id": 2, "image_id": 0, "category_id": 1, "bbox": [0, 0, 5, 5], "ignore": 1},
            {"id": 3, "image_id": 0, "category_id": 3, "bbox": [0, 0, 5, 5], "iscrowd": 1}]
    g = GroundTruth.from_coco(anns, list(CLASSES))
    np.testing.assert_array_equal(g.boxes[0], [1, 2, 4, 6])
    assert g.labels == ("banana", "apple", "cup") and g.ignore.tolist() == [False, True, True]
    g2 = GroundTruth.from_coco(anns, [{"id": i + 1, "name": c} for i, c in enumerate(CLASSES)])
    assert g2.labels == g.labels
    with pytest.raises(ValueError, match="category_id 9"):
        GroundTruth.from_coco([{"bbox": [0, 0, 1, 1], "category_id": 9}], CLASSES)
    import torch

    obj = SimpleNamespace(boxes=torch.tensor([[1.0, 2.0, 4.0, 6.0]]), labels=["banana"],
                          scores=torch.tensor([0.7]))
    assert match_detections(obj, g).status.tolist() == [CORRECT]
    assert DetectionSet.coerce({"boxes": [BOX], "labels": ["cup"], "scores": [1.0]}).labels == ("cup",)
    # a detector's class indices become the ground truth's names
    idx = SimpleNamespace(boxes=torch.tensor([[1.0, 2.0, 4.0, 6.0], BOX]), labels=torch.tensor([1, 2]),
                          scores=torch.tensor([0.7, 0.2]))
    named = DetectionSet.named(idx, list(CLASSES))
    assert named.labels == (CLASSES[1], CLASSES[2]) and named.scores.tolist() == pytest.approx([0.7, 0.2])
    assert match_detections(named, g).status.tolist()[0] == CORRECT
    assert DetectionSet.named({"boxes": [BOX], "labels": ["cup"], "scores": [1.0]}, CLASSES).labels == ("cup",)


def test_bad_boxes():
    with pytest.raises(ValueError, match="x1 >= x0"):
        dets(("cup", (10, 0, 0, 10), 0.5))
    with pytest.raises(ValueError, match="same length"):
        DetectionSet.make([BOX], ["cup", "cup"], [0.5])
    with pytest.raises(ValueError, match=r"\(N, 4\)"):
        GroundTruth.make([[0, 0, 1]], ["cup"])
