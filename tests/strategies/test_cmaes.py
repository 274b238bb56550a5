from __future__ import annotations

import numpy as np
import pytest

from glowsim.rng import generator
from glowsim.strategies.base import minimize
from glowsim.strategies.cmaes import CMAESOptimizer
from glowsim.strategies.registry import make_optimizer


def sphere(x):
    return np.sum((np.atleast_2d(x) - 0.3) ** 2, axis=1)


def corner(x):  # optimum on the boundary of the box
    return np.sum(np.atleast_2d(x), axis=1)


def test_budget_box_and_determinism(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # any stray output file would land here
    state = np.random.get_state()[1].copy()
    runs = []
    for seed in (4, 4, 5):
        opt = make_optimizer("cma", 7, generator(seed), x0=np.full(7, 0.5))
        res = minimize(corner, opt)
        X, F = opt.history()
        assert res.evaluations == 250 == len(F)
        assert np.all((X >= 0) & (X <= 1))
        runs.append(X)
    np.testing.assert_array_equal(runs[0], runs[1])
    assert not np.array_equal(runs[0], runs[2])
    np.testing.assert_array_equal(np.random.get_state()[1], state)  # global state untouched
    assert list(tmp_path.iterdir()) == []


def test_partial_last_generation_and_small_budget():
    opt = CMAESOptimizer(3, generator(0), budget=10, popsize=4)
    sizes = []
    minimize(lambda x: (sizes.append(len(x)), sphere(x))[1], opt)
    assert sizes == [4, 4, 2] and opt.evaluations == 10


def test_optimises_sphere_better_than_random():
    wins = 0
    for seed in range(5):
        res = minimize(sphere, CMAESOptimizer(7, generator(seed)))
        wins += res.f < sphere(generator(100 + seed).random((250, 7))).min()
    assert wins == 5


def test_inf_values_are_tolerated():
    opt = CMAESOptimizer(2, generator(0), budget=30)
    res = minimize(lambda x: np.where(x[:, 0] > 0.5, np.inf, sphere(x)), opt)
    assert np.isfinite(res.f)


def test_argument_checks():
    with pytest.raises(TypeError, match="Generator"):
        CMAESOptimizer(2, 0)
    with pytest.raises(ValueError, match="x0"):
        CMAESOptimizer(2, generator(0), x0=[2.0, 0.0])
    with pytest.raises(ValueError, match="sigma0"):
        CMAESOptimizer(2, generator(0), sigma0=0.0)
