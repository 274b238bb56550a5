"""Optics: veiling glare (a point-spread function with a sharp core, a heavy tail near it and a
wide, low halo, applied by FFT convolution) and lens vignetting. Both are linear in the scene
radiance and independent of the camera options, so `Camera.prepare` applies them once per view.

Shapes: images are (3, H, W) tensors of linear radiance; lengths are in pixels of the image at
hand, scaled from the 640-pixel-wide reference by `width / reference_width` so the PSF has the
same angular size at any resolution.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import torch


@dataclass(frozen=True)
class OpticsConfig:
    """Lens model. Lengths are pixels at `reference_width` (the D435 RGB stream at 640×480)."""

    glare: bool = True
    glare_fraction: float = 0.05     # η: share of the light spread into the tail (veiling glare index)
    glare_core_px: float = 3.0       # r0: radius where the tail turns from flat into a power law
    glare_exponent: float = 2.5      # β: the tail falls as r^-β (ISO 9358 glare spread ~ r^-2..-3)
    glare_tint: tuple[float, float, float] = (1.0, 1.0, 1.0)  # η per raw channel R, G, B, relative
    # the wide halo: a second glare component with its own share η_h and radius (light scattered
    # across the frame by the cover window and the lens barrel, rather than near the source)
    halo_fraction: float = 0.0       # η_h: share of the light in the halo (0: no halo)
    halo_px: float = 150.0           # r_h: the halo's radius, where it turns into its power law
    halo_exponent: float = 3.0       # β_h: the halo falls as r^-β_h beyond r_h
    blur_sigma_px: float = 0.5       # σ of the sharp Gaussian core (lens MTF); 0 = a delta
    vignetting: bool = True
    vignetting_exponent: float = 2.0  # relative illumination cos^n θ after lens-shading correction
    focal_px: float = 615.0          # D435 RGB focal length at 640×480 (also in render meta.json)
    reference_width: int = 640


def psf_kernel(h: int, w: int, cfg: OpticsConfig, dtype: torch.dtype = torch.float64) -> torch.Tensor:
    """The PSF of each raw channel sampled on the wrapped (2h, 2w) FFT grid: (3, 2h, 2w), each
    summing to 1.

    PSF_c(r) = (1 − η_c − η_h,c)·N(r; σ) + η_c·T(r; r0, β) / ΣT + η_h,c·T(r; r_h, β_h) / ΣT_h,
    T(r; r0, β) = (1 + (r/r0)²)^(−β/2),   η_c = η·tint_c,   η_h,c = η_h·tint_c

    Entry [i, j] holds the PSF at offset (i or i − 2h, j or j − 2w), so a circular convolution of
    a zero-padded (2h, 2w) image equals the linear convolution on the (h, w) frame.
    """
    s = w / cfg.reference_width
    r2 = _wrapped_r2(h, w, dtype)
    sigma = cfg.blur_sigma_px * s
    if sigma > 0:
        core = torch.exp(-0.5 * r2 / sigma**2)
    else:
        core = (r2 == 0).to(dtype)
    core = core / core.sum()
    if not cfg.glare or (cfg.glare_fraction <= 0 and cfg.halo_fraction <= 0):
        return core.expand(3, -1, -1)

    def part(fraction: float, radius: float, exponent: float) -> tuple[torch.Tensor, torch.Tensor]:
        r0 = max(radius * s, 1e-3)
        tail = (1.0 + r2 / r0**2) ** (-0.5 * exponent)
        eta = torch.tensor([fraction * t for t in cfg.glare_tint], dtype=dtype).clamp(0, 1)
        return eta.view(3, 1, 1), tail / tail.sum()

    eta, tail = part(cfg.glare_fraction, cfg.glare_core_px, cfg.glare_exponent)
    if cfg.halo_fraction <= 0:
        return (1.0 - eta) * core + eta * tail
    eta_h, halo = part(cfg.halo_fraction, cfg.halo_px, cfg.halo_exponent)
    if float((eta + eta_h).max()) > 1.0:
        raise ValueError(f"glare_fraction + halo_fraction (times the tint) is "
                         f"{float((eta + eta_h).max()):.3g}; the two shares must sum to at most 1")
    return (1.0 - eta - eta_h) * core + eta * tail + eta_h * halo


@lru_cache(maxsize=2)   # ~30 MB each at 640×480
def _kernel_rfft(h: int, w: int, cfg: OpticsConfig, device: str) -> torch.Tensor:
    return torch.fft.rfft2(psf_kernel(h, w, cfg).to(device))


def apply_psf(img: torch.Tensor, cfg: OpticsConfig) -> torch.Tensor:
    """Convolve (3, H, W) radiance with each channel's PSF (float64 FFT, clamped at 0, input dtype).

    Light the PSF carries outside the frame is lost, as on a real sensor; light from outside the
    field of view is not in the render and so cannot scatter in.
    """
    _check_chw(img)
    if not cfg.glare and cfg.blur_sigma_px <= 0:
        return img
    c, h, w = img.shape
    kf = _kernel_rfft(h, w, cfg, str(img.device))
    x = img.to(torch.float64)
    spec = torch.fft.rfft2(x, s=(2 * h, 2 * w))
    out = torch.fft.irfft2(spec * kf, s=(2 * h, 2 * w))[:, :h, :w]
    # FFT round-off leaves tiny negative values far from bright sources; radiance is non-negative.
    return out.clamp_min(0.0).to(img.dtype)


def relative_illumination(h: int, w: int, cfg: OpticsConfig, focal_px: float | None = None,
                          dtype: torch.dtype = torch.float32) -> torch.Tensor:
    """(H, W) vignetting factor cos^n θ with tan θ = r / f, r from the image centre (1 there)."""
    if not cfg.vignetting or cfg.vignetting_exponent == 0:
        return torch.ones(h, w, dtype=dtype)
    f = (focal_px if focal_px is not None else cfg.focal_px * w / cfg.reference_width)
    y = torch.arange(h, dtype=torch.float64) - (h - 1) / 2
    x = torch.arange(w, dtype=torch.float64) - (w - 1) / 2
    tan2 = (y[:, None] ** 2 + x[None, :] ** 2) / f**2
    return ((1.0 + tan2) ** (-0.5 * cfg.vignetting_exponent)).to(dtype)


def optics_forward(radiance: torch.Tensor, cfg: OpticsConfig,
                   focal_px: float | None = None) -> torch.Tensor:
    """Sensor-plane irradiance (up to the radiometric constant): PSF, then vignetting."""
    _check_chw(radiance)
    out = apply_psf(radiance, cfg)
    v = relative_illumination(radiance.shape[1], radiance.shape[2], cfg, focal_px, radiance.dtype)
    return out * v.to(radiance.device)


def glare_energy_within(radius_px: float, cfg: OpticsConfig, h: int = 480, w: int = 640,
                        channel: int = 1) -> float:
    """Share of a point's light (raw channel 0 R, 1 G, 2 B) landing within `radius_px` of it."""
    k = psf_kernel(h, w, cfg)[channel]
    return float(k[_wrapped_r2(h, w, torch.float64) <= radius_px**2].sum())


def _wrapped_r2(h: int, w: int, dtype: torch.dtype) -> torch.Tensor:
    """Squared distance of each cell of the (2h, 2w) FFT grid from offset 0, with wrap-around."""
    dy = torch.arange(2 * h, dtype=dtype)
    dy = torch.where(dy < h, dy, dy - 2 * h)
    dx = torch.arange(2 * w, dtype=dtype)
    dx = torch.where(dx < w, dx, dx - 2 * w)
    return dy[:, None] ** 2 + dx[None, :] ** 2


def _check_chw(img: torch.Tensor) -> None:
    if img.ndim != 3 or img.shape[0] != 3:
        raise ValueError(f"expected a (3, H, W) image, got shape {tuple(img.shape)}")


__all__ = ["OpticsConfig", "psf_kernel", "apply_psf", "relative_illumination", "optics_forward",
           "glare_energy_within"]
