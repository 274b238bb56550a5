"""Gradient descent on the camera options through the differentiable sensor model:
``nf_grad_diff`` and ``nf_diff``.

Each step captures one frame with ``context.capture_float`` (``glowsim.sensor.camera.Camera.
capture_float``: straight-through rounding of the options, of the ADC and of the 8-bit output,
noise reparameterised as fixed standard-normal draws for the frame's seed), evaluates the
objective on it, back-propagates to the options and takes one Adam step. Every step is one
captured frame and one evaluation; there are :data:`DIFF_STEPS` (25, a tenth of the paper's 250)
and never more than the protocol's budget. The options are optimised in unit coordinates of the
protocol's search space, starting from the camera defaults, and projected back into the box
[0, 1]^n after every step (projected Adam). The answer is the evaluated point with the lowest
objective (the earliest on ties), as for every optimiser here.

Objectives, per frame, with the forward values of the benchmark's objectives
(``glowsim.strategies.objectives``) on the same frame:

- ``nf_diff``: ``-log p(F(I))``; its gradient is first order through the detector and the flow.
- ``nf_grad_diff``: the paper's ROI mean of ``|∂ log p(F(I)) / ∂I|`` over the union of the frame's
  detected boxes (the whole image when none). Its gradient w.r.t. the options is *second order*:
  the gradient image is computed with ``torch.autograd.grad(..., create_graph=True)`` and the
  ROI mean of its absolute value is differentiated again, through the flow, the detector and
  the sensor model (a Hessian-vector product of log p with respect to the pixels, then the
  sensor's Jacobian). The boxes (which pixels are averaged) are piecewise constant in the
  options and are treated as fixed within a step; ReLU layers contribute no curvature of their
  own, so the second-order term comes from the flow (tanh scales, the Gaussian base) through
  the detector's Jacobian. No surrogate is used.
"""
from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import torch

from glowsim.perception.gradient import analyse
from glowsim.strategies.base import Strategy, StrategyContext, StrategyResult
from glowsim.strategies.registry import STRATEGIES

#: Adam steps (= captured frames = evaluations) per view: a tenth of the paper's 250.
DIFF_STEPS = 25
#: Adam's learning rate in unit coordinates of the search space.
DIFF_LR = 0.05


def diff_objective(perception: Any, images: torch.Tensor, kind: str) -> torch.Tensor:
    """The objective of float frames ``images`` (B, 3, H, W) in [0, 1], differentiable in them
    (to second order for ``nf_grad``): (B,) values to minimise.

    The same code as the benchmark's objectives: ``nf`` is ``-flow.log_prob(detector.features)``,
    ``nf_grad`` is ``glowsim.perception.gradient.analyse`` with ``create_graph=True`` (its ROI,
    with the graph back to ``images`` kept)."""
    detector, flow = perception.detector, perception.flow
    if kind == "nf":
        with torch.enable_grad():
            return -flow.log_prob(detector.features(images))
    if kind == "nf_grad":
        return analyse(detector, flow, images, mode=perception.mode, create_graph=True).roi
    raise ValueError(f"kind must be 'nf' or 'nf_grad', got {kind!r}")


class GradientDescentStrategy(Strategy):
    """Projected Adam on the unit options through ``context.capture_float``."""

    base_options: ClassVar[dict[str, Any]] = {}
    kind: ClassVar[str] = ""
    frame_cost = 6.0      # a differentiable capture and a second-order backward pass per step, batch 1

    @classmethod
    def expected_frames(cls, settings: Any) -> int:
        return min(DIFF_STEPS, int(getattr(settings, "budget", DIFF_STEPS)))

    def run(self, context: StrategyContext) -> StrategyResult:
        perception = getattr(context, "perception", None)
        capture_float = getattr(context, "capture_float", None)
        if perception is None or capture_float is None:
            raise RuntimeError(f"strategy {self.name!r} needs context.perception and "
                               "context.capture_float (the differentiable capture); the benchmark "
                               "runner provides both")
        steps = min(DIFF_STEPS, int(getattr(context.settings, "budget", DIFF_STEPS)))
        u = torch.tensor(np.asarray(context.defaults, dtype=np.float64)[None, :],
                         dtype=torch.float64, requires_grad=True)
        opt = torch.optim.Adam([u], lr=DIFF_LR)
        best_x, best_f = u.detach().numpy()[0].copy(), np.inf
        trace: list[float] = []
        for _ in range(steps):
            opt.zero_grad()
            frames = capture_float(u)
            f = diff_objective(perception, frames, self.kind)[0]
            value = float(f.detach())
            finite = bool(np.isfinite(value))
            trace.append(value if finite else float("inf"))
            if finite and value < best_f:
                best_f, best_x = value, u.detach().numpy()[0].copy()
            if not finite:
                break          # a failed frame: stop descending, keep the best point found
            f.backward()
            if u.grad is None or not bool(torch.isfinite(u.grad).all()):
                break
            opt.step()
            with torch.no_grad():
                u.clamp_(0.0, 1.0)
        report = getattr(context, "report", None)
        if report is not None:
            report(trace=trace)
        return StrategyResult(x=np.clip(best_x, 0.0, 1.0), evaluations=len(trace),
                              objective=None if not np.isfinite(best_f) else best_f)


@STRATEGIES.register()
class NfGradDiffStrategy(GradientDescentStrategy):
    name = "nf_grad_diff"
    description = ("Adam on the options through the differentiable sensor model (second order "
                   "through the flow-gradient image), nf_grad objective, <= 25 frames")
    kind = "nf_grad"


@STRATEGIES.register()
class NfDiffStrategy(GradientDescentStrategy):
    name = "nf_diff"
    description = ("Adam on the options through the differentiable sensor model, -log p "
                   "objective, <= 25 frames")
    kind = "nf"
