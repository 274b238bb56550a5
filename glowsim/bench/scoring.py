"""Scoring detections against ground truth: correct detections, recall, precision, F1, mAP@0.5.

The matching rule (one view, one class vocabulary):

1. Only detections with ``score >= confidence`` take part (the threshold is inclusive), and, when
   a class vocabulary is given, only detections whose label is in it.
2. They are taken in order of decreasing score (equal scores: the order given).
3. A detection may match a ground-truth object of the *same class* with ``IoU >= iou_threshold``
   (inclusive, 0.5 by default) that no earlier detection matched. Among those it takes the
   non-ignored object with the highest IoU; only when there is none, the ignored object with the
   highest IoU. Equal IoUs: the object listed first.
4. A detection matched to a non-ignored object is *correct*; one matched to an ignored object is
   *ignored* (neither correct nor false); any other is *false* (wrong class, IoU too low, or a
   duplicate of an object already matched).
5. A non-ignored object left unmatched is *missed*; an ignored object never counts as missed.

This is COCO's rule for non-crowd ``ignore`` objects, applied at one confidence threshold. Boxes are
``(x0, y0, x1, y1)`` in pixels, continuous coordinates (no +1), as in COCO and torchvision.
Recall = correct / non-ignored objects, precision = correct / (correct + false), F1 their harmonic
mean; a ratio with a zero denominator is 0.0 (scikit-learn's ``zero_division=0``).

COCO mAP@0.5 is computed by pycocotools (101-point interpolated AP at IoU 0.5, all areas, up to 100
detections per image, averaged over classes that have at least one non-ignored object) from *all*
detections given, whatever their score: AP integrates over thresholds.
"""
from __future__ import annotations

import contextlib
import io
from dataclasses import dataclass
from typing import Any, Hashable, Iterable, Mapping, Sequence

import numpy as np

CORRECT, FALSE, IGNORED, UNSCORED = 1, 0, -1, -2


# ------------------------------------------------------------------------------------ containers
def _as_boxes(boxes: Any, what: str) -> np.ndarray:
    b = np.asarray(boxes, dtype=np.float64)
    if b.size == 0:
        return np.zeros((0, 4))
    if b.ndim != 2 or b.shape[1] != 4:
        raise ValueError(f"{what} must have shape (N, 4) as (x0, y0, x1, y1), got {b.shape}")
    if not np.all(np.isfinite(b)):
        raise ValueError(f"{what} must be finite")
    if np.any(b[:, 2] < b[:, 0]) or np.any(b[:, 3] < b[:, 1]):
        raise ValueError(f"{what} must be (x0, y0, x1, y1) with x1 >= x0 and y1 >= y0")
    return b


@dataclass(frozen=True)
class GroundTruth:
    """The objects of one view: ``boxes`` (M, 4) xyxy pixels, ``labels`` (M,) class names,
    ``ignore`` (M,) bool."""

    boxes: np.ndarray
    labels: tuple[Hashable, ...]
    ignore: np.ndarray

    def __post_init__(self) -> None:
        boxes = _as_boxes(self.boxes, "ground-truth boxes")
        labels = tuple(self.labels)
        ignore = np.zeros(len(labels), bool) if self.ignore is None else \
            np.asarray(self.ignore, dtype=bool).reshape(-1)
        if not (len(boxes) == len(labels) == len(ignore)):
            raise ValueError(f"ground truth: {len(boxes)} boxes, {len(labels)} labels and "
                             f"{len(ignore)} ignore flags; they must be the same length")
        object.__setattr__(self, "boxes", boxes)
        object.__setattr__(self, "labels", labels)
        object.__setattr__(self, "ignore", ignore)

    @classmethod
    def make(cls, boxes: Any, labels: Iterable[Hashable],
             ignore: Iterable[bool] | None = None) -> "GroundTruth":
        return cls(boxes, tuple(labels), None if ignore is None else np.asarray(list(ignore)))

    @classmethod
    def from_coco(cls, annotations: Iterable[Mapping[str, Any]],
                  categories: Mapping[int, str] | Sequence[Mapping[str, Any]] | Sequence[str]
                  ) -> "GroundTruth":
        """From COCO annotation dicts (``bbox`` as [x, y, w, h], ``category_id``, optional
        ``ignore`` and ``iscrowd``; either flag makes the object ignored). ``categories``: a map
        from id to name, COCO category dicts, or the class names in id order 1, 2, ...
        """
        names = _category_names(categories)
        boxes, labels, ignore = [], [], []
        for ann in annotations:
            x, y, w, h = (float(v) for v in ann["bbox"])
            boxes.append((x, y, x + w, y + h))
            cid = int(ann["category_id"])
            if cid not in names:
                raise ValueError(f"annotation {ann.get('id')} has category_id {cid}, which is "
                                 f"not among the categories {sorted(names)}")
            labels.append(names[cid])
            ignore.append(bool(ann.get("ignore", 0)) or bool(ann.get("iscrowd", 0)))
        return cls.make(np.asarray(boxes).reshape(-1, 4), labels, ignore)


