"""CMA-ES (the ``cma`` package) in the ask/tell interface, bounded to the unit box.

- Bounds: ``cma``'s ``BoundTransform`` on [0, 1]^n, so every asked point is feasible (a clip
  guards against rounding).
- Randomness: every normal draw comes from the ``numpy.random.Generator`` passed in (``cma``'s
  ``randn`` option), never from numpy's global state; ``cma``'s own ``seed`` is disabled. A run is
  therefore a pure function of the generator's seed.
- Budget: exactly ``budget`` evaluations (default 250, the paper's). When the budget left is
  smaller than the population, the last generation is asked in full from ``cma`` but only its
  first ``left`` members are returned; ``cma`` is not told that partial generation (the run ends).
- Answer: the best point evaluated (earliest on ties), the same rule as every optimiser here.
- Quiet: no console output and no ``outcmaes/`` files.
"""
from __future__ import annotations

import warnings

import numpy as np

with warnings.catch_warnings():  # cma warns on import when matplotlib is missing
    warnings.simplefilter("ignore")
    import cma

from glowsim.strategies.base import Optimizer
from glowsim.strategies.registry import OPTIMIZERS

DEFAULT_BUDGET = 250
DEFAULT_SIGMA0 = 0.3  # about a third of the unit range: a broad first search


class CMAESOptimizer(Optimizer):
    """CMA-ES over [0, 1]^dimension (minimisation) with a fixed evaluation budget.

    ``x0``: the initial mean as a unit vector (default the centre); ``sigma0``: the initial step
    size in unit coordinates; ``popsize``: cma's default ``4 + floor(3 ln n)`` when None.
    """

    name = "cma"

    def __init__(self, dimension: int, rng: np.random.Generator, x0: np.ndarray | None = None,
                 budget: int = DEFAULT_BUDGET, sigma0: float = DEFAULT_SIGMA0,
                 popsize: int | None = None) -> None:
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"rng must be a numpy.random.Generator (see glowsim.rng.generator), "
                            f"got {type(rng).__name__}")
        super().__init__(dimension, budget=budget)
        if not 0.0 < float(sigma0) <= 1.0:
            raise ValueError(f"sigma0 must be in (0, 1] (unit coordinates), got {sigma0!r}")
        mean = np.full(self.dimension, 0.5) if x0 is None else np.asarray(x0, float).reshape(-1)
        if mean.shape != (self.dimension,) or not np.all((mean >= 0) & (mean <= 1)):
            raise ValueError(f"x0 must be a unit vector of shape ({self.dimension},), got "
                             f"{np.asarray(x0).tolist()}")
        self._rng = rng

        def randn(*shape: int) -> np.ndarray:
            return rng.standard_normal(shape)

        opts = {
            "bounds": [0.0, 1.0],
            "randn": randn,
            "seed": np.nan,          # "do nothing": never touch np.random's global state
            "verbose": -9,
            "verb_disp": 0,
            "verb_log": 0,
            "verb_filenameprefix": "",
            "maxfevals": np.inf,     # the budget is enforced by the Optimizer base class
            "tolfun": 0.0,           # noisy objectives: do not stop on flat values
            "tolfunhist": 0.0,
            "tolflatfitness": np.inf,
        }
        if popsize is not None:
            if isinstance(popsize, bool) or int(popsize) != popsize or popsize < 2:
                raise ValueError(f"popsize must be an int >= 2, got {popsize!r}")
            opts["popsize"] = int(popsize)
        self.sigma0 = float(sigma0)
        # Clip the start just inside the box: BoundTransform is singular exactly on the bounds.
        start = np.clip(mean, 1e-9, 1.0 - 1e-9)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            self.es = cma.CMAEvolutionStrategy(start.tolist(), self.sigma0, opts)
        self._raw: list[np.ndarray] | None = None

    @property
    def popsize(self) -> int:
        return int(self.es.popsize)

    def _ask(self, max_count: int | None) -> np.ndarray:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            raw = self.es.ask()
        k = len(raw) if max_count is None else min(len(raw), max_count)
        self._raw = raw
        return np.clip(np.asarray(raw[:k], dtype=np.float64), 0.0, 1.0)

    def _tell(self, x: np.ndarray, f: np.ndarray) -> None:
        raw, self._raw = self._raw, None
        if len(x) < len(raw):
            return  # the final, partial generation: the budget is spent
        # cma cannot rank +inf; a failed evaluation ranks below every finite value.
        finite = np.isfinite(f)
        worst = float(np.max(f[finite])) if finite.any() else 0.0
        values = np.where(finite, f, worst + 1.0 + abs(worst)).tolist()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            self.es.tell(raw, values)

    def _finished(self) -> bool:
        return bool(self.es.stop())


@OPTIMIZERS.register("cma", description="CMA-ES (pycma) on the unit box, 250 evaluations, "
                                        "sigma0 0.3, deterministic per seed")
def make_cma(dimension: int, rng: np.random.Generator, x0: np.ndarray | None = None,
             budget: int = DEFAULT_BUDGET, sigma0: float = DEFAULT_SIGMA0,
             popsize: int | None = None) -> CMAESOptimizer:
    """Registry factory: ``x0`` is the initial mean (e.g. the camera defaults)."""
    return CMAESOptimizer(dimension, rng, x0=x0, budget=budget, sigma0=sigma0, popsize=popsize)
