"""The ask/tell contract the base class enforces, and the one minimize loop."""
from __future__ import annotations

import numpy as np
import pytest

from glowsim.rng import generator
from glowsim.strategies.base import Optimizer, Strategy, StrategyResult, minimize


class RandomSearch(Optimizer):
    """Batches of 4 uniform points."""

    name = "random_test"

    def __init__(self, dimension, rng, budget):
        super().__init__(dimension, budget)
        self.rng = rng

    def _ask(self, max_count):
        return self.rng.random((min(4, max_count), self.dimension))

    def _tell(self, x, f):
        pass


class OutOfBox(RandomSearch):
    def _ask(self, max_count):
        return np.full((1, self.dimension), 1.5)


def test_budget_respected_exactly_with_partial_last_batch():
    opt = RandomSearch(3, generator(0), budget=10)
    sizes = []
    res = minimize(lambda x: (sizes.append(len(x)), np.sum(x, axis=1))[1], opt)
    assert sizes == [4, 4, 2] and res.evaluations == 10 and opt.done
    X, F = opt.history()
    assert X.shape == (10, 3)
    i = int(np.argmin(F))
    np.testing.assert_array_equal(res.x, X[i])
    assert res.f == F[i]


def test_best_is_earliest_on_ties():
    opt = RandomSearch(2, generator(0), budget=8)
    minimize(lambda x: np.zeros(len(x)), opt)
    X, _ = opt.history()
    np.testing.assert_array_equal(opt.best()[0], X[0])


def test_order_and_shape_errors():
    opt = RandomSearch(2, generator(0), budget=8)
    with pytest.raises(RuntimeError, match="without a pending"):
        opt.tell(np.zeros((1, 2)), [0.0])
    x = opt.ask()
    with pytest.raises(RuntimeError, match="twice"):
        opt.ask()
    with pytest.raises(ValueError, match="differ"):
        opt.tell(x + 0.01, np.zeros(len(x)))
    with pytest.raises(ValueError, match="one value per candidate"):
        opt.tell(x, [0.0])
    with pytest.raises(ValueError, match="NaN"):
        opt.tell(x, [np.nan] * len(x))
    opt.tell(x, [np.inf] * len(x))  # a failed evaluation is allowed
    assert opt.evaluations == 4
    with pytest.raises(ValueError):
        x[0, 0] = 0.5  # asked arrays are read-only


def test_out_of_box_candidates_are_refused():
    with pytest.raises(RuntimeError, match=r"outside \[0, 1\]"):
        OutOfBox(2, generator(0), budget=3).ask()


def test_done_optimizer_refuses_ask_and_unbounded_minimize_refused():
    opt = RandomSearch(2, generator(0), budget=4)
    minimize(lambda x: np.zeros(len(x)), opt)
    with pytest.raises(RuntimeError, match="done"):
        opt.ask()
    with pytest.raises(ValueError, match="never end"):
        minimize(lambda x: np.zeros(len(x)), RandomSearch(2, generator(0), budget=None))


def test_callback_sees_each_batch():
    seen = []
    minimize(lambda x: np.sum(x, 1), RandomSearch(2, generator(0), budget=6),
             callback=lambda o, x, f: seen.append((o.evaluations, len(f))))
    assert seen == [(4, 4), (6, 2)]


def test_strategy_interface_is_abstract_and_small():
    with pytest.raises(TypeError):
        Strategy()

    class Fixed(Strategy):
        name = "fixed_test"
        description = "the defaults"

        def run(self, context):
            return StrategyResult(x=np.asarray(context.defaults), evaluations=0)

    class Ctx:
        defaults = np.full(3, 0.5)

    res = Fixed().run(Ctx())
    assert res.evaluations == 0 and res.detections is None