@dataclass(frozen=True)
class DetectionSet:
    """The detections on one frame: ``boxes`` (N, 4) xyxy pixels, ``labels`` (N,) class names,
    ``scores`` (N,) confidences."""

    boxes: np.ndarray
    labels: tuple[Hashable, ...]
    scores: np.ndarray

    def __post_init__(self) -> None:
        boxes = _as_boxes(self.boxes, "detection boxes")
        labels = tuple(self.labels)
        scores = np.asarray(self.scores, dtype=np.float64).reshape(-1)
        if not (len(boxes) == len(labels) == len(scores)):
            raise ValueError(f"detections: {len(boxes)} boxes, {len(labels)} labels and "
                             f"{len(scores)} scores; they must be the same length")
        object.__setattr__(self, "boxes", boxes)
        object.__setattr__(self, "labels", labels)
        object.__setattr__(self, "scores", scores)

    @classmethod
    def make(cls, boxes: Any, labels: Iterable[Hashable], scores: Any) -> "DetectionSet":
        return cls(boxes, tuple(labels), scores)

    @classmethod
    def coerce(cls, obj: Any) -> "DetectionSet":
        """A DetectionSet from anything with ``boxes``, ``labels`` and ``scores`` (attributes or
        mapping keys), e.g. the perception layer's ``Detections``; torch tensors are accepted."""
        if isinstance(obj, cls):
            return obj
        get = obj.__getitem__ if isinstance(obj, Mapping) else lambda k: getattr(obj, k)
        boxes, labels, scores = (_to_numpy(get(k)) for k in ("boxes", "labels", "scores"))
        labels = [v.item() if hasattr(v, "item") else v for v in np.asarray(labels, object)]
        return cls.make(boxes, labels, scores)

    @classmethod
    def named(cls, obj: Any, classes: Sequence[str]) -> "DetectionSet":
        """`coerce`, with integer labels (a detector's class indices) turned into the names
        ``classes[i]``, as the ground truth labels them; names are kept."""
        d = cls.coerce(obj)
        return cls.make(d.boxes, [lab if isinstance(lab, str) else classes[int(lab)] for lab in d.labels],
                        d.scores)


def _to_numpy(value: Any) -> Any:
    if hasattr(value, "detach"):  # torch tensor, without importing torch
        return value.detach().cpu().numpy()
    return value


def _category_names(categories: Any) -> dict[int, str]:
    if isinstance(categories, Mapping):
        return {int(k): v for k, v in categories.items()}
    items = list(categories)
    if items and isinstance(items[0], Mapping):
        return {int(c["id"]): c["name"] for c in items}
    return {i + 1: name for i, name in enumerate(items)}


# -------------------------------------------------------------------------------------- matching
def box_iou(a: Any, b: Any) -> np.ndarray:
    """IoU of every box in ``a`` (N, 4) with every box in ``b`` (M, 4), xyxy: (N, M) float64.
    Two empty boxes have IoU 0."""
    a = _as_boxes(a, "boxes a")
    b = _as_boxes(b, "boxes b")
    lt = np.maximum(a[:, None, :2], b[None, :, :2])
    rb = np.minimum(a[:, None, 2:], b[None, :, 2:])
    wh = np.clip(rb - lt, 0.0, None)
    inter = wh[..., 0] * wh[..., 1]
    area_a = (a[:, 2] - a[:, 0]) * (a[:, 3] - a[:, 1])
    area_b = (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])
    union = area_a[:, None] + area_b[None, :] - inter
    with np.errstate(divide="ignore", invalid="ignore"):
        iou = np.where(union > 0, inter / union, 0.0)
    return iou


