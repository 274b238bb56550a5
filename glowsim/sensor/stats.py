"""Image statistics that compare simulated 8-bit captures with real ones (calibration and tests).

All on 0–255 values of (H, W, 3) uint8 images; luma Y = 0.299 R + 0.587 G + 0.114 B (Rec. 601, as
the reference README states). A set of images is summarised by the median over images of each
per-image value (`summarise`).

The halo statistic (`halo_profile`) describes how veiling glare spreads from a blown-out source:
the blown-out region is the set of pixels with any channel ≥ 250; every other pixel has a distance
(Euclidean, pixels) to that region; the statistic is the median luma of the pixels in each ring of
distances `HALO_RINGS_PX` = (0, 8], (8, 16], (16, 32], (32, 64], (64, 128]. A real halo is
bright next to the region's edge and falls off over a hundred pixels; without glare the rings hold
only the scene. Images without a blown-out region (the lamp out of view) have no halo profile.
"""
from __future__ import annotations

from typing import Iterable, Sequence

import numpy as np

from glowsim.sensor.isp import LUMA_601

CLIP_LEVEL = 250          # a channel at or above this code is blown out
DARK_LEVEL = 25           # luma below this is dark
HALO_RINGS_PX: tuple[tuple[float, float], ...] = ((0, 8), (8, 16), (16, 32), (32, 64), (64, 128))
HALO_MIN_PIXELS = 50      # a blown-out region smaller than this is a glint, not a source
# Rings of distance from the frame's centre, over half its diagonal (1: the corner), in which
# `dark_by_radius` counts dark pixels; `frac_dark_outer` is the dark fraction beyond OUTER_RADIUS
RADIUS_BINS: tuple[float, ...] = (0.0, 0.25, 0.5, 0.75, 0.9, 1.0)
OUTER_RADIUS = 0.75


def luma(img: np.ndarray) -> np.ndarray:
    """(H, W) Rec. 601 luma of an (H, W, 3) image, float64."""
    return img.astype(np.float64) @ np.asarray(LUMA_601)


def image_stats(img: np.ndarray) -> dict[str, float]:
    """Statistics of one uint8 (H, W, 3) image: mean, median and standard deviation of Y, the
    blown-out fraction (any channel ≥ 250), the dark fraction (Y < 25), and the colour of the
    mid-tones (Y ≥ 25 and every channel < 250) as ratios of channel means R/G and B/G, and the
    dark fraction of the frame's edges and corners (`frac_dark_outer`: beyond `OUTER_RADIUS` of
    half the diagonal from the centre; NaN for a frame too small to have any), which says how the
    light falls off towards the border."""
    x = img.astype(np.float64)
    y = luma(x)
    mid = mid_tones(x, y)
    c = x[mid].mean(0) if mid.any() else np.ones(3)
    dark = y < DARK_LEVEL
    return {"mean_y": float(y.mean()), "median_y": float(np.median(y)),
            "frac_clipped": float((x.max(-1) >= CLIP_LEVEL).mean()),
            "frac_dark": float(dark.mean()), "std_y": float(y.std()),
            "frac_dark_outer": _ring_fractions(dark, (OUTER_RADIUS, 1.0))[0],
            "red_green": float(c[0] / max(c[1], 1e-6)), "blue_green": float(c[2] / max(c[1], 1e-6)),
            "detail": detail(img)}


def centre_distance(shape: tuple[int, int]) -> np.ndarray:
    """(H, W) distance of each pixel centre from the frame's centre over half the diagonal (the
    corners' outer edge is 1)."""
    h, w = shape
    yy, xx = np.mgrid[0:h, 0:w]
    return np.hypot(yy - (h - 1) / 2, xx - (w - 1) / 2) / np.hypot(h / 2, w / 2)


def dark_by_radius(img: np.ndarray, bins: Sequence[float] = RADIUS_BINS) -> list[float]:
    """The dark fraction (Y < 25) of an (H, W, 3) image in each ring [bins[i], bins[i+1]) of
    `centre_distance` (the last ring closed: bins (0, 1) is the whole frame)."""
    return _ring_fractions(luma(np.asarray(img).astype(np.float64)) < DARK_LEVEL, bins)


