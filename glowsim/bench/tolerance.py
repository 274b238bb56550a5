"""Cross-platform comparison of a run with a golden result made on another CPU.

Where the platform differs (glowsim.bench.platform), bits cannot be expected to match: Dr.Jit's
LLVM back end renders other bits at another vector width and ATen / oneDNN dispatch to other
kernels. What must still hold, and is compared here (docs/reproducibility.md has the
measurements these bounds come from):

- correct counts and chosen options: exactly;
- each final frame: every pixel within ``frame_max`` code values of the golden's, and the mean
  absolute difference within ``frame_mean``;
- each render: the mean radiance of every channel within ``render_rel`` (relative);
- each objective value (the final log-likelihood and ROI gradient, every value in the optimiser's
  trace): within ``objective_rel`` (relative, against ``max(|a|, |b|, objective_floor)``).

A near-tie. The GA and CMA-ES decide by the *order* of objective values only (argmin / argmax /
ranks). If two values the optimiser compared are within the objective bound of each other, the
platform's last bits can swap their order, and from there the search goes another way. An item
whose options or count differ is accepted as a near-tie flip only when the two traces agree
within the bound up to the first evaluation where they part, and before it the order of some pair
of values differs between the two traces while both pairs are within the bound: then the
platform's rounding, not the code, chose the other branch. Such an item is reported on its own
line; its options, count and frame are not compared, and the strategy's total is compared without
it. Any other difference fails.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np


@dataclass(frozen=True)
class Tolerances:
    """Bounds of the cross-platform mode (see the module docstring)."""

    frame_max: int = 16
    frame_mean: float = 0.05
    render_rel: float = 1e-4
    objective_rel: float = 0.05
    objective_floor: float = 1e-3

    def describe(self) -> str:
        return (f"counts and options exact; frames within {self.frame_max} code values per pixel "
                f"and {self.frame_mean} mean per frame; renders' mean radiance within "
                f"{self.render_rel:g} and objective values within {self.objective_rel:g} "
                "(relative)")


TOLERANCES = Tolerances()


def relative_difference(a: float | None, b: float | None, floor: float = 0.0) -> float:
    """|a − b| / max(|a|, |b|, floor); 0 when both are equal (None, NaN and inf included)."""
    if a == b or (a is None and b is None):
        return 0.0
    if a is None or b is None:
        return float("inf")
    a, b = float(a), float(b)
    if np.isnan(a) and np.isnan(b):
        return 0.0
    den = max(abs(a), abs(b), floor)
    return abs(a - b) / den if den > 0 else 0.0


def frame_difference(a: np.ndarray, b: np.ndarray) -> dict[str, float]:
    """Per-frame difference of two 8-bit images: ``max`` and ``mean`` absolute difference in code
    values and the fraction of values ``changed`` (``inf`` everywhere when the shapes differ)."""
    if a.shape != b.shape:
        return {"max": float("inf"), "mean": float("inf"), "changed": 1.0}
    d = np.abs(a.astype(np.int16) - b.astype(np.int16))
    return {"max": int(d.max(initial=0)), "mean": float(d.mean()) if d.size else 0.0,
            "changed": float(np.count_nonzero(d)) / max(1, d.size)}


def near_tie(old: Sequence[float], new: Sequence[float], tol: Tolerances = TOLERANCES
             ) -> tuple[int, int, int] | None:
    """``(k, i, j)`` when two optimiser traces part at evaluation ``k`` because of a near-tie:
    values agree within the bound before ``k``, and the pair ``(i, j)`` (``i < j < k``) is
    ordered one way in ``old`` and the other way (or tied) in ``new`` while within the bound in
    both (k: the traces' length when they never part by more than the bound); None when no
    pair swaps order."""
    rel = lambda x, y: relative_difference(x, y, tol.objective_floor)  # noqa: E731
    k = next((t for t, (x, y) in enumerate(zip(old, new)) if rel(x, y) > tol.objective_rel),
             min(len(old), len(new)))
    for j in range(k):
        for i in range(j):
            so, sn = np.sign(old[i] - old[j]), np.sign(new[i] - new[j])
            if so != sn and rel(old[i], old[j]) <= 2 * tol.objective_rel \
                    and rel(new[i], new[j]) <= 2 * tol.objective_rel:
                return k, i, j
    return None


def short(value: Any) -> str:
    """A value in a difference line: a 64-character hash cut to 12, a number as it is, anything
    else as JSON."""
    if isinstance(value, str) and len(value) == 64:
        return value[:12] + "…"
    return json.dumps(value) if not isinstance(value, (int, float)) or isinstance(value, bool) \
        else str(value)


def choice_differences(where: str, x: dict[str, Any], y: dict[str, Any]) -> list[str]:
    """One line per chosen option and per correct count that differ between two view records;
    compared exactly in both modes."""
    lines = [f"{where}: option {opt} {short(x['options'].get(opt))} → "
             f"{short(y['options'].get(opt))}"
             for opt in {**x["options"], **y["options"]}
             if x["options"].get(opt) != y["options"].get(opt)]
    if x.get("correct") != y.get("correct"):
        lines.append(f"{where}: correct {x.get('correct')} → {y.get('correct')}")
    return lines


FrameReader = Callable[[str, str], "np.ndarray | None"]


def _view_lines(name: str, view: str, x: dict[str, Any], y: dict[str, Any],
                old_frame: FrameReader, new_frame: FrameReader, tol: Tolerances
                ) -> tuple[list[str], str | None]:
    """(failures, near-tie note) of one item."""
    where = f"view {int(view)}, {name}"
    fails: list[str] = []
    tx, ty = list(x.get("trace") or []), list(y.get("trace") or [])
    if x["options"] != y["options"] or x.get("correct") != y.get("correct"):
        tie = near_tie(tx, ty, tol)
        if tie is not None:
            k, i, j = tie
            return [], (f"{where}: near-tie at evaluation {k}: evaluations {i} and {j} "
                        f"({tx[i]:.6g}, {tx[j]:.6g} in the golden; {ty[i]:.6g}, {ty[j]:.6g} now) "
                        "swap order within the bound, so the search took the other branch; "
                        "options, count and frame of this item not compared")
        return choice_differences(where, x, y), None
    if len(tx) != len(ty):
        fails.append(f"{where}: {len(tx)} objective values in the golden, {len(ty)} now")
    worst = max((relative_difference(a, b, tol.objective_floor) for a, b in zip(tx, ty)),
                default=0.0)
    for key in sorted(set(x.get("final") or {}) | set(y.get("final") or {})):
        worst = max(worst, relative_difference((x.get("final") or {}).get(key),
                                               (y.get("final") or {}).get(key),
                                               tol.objective_floor))
    if worst > tol.objective_rel:
        fails.append(f"{where}: objective values differ by {worst:.3g} (relative), bound "
                     f"{tol.objective_rel:g}")
    a, b = old_frame(name, view), new_frame(name, view)
    if a is None or b is None:
        fails.append(f"{where}: final frame missing {'in the golden' if a is None else 'now'}")
    else:
        d = frame_difference(a, b)
        if d["max"] > tol.frame_max or d["mean"] > tol.frame_mean:
            fails.append(f"{where}: final frame differs by up to {d['max']} code values, "
                         f"{d['mean']:.3f} on average (bounds {tol.frame_max} and "
                         f"{tol.frame_mean})")
    return fails, None


def cross_platform_differences(old: dict[str, Any], new: dict[str, Any], old_frame: FrameReader,
                               new_frame: FrameReader, tol: Tolerances = TOLERANCES
                               ) -> tuple[list[str], list[str]]:
    """(failures, near-tie notes) between a golden dict and a run's, within ``tol``.
    ``old_frame(strategy, view)`` / ``new_frame(...)`` read the final frames (None: missing)."""
    fails: list[str] = []
    notes: list[str] = []
    for key, what in (("protocol_fingerprint", "protocol"), ("scene_hash", "scene")):
        if old.get(key) != new.get(key):
            fails.append(f"{what} changed: {old.get(key)} → {new.get(key)}")
    ro, rn = old.get("renders") or {}, new.get("renders") or {}
    for view in sorted(set(ro) & set(rn), key=int):
        ma, mb = ro[view].get("mean_rgb") or [], rn[view].get("mean_rgb") or []
        worst = max((relative_difference(a, b) for a, b in zip(ma, mb)), default=0.0)
        if len(ma) != len(mb) or worst > tol.render_rel:
            fails.append(f"render of view {int(view)}: mean radiance differs by {worst:.3g} "
                         f"(relative), bound {tol.render_rel:g}")
    so, sn = old.get("strategies", {}), new.get("strategies", {})
    for name in sorted(set(so) ^ set(sn)):
        fails.append(f"{name}: {'in the golden file, not run now' if name in so else 'run now, not in the golden file'}")
    for name in [s for s in sn if s in so]:
        a, b = so[name], sn[name]
        if a.get("evaluations") != b.get("evaluations"):
            fails.append(f"{name}: evaluations {a.get('evaluations')} → {b.get('evaluations')}")
        va, vb = a.get("views", {}), b.get("views", {})
        tied: list[str] = []
        for view in sorted(set(va) | set(vb), key=int):
            if view not in va or view not in vb:
                fails.append(f"view {int(view)}, {name}: "
                             f"{'missing now' if view not in vb else 'new view'}")
                continue
            f, note = _view_lines(name, view, va[view], vb[view], old_frame, new_frame, tol)
            fails += f
            if note:
                notes.append(note)
                tied.append(view)
        ta = a.get("correct_total", 0) - sum(va[v].get("correct", 0) for v in tied)
        tb = b.get("correct_total", 0) - sum(vb[v].get("correct", 0) for v in tied)
        if ta != tb:
            fails.append(f"{name}: correct total {ta} → {tb}"
                         + (f" (without the {len(tied)} near-tie item(s))" if tied else ""))
        if not tied:
            ca, cb = a.get("correct_per_class", {}), b.get("correct_per_class", {})
            for cls in [c for c in {**ca, **cb}]:
                if ca.get(cls) != cb.get(cls):
                    fails.append(f"{name}: correct {cls} {ca.get(cls)} → {cb.get(cls)}")
    return fails, notes