@dataclass(frozen=True)
class Match:
    """The matching of one view's detections to its ground truth.

    ``status`` (N,): per detection in the order given, ``CORRECT`` (1), ``FALSE`` (0),
    ``IGNORED`` (-1, matched an ignored object) or ``UNSCORED`` (-2, below the confidence
    threshold or outside the vocabulary). ``gt_index`` (N,): the object matched, -1 if none.
    ``gt_matched`` (M,): whether each object was matched.
    """

    detections: DetectionSet
    ground_truth: GroundTruth
    status: np.ndarray
    gt_index: np.ndarray
    gt_matched: np.ndarray

    @property
    def correct(self) -> np.ndarray:
        return self.status == CORRECT

    @property
    def tp(self) -> int:
        return int(np.sum(self.status == CORRECT))

    @property
    def fp(self) -> int:
        return int(np.sum(self.status == FALSE))

    @property
    def fn(self) -> int:
        return int(np.sum(~self.gt_matched & ~self.ground_truth.ignore))

    @property
    def n_objects(self) -> int:
        """Non-ignored ground-truth objects."""
        return int(np.sum(~self.ground_truth.ignore))


def match_detections(detections: Any, ground_truth: GroundTruth, iou_threshold: float = 0.5,
                     confidence: float = 0.0, classes: Sequence[Hashable] | None = None) -> Match:
    """Match one view's detections to its ground truth by the rule in this module's docstring."""
    dets = DetectionSet.coerce(detections)
    gt = ground_truth
    n, m = len(dets.labels), len(gt.labels)
    status = np.full(n, UNSCORED, dtype=np.int8)
    gt_index = np.full(n, -1, dtype=np.int64)
    matched = np.zeros(m, dtype=bool)
    vocab = None if classes is None else set(classes)
    iou = box_iou(dets.boxes, gt.boxes)
    same = np.array([[dl == gl for gl in gt.labels] for dl in dets.labels], bool).reshape(n, m)
    order = np.argsort(-dets.scores, kind="stable")
    for d in order:
        if dets.scores[d] < confidence or (vocab is not None and dets.labels[d] not in vocab):
            continue
        ok = same[d] & ~matched & (iou[d] >= iou_threshold)
        choice = -1
        for pool in (ok & ~gt.ignore, ok & gt.ignore):
            if pool.any():
                cand = np.flatnonzero(pool)
                choice = int(cand[np.argmax(iou[d, cand])])  # first of the highest IoU
                break
        if choice < 0:
            status[d] = FALSE
            continue
        matched[choice] = True
        gt_index[d] = choice
        status[d] = IGNORED if gt.ignore[choice] else CORRECT
    return Match(dets, gt, status, gt_index, matched)


# --------------------------------------------------------------------------------------- summary
def _ratio(num: float, den: float) -> float:
    return float(num) / float(den) if den else 0.0


@dataclass(frozen=True)
class Score:
    """Totals over views for one strategy. ``correct_per_class``, ``objects_per_class`` and
    ``false_per_class`` have every vocabulary class as a key, in vocabulary order."""

    correct_per_class: dict[str, int]
    objects_per_class: dict[str, int]
    false_per_class: dict[str, int]
    correct_total: int
    false_total: int
    missed_total: int
    objects_total: int
    recall: float
    precision: float
    f1: float
    map50: float | None
    ap50_per_class: dict[str, float] | None

    def to_dict(self) -> dict[str, Any]:
        return {k: (dict(v) if isinstance(v, dict) else v) for k, v in self.__dict__.items()}


def score_views(detections: Sequence[Any], ground_truths: Sequence[GroundTruth],
                classes: Sequence[str], iou_threshold: float = 0.5, confidence: float = 0.0,
                with_map: bool = True) -> Score:
    """Score the detections of each view (``detections[i]`` against ``ground_truths[i]``) at
    ``confidence``, and, with ``with_map``, COCO mAP@0.5 over all detections."""
    if len(detections) != len(ground_truths):
        raise ValueError(f"{len(detections)} detection sets for {len(ground_truths)} views")
    classes = list(classes)
    correct = dict.fromkeys(classes, 0)
    objects = dict.fromkeys(classes, 0)
    false = dict.fromkeys(classes, 0)
    tp = fp = fn = n_obj = 0
    for dets, gt in zip(detections, ground_truths):
        match = match_detections(dets, gt, iou_threshold, confidence, classes)
        for label, st in zip(match.detections.labels, match.status):
            if st == CORRECT:
                correct[label] += 1
            elif st == FALSE:
                false[label] += 1
        for label, ign in zip(gt.labels, gt.ignore):
            if not ign and label in objects:
                objects[label] += 1
        tp, fp, fn, n_obj = tp + match.tp, fp + match.fp, fn + match.fn, n_obj + match.n_objects
    recall, precision = _ratio(tp, n_obj), _ratio(tp, tp + fp)
    f1 = _ratio(2 * precision * recall, precision + recall)
    map50, per_class = (coco_map50(detections, ground_truths, classes, iou_threshold)
                        if with_map else (None, None))
    return Score(correct, objects, false, tp, fp, fn, n_obj, recall, precision, f1, map50,
                 per_class)


