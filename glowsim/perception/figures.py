"""Images beside their gradient maps (the paper's Fig. 2), drawn with Pillow.

One row per image set: a few captures, each followed by its gradient image |∂ log p / ∂I| on one
colour scale common to the whole figure (log-scaled between the 1st and 99.5th percentiles of all
maps), optional boxes drawn on the captures, and a caption per panel.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from glowsim.io import atomic_path

# Anchors of an inferno-like colour map, 0 → black-violet, 1 → pale yellow.
_CMAP = np.array([[0, 0, 4], [40, 11, 84], [101, 21, 110], [159, 42, 99], [212, 72, 66],
                  [245, 125, 21], [250, 193, 39], [252, 255, 164]], dtype=np.float64)


@dataclass
class Panel:
    """A capture (uint8 H×W×3), its gradient map (H×W), a caption, and boxes to draw:
    (xyxy, RGB colour) pairs."""

    image: np.ndarray
    gradient: np.ndarray
    caption: str = ""
    boxes: list[tuple[Sequence[float], tuple[int, int, int]]] = field(default_factory=list)


def colourise(g: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """H×W gradient → uint8 H×W×3 on a log scale between lo and hi (both > 0)."""
    t = (np.log(np.clip(g, lo, hi)) - np.log(lo)) / max(np.log(hi) - np.log(lo), 1e-12)
    x = t * (len(_CMAP) - 1)
    i = np.clip(np.floor(x).astype(int), 0, len(_CMAP) - 2)
    f = (x - i)[..., None]
    return np.clip(_CMAP[i] * (1 - f) + _CMAP[i + 1] * f, 0, 255).astype(np.uint8)


def _font():
    try:
        return ImageFont.load_default(size=12)
    except TypeError:       # Pillow < 10.1
        return ImageFont.load_default()


def gradient_figure(rows: Sequence[tuple[str, Sequence[Panel]]], dest: Path, title: str = "") -> Path:
    """Write the figure: `rows` of (label, panels). Returns `dest`."""
    maps = np.concatenate([p.gradient.ravel() for _, ps in rows for p in ps])
    pos = maps[maps > 0]
    lo = float(np.percentile(pos, 1)) if pos.size else 1e-12
    hi = max(float(np.percentile(pos, 99.5)) if pos.size else 1.0, lo * 10)
    h, w = rows[0][1][0].image.shape[:2]
    ncol = max(len(ps) for _, ps in rows) * 2
    head, cap = 22, 16
    fig = Image.new("RGB", (ncol * w, (22 if title else 0) + len(rows) * (head + h + cap)), "white")
    draw, font = ImageDraw.Draw(fig), _font()
    y = 0
    if title:
        draw.text((6, 4), title, fill="black", font=font)
        y = 22
    for label, panels in rows:
        draw.text((6, y + 5), label, fill="black", font=font)
        for j, p in enumerate(panels):
            im = Image.fromarray(np.ascontiguousarray(p.image))
            d = ImageDraw.Draw(im)
            for box, colour in p.boxes:
                d.rectangle([float(v) for v in box], outline=colour, width=2)
            fig.paste(im, (2 * j * w, y + head))
            fig.paste(Image.fromarray(colourise(p.gradient, lo, hi)), ((2 * j + 1) * w, y + head))
            draw.text((2 * j * w + 4, y + head + h + 2), p.caption, fill="black", font=font)
        y += head + h + cap
    draw.text((fig.width - 330, 4), f"gradient colour scale: log, {lo:.2g} to {hi:.2g}",
              fill="black", font=font)
    dest = Path(dest)
    with atomic_path(dest) as tmp:
        fig.save(tmp, format="PNG")
    return dest