def _ring_fractions(mask: np.ndarray, bins: Sequence[float]) -> list[float]:
    """The share of `mask` in each ring of `centre_distance` (`dark_by_radius`); NaN for a ring
    with no pixel centre in it (a frame too small)."""
    r = centre_distance(mask.shape)
    out = []
    for lo, hi in zip(bins[:-1], bins[1:]):
        ring = (r >= lo) & (r < hi + (hi == bins[-1]))
        out.append(float(mask[ring].mean()) if ring.any() else float("nan"))
    return out


def halo_profile(img: np.ndarray, rings: Sequence[tuple[float, float]] = HALO_RINGS_PX
                 ) -> list[float] | None:
    """Median luma in each ring of distance from the blown-out region (see the module docstring);
    None when the image has fewer than `HALO_MIN_PIXELS` blown-out pixels. A ring with no pixels in
    the frame gets NaN."""
    x = np.asarray(img)
    dist = distance_from_blown(x)
    if dist is None:
        return None
    y = luma(x)
    out = []
    for lo, hi in rings:
        ring = (dist > lo) & (dist <= hi)
        out.append(float(np.median(y[ring])) if ring.any() else float("nan"))
    return out


def detail(img: np.ndarray, fine_px: float = 2.0, coarse_px: float = 8.0) -> float:
    """Visible structure: the standard deviation of band-passed luma (a Gaussian of `fine_px`
    minus one of `coarse_px`, which leaves out pixel noise and the slow halo) over the mid-tone
    pixels (Y ≥ 25, no channel ≥ 250). Objects and edges seen through a veiling glare raise it; a
    veil alone does not."""
    x = np.asarray(img)
    y = luma(x)
    band = band_passed(y, fine_px, coarse_px)
    mid = mid_tones(x, y)
    return float(band[mid].std()) if mid.sum() > 16 else 0.0


def mid_tones(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(H, W) mask of the mid-tone pixels of image x with luma y: Y ≥ 25, no channel ≥ 250."""
    return (y >= DARK_LEVEL) & (x.max(-1) < CLIP_LEVEL)


def band_passed(y: np.ndarray, fine_px: float = 2.0, coarse_px: float = 8.0) -> np.ndarray:
    """Luma band-passed as `detail` measures it: a Gaussian of `fine_px` minus one of `coarse_px`."""
    from scipy.ndimage import gaussian_filter

    return gaussian_filter(y, fine_px) - gaussian_filter(y, coarse_px)


def distance_from_blown(x: np.ndarray) -> np.ndarray | None:
    """(H, W) distance in pixels of each pixel from the blown-out region (any channel ≥ 250) of
    image x; None when that region has fewer than `HALO_MIN_PIXELS` pixels (a glint)."""
    from scipy.ndimage import distance_transform_edt

    blown = x.max(-1) >= CLIP_LEVEL
    if int(blown.sum()) < HALO_MIN_PIXELS:
        return None
    return distance_transform_edt(~blown)


def summarise(per_image: Iterable[dict[str, float]]) -> dict[str, float]:
    """Median over images of each statistic, with the interquartile range of the mean luma."""
    per_image = list(per_image)
    out: dict = {k: float(np.median([s[k] for s in per_image])) for k in per_image[0]}
    q = np.percentile([s["mean_y"] for s in per_image], [25, 75])
    out["mean_y_iqr"] = [round(float(q[0]), 2), round(float(q[1]), 2)]
    out["images"] = len(per_image)
    return out


def summarise_halo(images: Iterable[np.ndarray]) -> dict:
    """The median over images (those with a blown-out region) of each ring's median luma."""
    profiles = [p for p in (halo_profile(im) for im in images) if p is not None]
    if not profiles:
        return {"rings_px": [list(r) for r in HALO_RINGS_PX], "median_luma": None, "images": 0}
    arr = np.array(profiles, dtype=np.float64)
    med = [float(np.nanmedian(arr[:, k])) for k in range(arr.shape[1])]
    return {"rings_px": [list(r) for r in HALO_RINGS_PX], "median_luma": med, "images": len(profiles)}


__all__ = ["CLIP_LEVEL", "DARK_LEVEL", "HALO_RINGS_PX", "OUTER_RADIUS", "RADIUS_BINS", "luma",
           "image_stats", "detail", "halo_profile", "centre_distance", "dark_by_radius", "summarise",
           "summarise_halo"]
