"""Beyond the paper (issue #7): the paper's objective with CMA-ES, and a ground-truth upper bound.

- ``nf_grad_cma``: the ``nf_grad`` objective (mean |∂ log p / ∂I| over the detected boxes) minimised
  with CMA-ES (``glowsim.strategies.cmaes``, pycma) from the camera defaults, at the protocol's
  budget (``population + iterations`` evaluations: 250 in ``paper``, 20 in ``ci``).
- ``oracle``: an upper bound, not a competitor. It maximises the *true* score of each captured
  frame — correct detections against the view's ground truth at the protocol's thresholds, then
  the view's F1, then the mean IoU of the correct detections as tie-breaks — with the protocol's
  optimiser at the protocol's budget. It needs the ground truth, which the runner puts into the
  context (``context.ground_truth``, ``context.scoring``) only for strategies whose class says
  ``uses_ground_truth = True``. Like every strategy it answers options; the runner scores a new
  frame at them (a fresh noise draw), so it bounds what choosing options can give, in expectation.
"""
from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from glowsim.perception.metrics import DetectionSet, GroundTruth, match_detections
from glowsim.strategies.base import StrategyContext
from glowsim.strategies.objectives import finite_or_inf, nf_grad_objective
from glowsim.strategies.paper import OptimizingStrategy
from glowsim.strategies.registry import STRATEGIES, make_optimizer

#: Weights of the oracle's tie-breaks: below one correct detection, F1 first, then mean IoU.
ORACLE_F1_WEIGHT = 0.5
ORACLE_IOU_WEIGHT = 0.01


@STRATEGIES.register()
class NfGradCmaStrategy(OptimizingStrategy):
    name = "nf_grad_cma"
    description = ("the paper's nf_grad objective minimised with CMA-ES (pycma) from the defaults, "
                   "at the protocol's budget")
    objective = staticmethod(nf_grad_objective)
    optimizer_name: ClassVar[str] = "cma"
    frame_cost = 1.5      # nf_grad's objective

    def make_optimizer(self, context: StrategyContext) -> Any:
        return make_optimizer(self.optimizer_name, len(context.space.names),
                              context.rng("optimizer"),
                              x0=np.array(context.defaults, dtype=np.float64),
                              budget=int(context.settings.budget))


def true_score(detections: Any, ground_truth: GroundTruth, classes: tuple[str, ...], iou: float,
               confidence: float) -> tuple[int, float, float]:
    """(correct, F1, mean IoU of the correct detections) of one frame's detections, by the
    matching rule the benchmark scores with (``glowsim.perception.metrics.match_detections``)."""
    m = match_detections(DetectionSet.named(detections, classes), ground_truth, iou, confidence,
                         classes)
    ious = m.correct_ious()
    return m.tp, m.prf1()[2], float(np.mean(ious)) if len(ious) else 0.0


def oracle_objective(perception, frames, ground_truth, iou: float, confidence: float
                     ) -> np.ndarray:
    """Per frame ``-(correct + 0.5 F1 + 0.01 mean IoU)``: correct detections first (the tie-breaks
    together stay below one), to minimise."""
    dets = perception.detect_for_scoring(frames)
    out = []
    for d in dets:
        tp, f1, miou = true_score(d, ground_truth, perception.classes, iou, confidence)
        out.append(-(tp + ORACLE_F1_WEIGHT * f1 + ORACLE_IOU_WEIGHT * miou))
    return finite_or_inf(out)


@STRATEGIES.register()
class OracleStrategy(OptimizingStrategy):
    name = "oracle"
    description = ("UPPER BOUND, uses the ground truth: maximise the correct detections (then F1, "
                   "mean IoU) with the protocol's optimiser and budget")
    uses_ground_truth = True

    def frame_objective(self, context: StrategyContext, perception: Any):
        gt = getattr(context, "ground_truth", None)
        scoring = getattr(context, "scoring", None)
        if gt is None or scoring is None:
            raise RuntimeError("strategy 'oracle' needs context.ground_truth and context.scoring; "
                               "the benchmark runner gives them to strategies with "
                               "uses_ground_truth = True")
        iou, confidence = float(scoring.iou), float(scoring.confidence)
        return lambda frames: oracle_objective(perception, frames, gt, iou, confidence)
