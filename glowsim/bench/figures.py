"""Figures of a run, from results.json and the images it names (``glowsim.perception.figures``:
Pillow image grids, matplotlib plots):

- ``figures/fig4_view_XXX.png``: one view under every strategy (the paper's Fig. 4), in a grid of
  a few columns: the final captured frame with the scored detections (green correct, red false,
  yellow matched to an ignored object) and the ground truth (thin white), a legend of the colours
  above, each panel's strategy and counts under it.
- ``figures/gradients_view_XXX.png``: the gradient images |∂ log p / ∂I| of those frames in the
  same grid, on one common linear colour scale (0 to the 99.5th percentile over the panels) shown
  by a colour bar, with each frame's ROI mean.
- ``figures/correct_per_class.png``: correct detections per class and strategy (bars), beside
  the objects of each class in the views.
- ``figures/options.png``: the options each strategy chose, one plot per option in its unit: every
  view's value and the median, over the protocol's search range.

The view shown is the one where the strategies' correct counts differ most (ties: more correct
detections in all, then the lowest index), unless one is asked for.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import numpy as np

from glowsim.bench.results import upper_bounds
from glowsim.errors import UserError
from glowsim.perception.figures import (GRADIENT_LABEL, LABEL_SIZE, PAD, colour_bar, colourise,
                                        font, grid_shape, image_grid, legend_strip, new_plot,
                                        panel_width, plot_image, save_image)

_COLOURS = {"correct": (40, 220, 60), "false": (235, 40, 40), "ignored": (240, 200, 30)}
_GROUND_TRUTH = (255, 255, 255)
_LEGEND = (("ground truth", _GROUND_TRUTH), ("correct detection", _COLOURS["correct"]),
           ("false detection", _COLOURS["false"]),
           ("matched an ignored (too occluded) object", _COLOURS["ignored"]))
#: The figures written for every run besides the view's two.
PER_CLASS_FILE = "correct_per_class.png"
OPTIONS_FILE = "options.png"


def choose_view(results: dict[str, Any]) -> int:
    """The view index where the strategies differ most in correct detections."""
    order = _order(results)
    best, key = None, None
    for i, rec in enumerate(results["views"]):
        counts = [results["strategies"][s]["views"][i]["correct"] for s in order]
        k = (max(counts) - min(counts), sum(counts), -rec["view"])
        if key is None or k > key:
            best, key = rec["view"], k
    return int(best if best is not None else 0)


def make_figures(folder: Path | str, results: dict[str, Any], view: int | None = None,
                 fig4_also: Path | str | None = None) -> list[Path]:
    """Draw the figures (those of ``view``, default :func:`choose_view`) into ``folder``/figures;
    with ``fig4_also``, the view's Fig. 4 is written there too (.png or .jpg); returns the paths
    written."""
    folder = Path(folder)
    if not results["views"] or not results["strategies"]:
        return []
    v = choose_view(results) if view is None else int(view)
    index = {rec["view"]: i for i, rec in enumerate(results["views"])}
    if v not in index:
        raise UserError(f"view {v} is not in this run; views: {_some(sorted(index))}")
    i = index[v]
    order = _order(results)
    records = [results["strategies"][s]["views"][i] for s in order]
    shown = _shown(order, results)
    out_dir = folder / "figures"
    fig4 = fig4_figure(folder, results, i, order)
    paths = [save_image(fig4, out_dir / f"fig4_view_{v:03d}.png")]
    if fig4_also is not None:
        paths.append(save_image(fig4, fig4_also))
    grads = [_read_gradient(folder / r["gradient_image"], r["gradient_max"]) for r in records]
    if all(g is not None for g in grads):
        vmax = float(np.percentile(np.concatenate([g.ravel() for g in grads]), 99.5)) or 1.0
        panels = [_pil(colourise(g, 0.0, vmax, log=False)) for g in grads]
        captions = [f"{s}: ROI mean {r['final']['roi_gradient']:.3g}"
                    for s, r in zip(shown, records)]
        width = _grid_width(len(panels), panel_width(panels[0].width))
        bar = colour_bar(0.0, vmax, f"{GRADIENT_LABEL}, linear, common to all panels",
                         min(width, 900), log=False)
        grid = image_grid(panels, captions, f"view {v}: gradient image of each final frame",
                          [bar])
        paths.append(save_image(grid, out_dir / f"gradients_view_{v:03d}.png"))
    paths.append(_save_plot(per_class_plot(results), out_dir / PER_CLASS_FILE))
    opts = options_plot(results)
    if opts is not None:
        paths.append(_save_plot(opts, out_dir / OPTIONS_FILE))
    return paths


# ---------------------------------------------------------------------------------- Fig. 4
def fig4_figure(folder: Path, results: dict[str, Any], i: int, order: Sequence[str]):
    """The Fig. 4 grid of view record ``i`` (a PIL image)."""
    records = [results["strategies"][s]["views"][i] for s in order]
    rec = results["views"][i]
    gt = rec["ground_truth"]
    conf = results["protocol"]["scoring"]["confidence"]
    images = [_draw_frame(folder / r["image"], r, gt, conf) for r in records]
    captions = [f"{s}: {r['correct']} correct, {r['false']} false"
                for s, r in zip(_shown(order, results), records)]
    counted = sum(not o["ignore"] for o in gt)
    title = (f"view {rec['view']}: the final frame of each strategy ({counted} "
             f"object{'s' if counted != 1 else ''} to find"
             + (f", {len(gt) - counted} ignored" if len(gt) > counted else "") + ")")
    legend = legend_strip(_LEGEND, _grid_width(len(images), images[0].width))
    return image_grid(images, captions, title, [legend])


def _draw_frame(path: Path, record: dict[str, Any], gt: Sequence[dict], conf: float):
    """The frame scaled to its panel width, with the boxes drawn at that scale."""
    from PIL import Image, ImageDraw

    im = Image.open(path).convert("RGB") if path.exists() else Image.new("RGB", (640, 480))
    w = panel_width(im.width)
    k = w / im.width
    im = im.resize((w, max(1, round(im.height * k))), Image.BILINEAR)
    draw = ImageDraw.Draw(im)
    for obj in gt:
        draw.rectangle([c * k for c in obj["box"]], outline=_GROUND_TRUTH, width=1)
    fnt = font(LABEL_SIZE)
    for det in record["detections"]:
        if det["score"] < conf or det.get("status") not in _COLOURS:
            continue
        box = [c * k for c in det["box"]]
        colour = _COLOURS[det["status"]]
        draw.rectangle(box, outline=colour, width=3)
        text = f"{det['label']} {det['score']:.2f}"
        x, y = box[0] + 3, max(0.0, box[1] + 2)
        draw.rectangle(draw.textbbox((x, y), text, font=fnt), fill=(0, 0, 0))
        draw.text((x, y), text, fill=colour, font=fnt)
    return im


# ------------------------------------------------------------------------------ the plots
def per_class_plot(results: dict[str, Any]):
    """Correct detections per class (grouped bars, one colour per strategy, hatched for upper
    bounds) in front of the objects of each class (grey): a matplotlib Figure."""
    order = _order(results)
    classes = list(results["classes"])
    strat = [results["strategies"][s] for s in order]
    objects = [strat[0]["objects_per_class"].get(c, 0) for c in classes]
    n, m = len(order), len(classes)
    legend_w = 3.2 if n <= 14 else 6.0        # the legend, right of the bars
    fig = new_plot(min(20.0, legend_w + max(6.5, 1.0 + m * (0.12 * n + 0.5))),
                   max(5.5, 1.2 + 0.24 * (n + 1) / (1 if n <= 14 else 2)), layout="constrained")
    ax = fig.add_subplot()
    x = np.arange(m, dtype=float)
    group = 0.8
    ax.bar(x, objects, width=0.92, color="0.88", edgecolor="0.6",
           label="objects in the views\n(the most a strategy can find)")
    bw = group / max(n, 1)
    colours = strategy_colours(n)
    for j, (name, s, bound) in enumerate(zip(_shown(order, results), strat,
                                             upper_bounds(order, results))):
        vals = [s["correct_per_class"].get(c, 0) for c in classes]
        ax.bar(x - group / 2 + (j + 0.5) * bw, vals, width=bw, color=colours[j],
               hatch="//" if bound else None, edgecolor="black" if bound else colours[j],
               linewidth=0.5, label=f"{name}: {s['correct_total']} in all")
    ax.set_xticks(x, classes, fontsize=12)
    ax.set_xlabel("object class", fontsize=13)
    ax.set_ylabel(f"correct detections (count, over {len(results['views'])} views)", fontsize=13)
    ax.yaxis.get_major_locator().set_params(integer=True)
    ax.tick_params(axis="y", labelsize=11)
    ax.set_title(f"Correct detections per class, protocol {results['protocol']['name']} "
                 f"(IoU ≥ {results['protocol']['scoring']['iou']}, confidence ≥ "
                 f"{results['protocol']['scoring']['confidence']})", fontsize=14)
    ax.grid(axis="y", color="0.9")
    ax.set_axisbelow(True)
    fig.legend(loc="outside right upper", ncols=1 if n <= 14 else 2, fontsize=11,
               frameon=False)
    return fig


def options_plot(results: dict[str, Any]):
    """The chosen options: one plot per numeric option that is searched or differs between
    strategies, in the option's unit, every view's value (dots) and the median (black bar) per
    strategy, the protocol's search range shaded. A matplotlib Figure; None without options."""
    from glowsim.sensor.params import OPTIONS

    order = _order(results)
    strat = [results["strategies"][s] for s in order]
    space = _search_range(results)
    values: dict[str, list[list[float]]] = {}
    for o in OPTIONS:
        per = [[float(v["options"][o.name]) for v in s["views"]
                if v.get("options") and o.name in v["options"]] for s in strat]
        flat = [x for p in per for x in p]
        if flat and (o.name in space or max(flat) > min(flat)):
            values[o.name] = per
    if not values:
        return None
    n = len(order)
    cols = 4 if n <= 6 else 3 if n <= 12 else 2
    cols = min(cols, len(values))
    rows = -(-len(values) // cols)
    longest = max(len(s) for s in _shown(order, results))
    sub_w = max(3.6, 0.32 * n + 1.2)
    fig = new_plot(min(22.0, cols * sub_w), rows * (2.6 + 0.075 * longest) + 0.8,
                   layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False)
    colours = strategy_colours(n)
    units = {o.name: o.unit for o in OPTIONS}
    x = np.arange(n)
    for ax, (name, per) in zip(axes.ravel(), values.items()):
        if name in space:
            ax.axhspan(*space[name], color="0.93")
        for j, vals in enumerate(per):
            if vals:                          # the views spread across the strategy's column
                spread = np.linspace(-0.18, 0.18, len(vals)) if len(vals) > 1 else [0.0]
                ax.scatter(j + np.asarray(spread), vals, s=12,
                           color=colours[j], alpha=0.6, linewidths=0)
                ax.scatter([j], [float(np.median(vals))], marker="_", s=400, color="black",
                           linewidths=2)
        ax.set_title(name, fontsize=12)
        ax.set_ylabel(f"{name} ({units[name]})", fontsize=11)
        ax.set_xticks(x, _shown(order, results), rotation=45, ha="right", fontsize=10)
        ax.set_xlim(-0.6, n - 0.4)
        ax.tick_params(axis="y", labelsize=10)
    for ax in axes.ravel()[len(values):]:
        ax.set_visible(False)
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles = [Line2D([], [], ls="", marker="o", ms=5, color="0.45",
                      label="each view (in the strategy's colour)"),
               Line2D([], [], ls="", marker="_", ms=20, mew=2, color="black",
                      label="median over views")]
    if space:
        handles.insert(0, Patch(color="0.93", label="search range of the protocol"))
    fig.legend(handles=handles, loc="outside lower center", ncols=3, fontsize=11, frameon=False)
    fig.suptitle(f"Chosen options per strategy, {len(results['views'])} views", fontsize=14)
    return fig


def strategy_colours(n: int) -> list[tuple[float, ...]]:
    """One distinct colour per strategy (tab10, tab20 beyond 10; repeated past 20)."""
    from matplotlib import colormaps

    cmap = colormaps["tab10" if n <= 10 else "tab20"]
    return [tuple(cmap(j % cmap.N)) for j in range(n)]


# --------------------------------------------------------------------------------- helpers
def _order(results: dict[str, Any]) -> list[str]:
    return list(results.get("strategy_order") or results["strategies"])


def _shown(order: Sequence[str], results: dict[str, Any]) -> list[str]:
    """How a figure names each strategy: its name, ``(upper bound)`` after ground-truth ones."""
    return [f"{s} (upper bound)" if b else s for s, b in zip(order, upper_bounds(order, results))]


def _search_range(results: dict[str, Any]) -> dict[str, tuple[float, float]]:
    """{option: (lo, hi)} of the protocol's search space (empty when it cannot be built)."""
    from glowsim.sensor.params import SearchSpace

    ss = results["protocol"].get("search_space") or {}
    try:
        space = (SearchSpace.named(ss["name"]) if ss.get("name") else
                 SearchSpace.custom(ss["names"], ss["lo"], ss["hi"]))
    except (UserError, KeyError, TypeError):
        return {}
    return {n: (float(a), float(b)) for n, a, b in zip(space.names, space.lo, space.hi)}


def _grid_width(n: int, panel_w: int) -> int:
    """The width of the header strips of an ``n``-panel grid: that of its columns."""
    return grid_shape(n)[1] * (panel_width(panel_w) + PAD) - PAD


def _some(views: list[int]) -> str:
    return ", ".join(map(str, views[:10])) + (f" … ({len(views)} in all)" if len(views) > 10
                                              else "")


def _pil(rgb: np.ndarray):
    from PIL import Image

    return Image.fromarray(rgb)


def _read_gradient(path: Path, gmax: float) -> np.ndarray | None:
    from PIL import Image

    if not path.exists():
        return None
    with Image.open(path) as im:
        arr = np.asarray(im).astype(np.float64)
    return arr / 65535.0 * float(gmax)


def _save_plot(fig: Any, dest: Path) -> Path:
    return save_image(plot_image(fig), dest)


# --------------------------------------------------------------------------------- suites
HEATMAP_FILE = "heatmap.png"


def suite_figures(folder: Path | str, results: dict[str, Any]) -> list[Path]:
    """The figures of a suite (``figures/heatmap.png``); returns the paths written."""
    if not results["leaderboard"] or not results["scene_order"]:
        return []
    return [_save_plot(heatmap_plot(results), Path(folder) / "figures" / HEATMAP_FILE)]


def heatmap_plot(results: dict[str, Any]):
    """Recall of each strategy (rows, in leaderboard order) on each scene (columns), and its mean
    over the scenes (last column), as a heat map with the values written in the cells."""
    board = results["leaderboard"]
    scenes = list(results["scene_order"])
    rows = [[e["recall_per_scene"][s] for s in scenes] + [e["mean_recall"]] for e in board]
    data = np.asarray(rows, dtype=float)
    labels = [f"{e['rank'] if e['rank'] is not None else '–'}. {e['strategy']}"
              + (" (upper bound)" if e["upper_bound"] else "") for e in board]
    fig = new_plot(max(6.0, 2.2 + 1.25 * (len(scenes) + 1)), max(3.0, 1.6 + 0.5 * len(board)),
                   layout="constrained")
    ax = fig.add_subplot()
    im = ax.imshow(data, cmap="viridis", vmin=0.0, vmax=max(1e-9, float(data.max()), 0.5),
                   aspect="auto")
    ax.set_xticks(np.arange(len(scenes) + 1), scenes + ["mean"], rotation=30, ha="right",
                  fontsize=11)
    ax.set_yticks(np.arange(len(board)), labels, fontsize=11)
    ax.axvline(len(scenes) - 0.5, color="white", linewidth=2)
    for (r, c), v in np.ndenumerate(data):
        ax.text(c, r, f"{v:.2f}", ha="center", va="center", fontsize=10,
                color="black" if v > 0.6 * im.norm.vmax else "white")
    fig.colorbar(im, ax=ax, label="recall (correct / objects)")
    ax.set_title(f"Recall per scene, suite {results['suite']} (rank by the mean over scenes)",
                 fontsize=13)
    return fig
