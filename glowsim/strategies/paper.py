"""The paper's four conditions (Table III): ``default``, ``auto``, ``nf`` and ``nf_grad``.

``default`` and ``auto`` choose without evaluating anything; ``nf`` and ``nf_grad`` run the
protocol's optimiser (the authors' GA in the ``paper`` protocol) over the search space, each
evaluation a newly captured frame (``context.capture``), and answer with the optimiser's best
point. A strategy's ``base_options`` are camera switches applied to every frame it takes (the
runner reads them): ``auto`` turns auto-exposure and auto white balance on, and the camera
converges them as the D435 would before the frame is grabbed.

The GA strategies need ``context.perception`` (a ``glowsim.strategies.objectives.Perception``),
which the benchmark runner provides; when the context has a ``report`` method, they hand it the
objective value of every evaluation, in order, as ``trace``.
"""
from __future__ import annotations

from typing import Any, Callable, ClassVar

import numpy as np

from glowsim.strategies.base import Strategy, StrategyContext, StrategyResult, minimize
from glowsim.strategies.objectives import nf_grad_objective, nf_objective
from glowsim.strategies.registry import STRATEGIES, make_optimizer


@STRATEGIES.register()
class DefaultStrategy(Strategy):
    name = "default"
    description = "the D435's default options, auto modes off (no evaluations)"
    base_options: ClassVar[dict[str, Any]] = {}

    @classmethod
    def expected_frames(cls, settings: Any) -> int:
        return 0

    def run(self, context: StrategyContext) -> StrategyResult:
        return StrategyResult(x=np.array(context.defaults, dtype=np.float64), evaluations=0)


@STRATEGIES.register()
class AutoStrategy(Strategy):
    name = "auto"
    description = ("default options with auto-exposure and auto white balance on, converged as "
                   "the camera would (no evaluations)")
    base_options: ClassVar[dict[str, Any]] = {"auto_exposure": True, "auto_white_balance": True}

    @classmethod
    def expected_frames(cls, settings: Any) -> int:
        return 0

    def run(self, context: StrategyContext) -> StrategyResult:
        return StrategyResult(x=np.array(context.defaults, dtype=np.float64), evaluations=0)


def perception_of(context: StrategyContext, name: str) -> Any:
    """``context.perception``, or the error that says who provides it."""
    perception = getattr(context, "perception", None)
    if perception is None:
        raise RuntimeError(f"strategy {name!r} needs context.perception (a detector and a flow); "
                           "the benchmark runner provides it")
    return perception


class OptimizingStrategy(Strategy):
    """Minimise ``objective(perception, frames)`` with the protocol's optimiser; the GA's initial
    population is asked, captured and evaluated as one batch.

    Subclasses change the optimiser (``make_optimizer``) or the per-frame objective
    (``frame_objective``); the ask/capture/tell loop and the trace report are written once, here."""

    base_options: ClassVar[dict[str, Any]] = {}
    objective: ClassVar[Any] = None

    def make_optimizer(self, context: StrategyContext) -> Any:
        settings = context.settings
        return make_optimizer(settings.name, len(context.space.names), context.rng("optimizer"),
                              x0=np.array(context.defaults, dtype=np.float64),
                              **settings.settings())

    def frame_objective(self, context: StrategyContext, perception: Any) -> Callable[[Any], np.ndarray]:
        """Captured frames → values to minimise, one per frame."""
        objective = type(self).objective
        return lambda frames: objective(perception, frames)

    def run(self, context: StrategyContext) -> StrategyResult:
        perception = perception_of(context, self.name)
        opt = self.make_optimizer(context)
        objective = self.frame_objective(context, perception)
        result = minimize(lambda x: objective(context.capture(x)), opt)
        report = getattr(context, "report", None)
        if report is not None:
            report(trace=opt.history()[1].tolist())
        return StrategyResult(x=result.x, evaluations=result.evaluations, objective=result.f)


@STRATEGIES.register()
class NfStrategy(OptimizingStrategy):
    name = "nf"
    description = ("the predecessor method (SCIA 2023): maximise the flow's log p(F(I)) over the "
                   "options with the protocol's optimiser")
    objective = staticmethod(nf_objective)


@STRATEGIES.register()
class NfGradStrategy(OptimizingStrategy):
    name = "nf_grad"
    description = ("the paper's method: minimise the mean |d log p / dI| over the detected boxes "
                   "(whole image if none) with the protocol's optimiser")
    objective = staticmethod(nf_grad_objective)
    frame_cost = 1.5      # the backward pass to the pixels (measured: 45 ms per frame against nf's 29)


#: The paper's four conditions, in Table III order.
PAPER_STRATEGIES: tuple[str, ...] = ("default", "auto", "nf", "nf_grad")
