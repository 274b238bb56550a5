"""HDR and 8-bit image files for the sensor layer.

The file formats live in `glowsim.imageio` (float32 RGB OpenEXR, 8/16-bit PNG, atomic writes); this
module re-exports them and adds the conversions between those arrays and the camera's tensors, so
callers of the sensor need one import.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from glowsim.imageio import read_exr, read_png, write_exr, write_png

__all__ = ["read_exr", "write_exr", "read_png", "write_png", "read_hdr", "write_image", "to_hwc_uint8"]


def read_hdr(path: Path | str) -> torch.Tensor:
    """An RGB EXR as a float32 (3, H, W) tensor (a UserError if missing or unreadable)."""
    return torch.from_numpy(read_exr(Path(path))).permute(2, 0, 1).contiguous()


def to_hwc_uint8(img: torch.Tensor | np.ndarray) -> np.ndarray:
    """A uint8 image, torch (3, H, W) or numpy (H, W, 3), as a contiguous numpy (H, W, 3) array."""
    if isinstance(img, torch.Tensor):
        if img.ndim != 3 or img.shape[0] != 3:
            raise ValueError(f"expected a (3, H, W) image tensor, got shape {tuple(img.shape)}")
        img = img.detach().cpu().permute(1, 2, 0).numpy()
    if img.dtype != np.uint8 or img.ndim != 3 or img.shape[2] != 3:
        raise ValueError(f"expected uint8 (H, W, 3), got {img.dtype} {img.shape}")
    return np.ascontiguousarray(img)


def write_image(path: Path | str, img: torch.Tensor | np.ndarray) -> None:
    """Write a captured uint8 image (torch (3, H, W) or numpy (H, W, 3)) as PNG, atomically."""
    write_png(Path(path), to_hwc_uint8(img))
