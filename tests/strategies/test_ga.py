"""The GA against a literal re-implementation of the authors' routine (realsense_skills.py,
nvp_optimize.run), step by step on fixed seeds, and against random search on a known function."""
from __future__ import annotations

import numpy as np
import pytest

from glowsim.rng import generator
from glowsim.strategies.base import minimize
from glowsim.strategies.ga import GeneticOptimizer, make_ga
from glowsim.strategies.registry import OPTIMIZERS, make_optimizer


def authors_ga(score_fn, n_vars, rng, default, population_size=50, n_iterations=200,
               mutation_rate=0.2):
    """The authors' loop as written, in their maximisation form over the unit box, with their
    np.random calls replaced one for one by the same calls on ``rng``. Returns the trace of
    (population, scores) after each step and the final answer."""
    lo, hi = np.zeros(n_vars), np.ones(n_vars)
    pop = lo + (hi - lo) * rng.random((population_size, n_vars))
    scores = np.zeros(population_size)
    pop[0, :] = default
    for i in range(population_size):
        scores[i] = score_fn(pop[i])
    trace = [(pop.copy(), scores.copy())]
    indices = np.arange(n_vars)
    for _ in range(n_iterations):
        worst = np.argmin(scores)
        best = np.argmax(scores)
        pop[worst, :] = pop[best, :]
        n_mut = max(1, np.sum(rng.random(n_vars) < mutation_rate))
        mut_indices = rng.choice(indices, n_mut, replace=False)
        for i in mut_indices:
            pop[worst, i] = lo[i] + (hi[i] - lo[i]) * rng.random()
        scores[worst] = score_fn(pop[worst])
        trace.append((pop.copy(), scores.copy()))
    best_i = np.argmax(scores)
    return trace, pop[best_i].copy(), scores[best_i]


def sphere(x):
    x = np.atleast_2d(x)
    return np.sum((x - 0.3) ** 2, axis=1)


def quantised_sphere(x):
    # Many exact ties: exercises the tie rules.
    return np.round(sphere(x) * 4.0) / 4.0


@pytest.mark.parametrize("seed", [0, 1, 7])
@pytest.mark.parametrize("objective", [sphere, quantised_sphere])
@pytest.mark.parametrize("n", [7, 9])
def test_reproduces_authors_update_rule_step_by_step(seed, objective, n):
    default = np.linspace(0.1, 0.9, n)
    trace, ref_x, ref_score = authors_ga(lambda v: -objective(v)[0], n, generator(seed), default,
                                         population_size=12, n_iterations=60)
    opt = GeneticOptimizer(n, generator(seed), defaults=default, population=12, iterations=60)
    x = opt.ask()
    assert x.shape == (12, n)
    opt.tell(x, objective(x))
    np.testing.assert_array_equal(opt.pop, trace[0][0])
    np.testing.assert_array_equal(-opt.scores, trace[0][1])
    for step in range(1, 61):
        x = opt.ask()
        assert x.shape == (1, n)
        opt.tell(x, objective(x))
        np.testing.assert_array_equal(opt.pop, trace[step][0])
        np.testing.assert_array_equal(-opt.scores, trace[step][1])
    assert opt.done and opt.evaluations == 72
    best_x, best_f = opt.best()
    np.testing.assert_array_equal(best_x, ref_x)
    assert best_f == -ref_score


def test_paper_settings_give_250_evaluations_and_member0_is_default():
    default = np.full(7, 0.25)
    opt = make_optimizer("ga", 7, generator(3), x0=default)
    asked = []
    result = minimize(lambda x: (asked.append(x.shape[0]), sphere(x))[1], opt)
    assert result.evaluations == 250 == opt.evaluations
    assert asked[0] == 50 and asked[1:] == [1] * 200
    X, F = opt.history()
    np.testing.assert_array_equal(X[0], default)
    assert X.shape == (250, 7) and np.all((X >= 0) & (X <= 1))


def test_all_equal_values_mutate_member_zero_like_the_original():
    opt = GeneticOptimizer(3, generator(0), defaults=np.zeros(3), population=4, iterations=1)
    x = opt.ask()
    opt.tell(x, np.ones(4))
    assert opt.worst_index() == 0 and opt.best_index() == 0
    child = opt.ask()
    opt.tell(child, [1.0])
    np.testing.assert_array_equal(opt.pop[0], child[0])
    assert np.sum(child[0] != 0.0) >= 1  # at least one option redrawn


def test_ties_lowest_index_for_worst_and_best():
    opt = GeneticOptimizer(2, generator(0), population=5, iterations=1)
    x = opt.ask()
    opt.tell(x, [3.0, 1.0, 5.0, 1.0, 5.0])
    assert opt.best_index() == 1 and opt.worst_index() == 2


def test_beats_random_search_at_equal_budget():
    wins = 0
    for seed in range(10):
        res = minimize(sphere, GeneticOptimizer(7, generator(seed), defaults=np.full(7, 0.5)))
        rand = sphere(generator(1000 + seed).random((250, 7))).min()
        wins += res.f < rand
    assert wins >= 9


def test_deterministic_per_seed_and_seed_matters():
    a = minimize(sphere, make_ga(7, generator(5), population=10, iterations=20))
    b = minimize(sphere, make_ga(7, generator(5), population=10, iterations=20))
    c = minimize(sphere, make_ga(7, generator(6), population=10, iterations=20))
    np.testing.assert_array_equal(a.x, b.x)
    assert not np.array_equal(a.x, c.x)


def test_registered_and_argument_checks():
    assert "ga" in OPTIMIZERS.names()
    with pytest.raises(TypeError, match="Generator"):
        GeneticOptimizer(3, np.random.RandomState(0))
    with pytest.raises(ValueError, match="unit box"):
        GeneticOptimizer(3, generator(0), defaults=[0.5, 2.0, 0.5])
    with pytest.raises(ValueError, match="shape"):
        GeneticOptimizer(3, generator(0), defaults=[0.5, 0.5])
    with pytest.raises(ValueError, match="population"):
        GeneticOptimizer(3, generator(0), population=1)
    with pytest.raises(ValueError, match="mutation_prob"):
        GeneticOptimizer(3, generator(0), mutation_prob=1.5)