# ------------------------------------------------------------------------------------ COCO mAP
def _eval_class():
    from pycocotools.cocoeval import COCOeval

    class _COCOevalKeepIgnore(COCOeval):
        """COCOeval that honours each annotation's own ``ignore`` flag (stock COCOeval overwrites
        it with ``iscrowd``; crowd IoU is not what we want for ignored objects)."""

        def _prepare(self) -> None:
            super()._prepare()
            for gts in self._gts.values():
                for g in gts:
                    g["ignore"] = int(g["glowsim_ignore"])

    return _COCOevalKeepIgnore


def coco_map50(detections: Sequence[Any], ground_truths: Sequence[GroundTruth],
               classes: Sequence[str], iou_threshold: float = 0.5
               ) -> tuple[float, dict[str, float]]:
    """COCO AP at IoU ``iou_threshold`` through pycocotools: ``(mAP, {class: AP})``.

    Classes without any non-ignored object have no AP (left out of the dict and the mean); with no
    such class at all, mAP is 0.0. Detections outside ``classes`` are left out. pycocotools'
    console output is silenced.
    """
    from pycocotools.coco import COCO

    classes = list(classes)
    cat_id = {name: i + 1 for i, name in enumerate(classes)}
    cats = [{"id": i, "name": name} for name, i in cat_id.items()]
    images = [{"id": i + 1} for i in range(len(ground_truths))]
    gt_anns, dt_anns = [], []
    for img, (dets, gt) in enumerate(zip(detections, ground_truths), start=1):
        for box, label, ign in zip(gt.boxes, gt.labels, gt.ignore):
            if label not in cat_id:
                continue
            w, h = float(box[2] - box[0]), float(box[3] - box[1])
            gt_anns.append({"id": len(gt_anns) + 1, "image_id": img,
                            "category_id": cat_id[label], "bbox": [float(box[0]),
                                                                   float(box[1]), w, h],
                            "area": w * h, "iscrowd": 0, "glowsim_ignore": int(ign)})
        d = DetectionSet.coerce(dets)
        for box, label, score in zip(d.boxes, d.labels, d.scores):
            if label not in cat_id:
                continue
            w, h = float(box[2] - box[0]), float(box[3] - box[1])
            dt_anns.append({"id": len(dt_anns) + 1, "image_id": img,
                            "category_id": cat_id[label], "bbox": [float(box[0]),
                                                                   float(box[1]), w, h],
                            "area": w * h, "iscrowd": 0, "score": float(score)})
    present = sorted({a["category_id"] for a in gt_anns if not a["glowsim_ignore"]})
    if not present:
        return 0.0, {}
    if not dt_anns:
        return 0.0, {classes[c - 1]: 0.0 for c in present}
    with contextlib.redirect_stdout(io.StringIO()):
        coco_gt, coco_dt = COCO(), COCO()
        coco_gt.dataset = {"images": images, "categories": cats, "annotations": gt_anns}
        coco_dt.dataset = {"images": images, "categories": cats, "annotations": dt_anns}
        coco_gt.createIndex()
        coco_dt.createIndex()
        ev = _eval_class()(coco_gt, coco_dt, iouType="bbox")
        ev.params.iouThrs = np.array([float(iou_threshold)])
        ev.params.areaRng = [ev.params.areaRng[0]]       # "all"
        ev.params.areaRngLbl = ["all"]
        ev.params.maxDets = [100]
        ev.evaluate()
        ev.accumulate()
    precision = ev.eval["precision"][0, :, :, 0, 0]      # (recall thresholds, classes)
    per_class: dict[str, float] = {}
    for k, cid in enumerate(ev.params.catIds):
        if cid not in present:
            continue
        p = precision[:, k]
        per_class[classes[cid - 1]] = float(np.mean(p[p > -1])) if np.any(p > -1) else 0.0
    return float(np.mean(list(per_class.values()))), per_class
