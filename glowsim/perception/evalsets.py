"""Image sets for the OOD and correlate experiments, rendered and captured on demand.

Every set holds uint8 images at the detector's working size (320×240) with their ground truth, so
scores compare like with like: captures are made at 640×480 and reduced by the detector's 2×2
area mean, exactly as `glowsim data make` does for the training set.

- `heldout_set(data_dir)`: the validation split of a data set from `glowsim data make`.
- `family_views(variant, ...)`: fresh members of a scene family (variant "train": held-out seeds
  of the in-distribution family; "ood": the family the flow never saw), several views each.
- `backlit_views(...)`: the benchmark scene, scenes/tabletop_backlit.xml.
- `capture_set(name, views, mode, ...)`: one capture per view under a `Capturer` mode
  ("perturbed" = the training distribution, "default" = device defaults, a number = the
  auto-converged exposure times that factor).

Renders go through the render cache, so a second run of an experiment renders nothing.
"""
from __future__ import annotations

import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import torch
from tqdm import tqdm

from glowsim.paths import SCENES_DIR
from glowsim.perception.dataset import load_images, load_split
from glowsim.rng import derive_seed
from glowsim.scene.classes import DEFAULT_CLASSES

BACKLIT_SCENE = SCENES_DIR / "tabletop_backlit.xml"
RENDER_RESOLUTION = (640, 480)


@dataclass(frozen=True)
class ImageSet:
    """uint8 images `(N, 3, 240, 320)` and per-image ground truth at that size (xyxy boxes,
    0-based labels, ignore flags)."""

    name: str
    description: str
    images: torch.Tensor
    boxes: list[np.ndarray] = field(default_factory=list)
    labels: list[np.ndarray] = field(default_factory=list)
    ignore: list[np.ndarray] = field(default_factory=list)

    def __len__(self) -> int:
        return int(self.images.shape[0])


def heldout_set(data_dir: Path, limit: int | None = None) -> ImageSet:
    samples, _ = load_split(data_dir, "val", limit)
    return ImageSet("in-distribution", f"held-out split of {data_dir}", load_images(samples),
                    [s.boxes for s in samples], [s.labels for s in samples],
                    [s.ignore for s in samples])


def _render(scene_xml: Path, views: int, seed: int, spp: int, progress: bool) -> list[Any]:
    from glowsim.scene.dataset import load_render
    from glowsim.scene.render import render_scene

    work = Path(tempfile.mkdtemp(prefix="glowsim-evalset-"))
    try:
        render_scene(scene_xml, work / "render", views=views, seed=seed, spp=spp,
                     resolution=RENDER_RESOLUTION, max_depth=6, progress=progress)
        return load_render(work / "render")
    finally:
        shutil.rmtree(work, ignore_errors=True)


def family_views(variant: str, scenes: int, views_per_scene: int, seed: int, spp: int = 16,
                 progress: bool = True) -> list[Any]:
    """Rendered views of `scenes` family members whose seeds derive from (`seed`, "eval",
    `variant`) — disjoint in practice from the training set's (`seed`, "data", ...)."""
    from glowsim.scene.family import write_family_scene

    out = []
    work = Path(tempfile.mkdtemp(prefix="glowsim-family-"))
    try:
        for i in range(scenes):
            s = derive_seed(seed, "eval", variant, i) % (2 ** 31)
            xml = write_family_scene(s, work / f"{variant}_{i}.xml", variant=variant)
            out.extend(_render(xml, views_per_scene, s, spp, progress))
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return out


def backlit_views(views: int, seed: int, spp: int = 16, progress: bool = True) -> list[Any]:
    return _render(BACKLIT_SCENE, views, derive_seed(seed, "eval", "backlit") % (2 ** 31), spp,
                   progress)


def _ground_truth(view: Any, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    index = {n: i for i, n in enumerate(DEFAULT_CLASSES)}
    boxes, labels, ignore = [], [], []
    for a in view.annotations:
        name = view.categories[a["category_id"] - 1]
        if name not in index:
            continue
        x, y, w, h = (v / k for v in a["bbox"])
        boxes.append([x, y, x + w, y + h])
        labels.append(index[name])
        ignore.append(bool(a.get("ignore", 0) or a.get("iscrowd", 0)))
    return (np.array(boxes, np.float32).reshape(-1, 4), np.array(labels, np.int64),
            np.array(ignore, bool))


def capture_set(name: str, description: str, views: Sequence[Any], mode: str | float, seed: int,
                capturer: Any = None, progress: bool = True) -> ImageSet:
    """One capture per view under `mode` (see `glowsim.perception.data.Capturer`)."""
    from glowsim.perception.data import Capturer

    cap = capturer or Capturer()
    images, boxes, labels, ignore = [], [], [], []
    for j, v in enumerate(tqdm(views, desc=name, unit="view", leave=False, disable=not progress)):
        arr, _ = cap(v.hdr, derive_seed(seed, "eval", "capture", name, j), mode)
        images.append(torch.from_numpy(np.ascontiguousarray(arr)).permute(2, 0, 1))
        b, l, i = _ground_truth(v, cap.k)
        boxes.append(b)
        labels.append(l)
        ignore.append(i)
    return ImageSet(name, description, torch.stack(images), boxes, labels, ignore)
