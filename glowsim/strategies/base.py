"""The optimiser and strategy interfaces.

Optimisers speak ask/tell, as in pycma and nevergrad, over the unit box [0, 1]^n (the search space
maps unit coordinates to camera options, see ``glowsim.sensor.params.SearchSpace``). One round is::

    x = opt.ask()          # (k, n) candidates, k >= 1 (the GA's first ask is its whole population)
    f = objective(x)       # (k,) values to MINIMISE
    opt.tell(x, f)

and the loop is written once, in :func:`minimize`. A subclass implements ``_ask``, ``_tell`` and,
when its answer is not simply the best point evaluated, ``best``. The base class checks shapes,
the box and the ask/tell order, counts evaluations, keeps the history and enforces the budget.

A strategy chooses camera options for one view. It gets a small context from the runner (the
search space, the camera's defaults, a seeded generator, and callables that capture frames and
detect objects) and returns a :class:`StrategyResult`.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, Callable, ClassVar, Protocol, Sequence, runtime_checkable

import numpy as np

ObjectiveBatch = Callable[[np.ndarray], "np.ndarray | Sequence[float]"]

_BOX_TOL = 1e-12


class Optimizer(ABC):
    """An ask/tell minimiser over the unit box [0, 1]^dimension.

    ``budget`` (evaluations) is optional; when given, ``ask`` never returns more candidates than
    the budget has left and ``done`` turns true when it is spent. Subclasses may end earlier by
    overriding ``_finished``.
    """

    #: Registry name of the optimiser; set by subclasses.
    name: ClassVar[str] = ""

    def __init__(self, dimension: int, budget: int | None = None) -> None:
        if isinstance(dimension, bool) or int(dimension) != dimension or dimension < 1:
            raise ValueError(f"dimension must be an int >= 1, got {dimension!r}")
        if budget is not None and (isinstance(budget, bool) or int(budget) != budget
                                   or budget < 1):
            raise ValueError(f"budget must be an int >= 1 or None, got {budget!r}")
        self._n = int(dimension)
        self._budget = None if budget is None else int(budget)
        self._pending: np.ndarray | None = None
        self._xs: list[np.ndarray] = []
        self._fs: list[np.ndarray] = []
        self._evaluations = 0
        self._best_x: np.ndarray | None = None
        self._best_f = np.inf

    # ---------------------------------------------------------------- to implement in subclasses
    @abstractmethod
    def _ask(self, max_count: int | None) -> np.ndarray:
        """Return (k, n) candidates in [0, 1]; k <= max_count when max_count is not None."""

    @abstractmethod
    def _tell(self, x: np.ndarray, f: np.ndarray) -> None:
        """Take the values ``f`` (k,) of the candidates ``x`` (k, n) last asked."""

    def _finished(self) -> bool:
        """True when the method itself has ended (besides the budget)."""
        return False

    # ------------------------------------------------------------------------------- public API
    @property
    def dimension(self) -> int:
        return self._n

    @property
    def budget(self) -> int | None:
        return self._budget

    @property
    def evaluations(self) -> int:
        """How many candidates have been told so far."""
        return self._evaluations

    @property
    def done(self) -> bool:
        if self._budget is not None and self._evaluations >= self._budget:
            return True
        return self._finished()

    def ask(self) -> np.ndarray:
        """The next candidates, a (k, n) float64 array in [0, 1]; tell their values before asking
        again."""
        if self._pending is not None:
            raise RuntimeError(f"{type(self).__name__}.ask() called twice; tell() the values of "
                               "the last candidates first")
        if self.done:
            raise RuntimeError(f"{type(self).__name__} is done ({self._evaluations} evaluations); "
                               "read best() instead of asking")
        left = None if self._budget is None else self._budget - self._evaluations
        x = np.array(self._ask(left), dtype=np.float64)
        if x.ndim != 2 or x.shape[1] != self._n or x.shape[0] < 1:
            raise RuntimeError(f"{type(self).__name__}._ask returned shape {x.shape}, expected "
                               f"(k, {self._n}) with k >= 1")
        if left is not None and x.shape[0] > left:
            raise RuntimeError(f"{type(self).__name__}._ask returned {x.shape[0]} candidates, "
                               f"only {left} evaluations are left")
        if not np.all(np.isfinite(x)) or x.min() < -_BOX_TOL or x.max() > 1 + _BOX_TOL:
            raise RuntimeError(f"{type(self).__name__}._ask returned points outside [0, 1]^n")
        x = np.clip(x, 0.0, 1.0)
        x.setflags(write=False)
        self._pending = x
        return x

    def tell(self, x: np.ndarray, f: np.ndarray | Sequence[float]) -> None:
        """Report ``f`` (k,), the values to minimise, of the candidates ``x`` (k, n) just asked.

        ``+inf`` is allowed (a failed evaluation); NaN is refused.
        """
        if self._pending is None:
            raise RuntimeError(f"{type(self).__name__}.tell() without a pending ask()")
        x = np.asarray(x, dtype=np.float64)
        if x.shape != self._pending.shape or not np.array_equal(x, self._pending):
            raise ValueError(f"{type(self).__name__}.tell() got candidates that differ from the "
                             "ones last asked; tell the asked array unchanged")
        f = np.asarray(f, dtype=np.float64).reshape(-1)
        if f.shape != (x.shape[0],):
            raise ValueError(f"tell() needs one value per candidate: {x.shape[0]} candidates, "
                             f"{f.size} values")
        if np.any(np.isnan(f)):
            raise ValueError("tell() got NaN values; return +inf for a failed evaluation")
        x = self._pending.copy()
        self._pending = None
        self._xs.append(x)
        self._fs.append(f.copy())
        self._evaluations += x.shape[0]
        i = int(np.argmin(f))  # first minimum: earlier candidates win ties
        if f[i] < self._best_f or self._best_x is None:
            self._best_f, self._best_x = float(f[i]), x[i].copy()
        self._tell(x, f)

    def best(self) -> tuple[np.ndarray, float]:
        """The recommendation ``(x (n,), f)``; by default the best point evaluated, the earliest
        one on equal values."""
        if self._best_x is None:
            raise RuntimeError(f"{type(self).__name__}.best() before any tell()")
        return self._best_x.copy(), self._best_f

    def history(self) -> tuple[np.ndarray, np.ndarray]:
        """All evaluated candidates and their values in evaluation order: (E, n) and (E,)."""
        if not self._xs:
            return np.zeros((0, self._n)), np.zeros(0)
        return np.concatenate(self._xs), np.concatenate(self._fs)


@dataclass(frozen=True)
class OptimizeResult:
    """What :func:`minimize` returns: the recommendation, its value and the evaluations used."""

    x: np.ndarray
    f: float
    evaluations: int


def minimize(objective_batch: ObjectiveBatch, optimizer: Optimizer,
             callback: Callable[[Optimizer, np.ndarray, np.ndarray], None] | None = None
             ) -> OptimizeResult:
    """Run ``optimizer`` to completion on ``objective_batch``, a function from (k, n) unit points
    to (k,) values to minimise. ``callback(optimizer, x, f)`` is called after each tell.

    The optimiser must have a budget or end by itself.
    """
    if optimizer.budget is None and type(optimizer)._finished is Optimizer._finished:
        raise ValueError(f"minimize() would never end: {type(optimizer).__name__} has no budget "
                         "and no end of its own; give it a budget")
    while not optimizer.done:
        x = optimizer.ask()
        f = objective_batch(x)
        optimizer.tell(x, f)
        if callback is not None:
            callback(optimizer, x, np.asarray(f, dtype=np.float64).reshape(-1))
    x, f = optimizer.best()
    return OptimizeResult(x=x, f=f, evaluations=optimizer.evaluations)


# ------------------------------------------------------------------------------------ strategies
@runtime_checkable
class SearchSpaceLike(Protocol):
    """What a strategy needs of ``glowsim.sensor.params.SearchSpace``."""

    names: Sequence[str]
    lo: np.ndarray
    hi: np.ndarray

    def to_unit(self, values: np.ndarray) -> np.ndarray: ...

    def from_unit(self, unit: np.ndarray) -> np.ndarray: ...


class StrategyContext(Protocol):
    """What the runner gives a strategy for one view. Kept small on purpose.

    - ``space``: the protocol's search space; candidates are unit vectors over ``space.names``.
    - ``defaults``: the camera's default options as a unit vector (n,).
    - ``settings``: the protocol's optimiser settings (population, iterations, mutation_prob, ...).
    - ``rng(*path)``: a numpy Generator derived from the protocol's root seed, this view, this
      strategy and ``path``; the same path always gives the same stream.
    - ``capture(x)``: (k, n) unit candidates -> k newly captured frames, each with a fresh noise
      seed from the run's deterministic stream; every frame counts as one evaluation.
    - ``detect(frames)``: one detection set per frame.
    - ``frames``: how many frames ``capture`` has produced so far for this (view, strategy).
    """

    space: SearchSpaceLike
    defaults: np.ndarray
    settings: Any

    def rng(self, *path: str | int) -> np.random.Generator: ...

    def capture(self, x: np.ndarray) -> Sequence[Any]: ...

    def detect(self, frames: Sequence[Any]) -> Sequence[Any]: ...

    @property
    def frames(self) -> int: ...


@dataclass(frozen=True)
class StrategyResult:
    """A strategy's answer for one view.

    ``x``: the chosen options as a unit vector (n,). ``evaluations``: the frames the strategy
    captured while choosing (the final frame the runner captures to score is not included).
    ``objective``: the strategy's own value at ``x``, when it has one. ``detections``: only for
    strategies whose answer is detections rather than one setting (e.g. fused over several
    frames); ``None`` means the runner captures one frame at ``x`` and detects on it.
    """

    x: np.ndarray
    evaluations: int
    objective: float | None = None
    detections: Any = None
    notes: tuple[str, ...] = field(default=())


class Strategy(ABC):
    """A registered way of choosing camera options for a view.

    Subclasses set ``name`` (lower case, used on the command line) and ``description`` (one line,
    shown by ``glowsim strategies``), and implement ``run``. A strategy must be deterministic given
    its context: draw randomness only from ``context.rng(...)``.
    """

    name: ClassVar[str] = ""
    description: ClassVar[str] = ""
    #: True for upper bounds that use the ground truth (shown as such, never as a competitor).
    uses_ground_truth: ClassVar[bool] = False
    #: The compute of one of its evaluations relative to a capture and one forward pass of the
    #: detector and the flow (`nf`'s): a scheduling hint only, with `expected_frames`.
    frame_cost: ClassVar[float] = 1.0

    @abstractmethod
    def run(self, context: StrategyContext) -> StrategyResult:
        """Choose the options for the view behind ``context``."""

    @classmethod
    def weights_identity(cls) -> dict[str, str]:
        """The digests of the weights the strategy loads beyond the detector and the flow (the
        runner's components), by key, e.g. ``{"policy_sha256": ...}``: part of a run's identity,
        so a results folder never mixes items made with two versions of them. Default: none."""
        return {}

    @classmethod
    def expected_frames(cls, settings: Any) -> int:
        """About how many frames the strategy evaluates per view under the protocol's optimiser
        ``settings``: a scheduling hint only (the runner starts its costliest groups first), never
        a limit and never part of a result. Default: the protocol's budget."""
        return int(getattr(settings, "budget", 1))
