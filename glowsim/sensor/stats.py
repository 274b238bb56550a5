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

The structure statistics (`structure_stats`) say what the global ones cannot: whether
the table and the objects away from the lamp carry visible structure, how noisy the flat regions
are, how bright the far field is, and where the lamp sits in the frame. They are measured the same
way on the real JPEG captures and on simulated frames, the latter after a JPEG round trip as the
captures were taken (`jpeg_round_trip`: quality 95, 4:2:0, the quantisation tables and chroma
subsampling of the real D435 files). Filters are scipy.ndimage's with its defaults (reflected
borders, Gaussians truncated at 4 σ); distances from the blown-out region are Euclidean
(`distance_transform_edt`) and count from any blown-out pixel, however few (no glint threshold):

- `edges`: among pixels more than `NEAR_LAMP_PX` = 40 px from the blown-out region, the fraction
  where the gradient magnitude of the σ = 3 px blurred luma (`blurred_gradient`) exceeds 1.5 code
  values per pixel;
- `noise`: 1.4826 × the median absolute deviation of Y − (Y blurred with σ = 2 px) over the flat
  pixels more than 40 px from the blown-out region: 10 ≤ Y ≤ 80 and blurred gradient below 0.5;
- `far_p50`, `far_p90`: the 50th and 90th luma percentiles (numpy's linear interpolation) of the
  pixels more than `FAR_PX` = 80 px from the blown-out region;
- `lamp_off`: the distance of the blown-out region's centroid from the frame's centre over half the
  diagonal (as `centre_distance`).

A frame without a blown-out pixel has every distance infinite, so every pixel counts as far from
the lamp, and its `lamp_off` is NaN; a statistic whose pixel set is empty is NaN.
"""
from __future__ import annotations

import io
from dataclasses import asdict, dataclass
from typing import Iterable, Sequence

import numpy as np

from glowsim.sensor.isp import luma601

CLIP_LEVEL = 250          # a channel at or above this code is blown out
DARK_LEVEL = 25           # luma below this is dark
HALO_RINGS_PX: tuple[tuple[float, float], ...] = ((0, 8), (8, 16), (16, 32), (32, 64), (64, 128))
HALO_MIN_PIXELS = 50      # a blown-out region smaller than this is a glint, not a source
# Rings of distance from the frame's centre, over half its diagonal (1: the corner), in which
# `dark_by_radius` counts dark pixels; `frac_dark_outer` is the dark fraction beyond OUTER_RADIUS
RADIUS_BINS: tuple[float, ...] = (0.0, 0.25, 0.5, 0.75, 0.9, 1.0)
OUTER_RADIUS = 0.75
# Structure statistics (`structure_stats`)
NEAR_LAMP_PX = 40.0       # `edges`, `noise`: only pixels farther than this from the blown-out region
FAR_PX = 80.0             # `far_p50`, `far_p90` and `far_colour`: pixels farther than this
FAR_COLOUR_LUMA = 10.0    # `far_colour` counts pixels with at least this luma (darker: noise, no colour)
EDGE_SIGMA_PX = 3.0       # the blur before the gradient of `edges` and of the flatness test
EDGE_LEVEL = 1.5          # code values per pixel: a gradient above this is an edge
NOISE_SIGMA_PX = 2.0      # `noise` is measured on Y minus its blur with this σ
FLAT_GRADIENT = 0.5       # code values per pixel: a blurred gradient below this is flat
NOISE_LUMA = (10.0, 80.0)  # `noise` counts pixels with luma in this closed range
MAD_TO_SIGMA = 1.4826     # the median absolute deviation of a Gaussian times this is its σ
JPEG_QUALITY = 95         # the real captures' JPEG quality (their quantisation tables are PIL's 95)


def luma(img: np.ndarray) -> np.ndarray:
    """(H, W) Rec. 601 luma of an (H, W, 3) image, float64 (`glowsim.sensor.isp.luma601`)."""
    return luma601(np.moveaxis(np.asarray(img).astype(np.float64), -1, 0))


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
            "frac_clipped": float(blown_out(x).mean()),
            "frac_dark": float(dark.mean()), "std_y": float(y.std()),
            "frac_dark_outer": _ring_fractions(dark, (OUTER_RADIUS, 1.0))[0],
            "red_green": float(c[0] / max(c[1], 1e-6)), "blue_green": float(c[2] / max(c[1], 1e-6)),
            "detail": detail(img)}


def centre_distance(shape: tuple[int, int]) -> np.ndarray:
    """(H, W) distance of each pixel centre from the frame's centre over half the diagonal (the
    corners' outer edge is 1)."""
    h, w = shape
    yy, xx = np.mgrid[0:h, 0:w]
    return _from_centre(shape, yy, xx)


def _from_centre(shape: tuple[int, int], row: np.ndarray | float, col: np.ndarray | float
                 ) -> np.ndarray | float:
    """Distance of the point (row, col), in pixel-centre coordinates, from the centre of a frame of
    `shape` (H, W), over half the diagonal (`centre_distance`)."""
    h, w = shape
    return np.hypot(row - (h - 1) / 2, col - (w - 1) / 2) / np.hypot(h / 2, w / 2)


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


def blown_out(x: np.ndarray) -> np.ndarray:
    """(H, W) bool mask of the blown-out pixels of an (H, W, 3) image: any channel ≥ 250."""
    return np.asarray(x).max(-1) >= CLIP_LEVEL


def distance_from_blown(x: np.ndarray, min_pixels: int = HALO_MIN_PIXELS) -> np.ndarray | None:
    """(H, W) distance in pixels of each pixel from the blown-out region (any channel ≥ 250) of
    image x; None when that region has fewer than `min_pixels` pixels (by default
    `HALO_MIN_PIXELS`: a glint is no source)."""
    from scipy.ndimage import distance_transform_edt

    blown = blown_out(x)
    if int(blown.sum()) < max(min_pixels, 1):
        return None
    return distance_transform_edt(~blown)


def blown_axes(x: np.ndarray, min_pixels: int = HALO_MIN_PIXELS) -> tuple[float, float] | None:
    """(length, width) in pixels of the largest 8-connected blown-out region of image x (any
    channel ≥ 250): four standard deviations of its pixels' coordinates along its principal axes,
    which for a filled ellipse are its full axes (a uniform bar of length L gives 1.15 L). None
    when the region has fewer than `min_pixels` pixels."""
    from scipy.ndimage import label

    lab, n = label(blown_out(x), structure=np.ones((3, 3), bool))
    if n == 0:
        return None
    sizes = np.bincount(lab.ravel())[1:]
    k = int(np.argmax(sizes)) + 1
    if sizes[k - 1] < max(min_pixels, 3):
        return None
    ys, xs = np.nonzero(lab == k)
    ev = np.linalg.eigvalsh(np.cov(np.stack([xs, ys]).astype(np.float64)))
    return 4.0 * float(np.sqrt(max(ev[1], 0.0))), 4.0 * float(np.sqrt(max(ev[0], 0.0)))


def median_blown_axes(images: Iterable[np.ndarray]) -> tuple[float, float, int]:
    """The median over images of `blown_axes`' length and width, and how many images had a
    blown-out region to measure (the others are left out; NaN, NaN, 0 if none had)."""
    axes = [a for a in (blown_axes(im) for im in images) if a is not None]
    if not axes:
        return float("nan"), float("nan"), 0
    return float(np.median([a[0] for a in axes])), float(np.median([a[1] for a in axes])), len(axes)


# ------------------------------------------------------------------------ structure statistics
@dataclass(frozen=True)
class StructureStats:
    """The structure statistics of one frame (module docstring): `edges` a fraction of pixels,
    `noise` in code values, `far_p50` and `far_p90` luma in code values, `lamp_off` a fraction of
    half the diagonal. NaN where the statistic's pixel set is empty (`lamp_off`: no blown-out
    pixel)."""

    edges: float
    noise: float
    far_p50: float
    far_p90: float
    lamp_off: float

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


def structure_stats(img: np.ndarray) -> StructureStats:
    """The five structure statistics of a uint8 (H, W, 3) image (module docstring). Measure a
    simulated frame after `jpeg_round_trip`, as the real captures were stored."""
    x = np.asarray(img)
    y = luma(x)
    blown = blown_out(x)
    dist = distance_from_blown(x, min_pixels=1)
    if dist is None:                               # no lamp in view: every pixel is far from it
        dist = np.full(y.shape, np.inf)
    grad = blurred_gradient(y)
    p50, p90 = far_percentiles(y, dist)
    return StructureStats(edges=edge_fraction(grad, dist), noise=flat_noise(y, grad, dist),
                          far_p50=p50, far_p90=p90, lamp_off=lamp_offset(blown))


def blurred_gradient(y: np.ndarray, sigma_px: float = EDGE_SIGMA_PX) -> np.ndarray:
    """(H, W) gradient magnitude, code values per pixel, of luma y (H, W) blurred with a Gaussian of
    `sigma_px`: the Sobel derivative along each axis divided by 8 (its weights' sum), so a ramp of
    slope s reads s."""
    from scipy.ndimage import gaussian_filter, sobel

    g = gaussian_filter(np.asarray(y, np.float64), sigma_px)
    return np.hypot(sobel(g, axis=0) / 8.0, sobel(g, axis=1) / 8.0)


def edge_fraction(grad: np.ndarray, dist: np.ndarray) -> float:
    """`edges`: the fraction of the pixels farther than `NEAR_LAMP_PX` from the blown-out region
    (`dist`, (H, W) px) whose blurred gradient `grad` ((H, W), `blurred_gradient`) exceeds
    `EDGE_LEVEL`; NaN when no pixel is that far."""
    away = dist > NEAR_LAMP_PX
    return float((grad[away] > EDGE_LEVEL).mean()) if away.any() else float("nan")


def flat_noise(y: np.ndarray, grad: np.ndarray, dist: np.ndarray) -> float:
    """`noise`, code values: `MAD_TO_SIGMA` × the median absolute deviation of y minus its
    `NOISE_SIGMA_PX` blur, over the flat pixels (`grad` < `FLAT_GRADIENT`) with luma in
    `NOISE_LUMA` farther than `NEAR_LAMP_PX` from the blown-out region. y, grad, dist: (H, W) luma,
    `blurred_gradient` and distance in px. NaN when no pixel qualifies."""
    from scipy.ndimage import gaussian_filter

    lo, hi = NOISE_LUMA
    flat = (dist > NEAR_LAMP_PX) & (y >= lo) & (y <= hi) & (grad < FLAT_GRADIENT)
    if not flat.any():
        return float("nan")
    r = (y - gaussian_filter(y, NOISE_SIGMA_PX))[flat]
    return float(MAD_TO_SIGMA * np.median(np.abs(r - np.median(r))))


def far_percentiles(y: np.ndarray, dist: np.ndarray) -> tuple[float, float]:
    """(`far_p50`, `far_p90`): the 50th and 90th percentiles of luma y (H, W) over the pixels
    farther than `FAR_PX` from the blown-out region (`dist`, (H, W) px); NaN when there are none."""
    far = y[dist > FAR_PX]
    if far.size == 0:
        return float("nan"), float("nan")
    p50, p90 = np.percentile(far, [50, 90])
    return float(p50), float(p90)


def far_colour(x: np.ndarray, dist: np.ndarray | None = None) -> tuple[float, float]:
    """(R/G, B/G) of the far field of image x (H, W, 3), 0–255: mean R over mean G and mean B over
    mean G of the pixels farther than `FAR_PX` from the blown-out region with luma ≥ 10 and no
    channel blown out — the colour of the light that reaches the table away from the lamp (under a
    fixed white balance, the room's light's colour). ``dist``: `distance_from_blown(x)` if already
    computed. NaN when nothing is blown out or no pixel qualifies."""
    x = np.asarray(x, dtype=np.float64)
    d = distance_from_blown(x) if dist is None else dist
    if d is None:
        return float("nan"), float("nan")
    m = (d > FAR_PX) & (luma(x) >= FAR_COLOUR_LUMA) & ~blown_out(x)
    if not m.any():
        return float("nan"), float("nan")
    r, g, b = x[m].mean(0)
    if g <= 0:
        return float("nan"), float("nan")
    return float(r / g), float(b / g)


def lamp_offset(blown: np.ndarray) -> float:
    """`lamp_off`: the distance of the centroid of the blown-out pixels (`blown`, (H, W) bool)
    from the frame's centre over half the diagonal (0 centred, about 1 in a corner); NaN without a
    blown-out pixel."""
    rows, cols = np.nonzero(blown)
    if rows.size == 0:
        return float("nan")
    return float(_from_centre(blown.shape, rows.mean(), cols.mean()))


def summarise_structure(images: Iterable[np.ndarray]) -> dict[str, float]:
    """The median over images of each structure statistic (NaNs left out; NaN if all are), with
    the number of images."""
    per = [structure_stats(im).as_dict() for im in images]
    if not per:
        return {"images": 0}
    out: dict = {}
    for k in per[0]:
        v = np.array([p[k] for p in per], np.float64)
        out[k] = float(np.median(v[~np.isnan(v)])) if (~np.isnan(v)).any() else float("nan")
    out["images"] = len(per)
    return out


def jpeg_round_trip(img: np.ndarray, quality: int = JPEG_QUALITY) -> np.ndarray:
    """A uint8 (H, W, 3) image encoded as JPEG (PIL, `quality`, 4:2:0 chroma subsampling as in the
    real captures) and decoded again: a simulated frame as the camera's files store it."""
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(np.asarray(img, np.uint8)).save(buf, "JPEG", quality=quality, subsampling=2)
    buf.seek(0)
    return np.asarray(Image.open(buf).convert("RGB"))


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
    med = [float(np.nanmedian(arr[:, k])) if np.isfinite(arr[:, k]).any() else float("nan")
           for k in range(arr.shape[1])]       # a ring no frame reaches: NaN, without numpy's warning
    return {"rings_px": [list(r) for r in HALO_RINGS_PX], "median_luma": med, "images": len(profiles)}


__all__ = ["CLIP_LEVEL", "DARK_LEVEL", "HALO_RINGS_PX", "OUTER_RADIUS", "RADIUS_BINS", "luma",
           "image_stats", "detail", "halo_profile", "centre_distance", "dark_by_radius", "summarise",
           "summarise_halo", "blown_out", "StructureStats", "structure_stats", "blurred_gradient",
           "edge_fraction", "flat_noise", "far_percentiles", "lamp_offset", "summarise_structure",
           "jpeg_round_trip", "JPEG_QUALITY"]


#: `exposure_transfer`: bins of the first frame's luma (blurred), the reference bin its ratios are
#: relative to, and the fewest pixels a frame needs in a bin (in the reference bin) to count.
TRANSFER_BINS = (8.0, 12.0, 16.0, 20.0, 25.0, 32.0, 40.0, 50.0, 64.0, 80.0, 100.0, 128.0)
TRANSFER_MID = (40.0, 80.0)
TRANSFER_MIN_PIXELS = (200, 500)


def exposure_transfer(pairs: Iterable[tuple[np.ndarray, np.ndarray]],
                      bins: Sequence[float] = TRANSFER_BINS, mid: tuple[float, float] = TRANSFER_MID
                      ) -> dict:
    """How a camera's code values move between two captures of one view at different options (the
    default options and the converged auto modes): per pair, the luma of each frame blurred with σ
    `EDGE_SIGMA_PX` (noise and JPEG blocks out), pixels within `NEAR_LAMP_PX` of either frame's
    blown-out region left out; the ratio Y₂ / Y₁ pixel by pixel, its median over the pixels with
    Y₁ in `mid` (``mid_ratio``: how far the second condition brightened the frame), and per bin of
    Y₁ the median ratio over ``mid_ratio`` (``relative_ratio``). Over the pairs: the quartiles of
    ``mid_ratio`` and the median of each bin's relative ratio (None where no pair has enough pixels
    there). A tone curve code ∝ x^p moves every level by the same factor (the relative ratios all
    1); a toe that is linear near black moves the dark levels further (ratios above 1 in the dark
    bins), a shoulder or a clip compresses the bright ones (below 1)."""
    from scipy.ndimage import gaussian_filter

    lo_n, mid_n = TRANSFER_MIN_PIXELS
    per_bin: list[list[float]] = [[] for _ in range(len(bins) - 1)]
    mids: list[float] = []
    n = 0
    for first, second in pairs:
        n += 1
        y1, y2 = (gaussian_filter(luma(x), EDGE_SIGMA_PX) for x in (first, second))
        keep = np.ones(y1.shape, bool)
        for x in (first, second):
            dist = distance_from_blown(x)
            if dist is not None:
                keep &= dist > NEAR_LAMP_PX
        ratio = y2 / np.maximum(y1, 1.0)
        in_mid = keep & (y1 >= mid[0]) & (y1 < mid[1])
        if int(in_mid.sum()) < mid_n:
            continue
        r0 = float(np.median(ratio[in_mid]))
        mids.append(r0)
        for k in range(len(bins) - 1):
            m = keep & (y1 >= bins[k]) & (y1 < bins[k + 1])
            if int(m.sum()) >= lo_n:
                per_bin[k].append(float(np.median(ratio[m])) / r0)
    return {"bins": [[float(bins[k]), float(bins[k + 1])] for k in range(len(bins) - 1)],
            "relative_ratio": [float(np.median(v)) if v else None for v in per_bin],
            "pairs_per_bin": [len(v) for v in per_bin],
            "mid_ratio_quartiles": [float(q) for q in np.percentile(mids, [25, 50, 75])] if mids else None,
            "pairs": n, "pairs_used": len(mids)}
