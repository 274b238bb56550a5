"""Image processor: ADC output (black-subtracted DN) → 8-bit code values, under the camera options.

Stages, in order (each a function of (B, 3, H, W) tensors with per-sample (B, 1, 1, 1) parameters):

1. demosaic       bilinear RGGB interpolation (skipped for a three-value-per-pixel sensor)
2. colour         y = diag(wb(T)) · v / (white − black);  x = CCM · min(y, 1)   (white balance,
                  highlight clip, colour correction), then highlight desaturation
                  x ← x + h·(max_c x − x),  h = clamp((max_c y − knee) / (1 − knee), 0, 1):
                  a pixel whose brightest channel clips is rendered neutral, as camera processors
                  do (chroma suppression near saturation), whatever the options after it
3. backlight      x ← x · G,  G = clamp((Y_ref / Ȳ_local)^(s·bc), 1, G_max)   (shadow lifting)
4. tone curve     y = ((x + ε)^p − ε^p) / ((1 + ε)^p − ε^p),  p = 300 / (γ_ref · gamma)
                  (γ_ref = 3: the UVC reading gamma = 100·γ, y ≈ x^(1/γ); 300 → x^(1/3))
   noise filter   on w = (x + ε)^p, where shot noise is about even in code values: a separable
                  3×3 sigma filter (Lee 1983) applied `nr_passes` times; along each axis
                  w ← (w + Σ g_j·w_j) / (1 + Σ g_j) over the two neighbours j,
                  g_j = β·exp(−(255·(w_j − w))² / 2τ²): neighbours within a few τ are averaged,
                  one across an edge does not count; τ fitted to the real captures' flat-region
                  noise
5. YCbCr adjust   Y ← c·(Y + κ·(Y − blur(Y)) − ½) + ½ + brightness/255,  C ← (sat/64)·R(hue)·C,
                  c = contrast/50, κ = sharpen_max · sharpness/100 (unsharp mask on luma)
6. quantisation   code = floor(clamp(255·out + ½, 0, 255.5))

Stages 4–6 are affine after the power, so they are folded into one 3×3 matrix and offset per
sample (`post_coefficients`), plus the luma sharpening term.
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import torch
import torch.nn.functional as F

from glowsim.sensor.ops import blur121, blur121_valid, col, iop, mix
from glowsim.sensor.params import option

# A camera-RGB → linear-sRGB colour-correction matrix typical of small-pixel Bayer sensors
# (rows sum to 1, so neutral stays neutral). Assumed: the OV2740's is not published.
CCM_DEFAULT = ((1.70, -0.55, -0.15),
               (-0.30, 1.55, -0.25),
               (0.05, -0.60, 1.55))
# Raw channel response to a D65 white relative to green (the inverse of typical daylight white-
# balance gains of phone-class sensors, R ≈ 1.9×, B ≈ 1.6×). Assumed.
RAW_SENSITIVITY_DEFAULT = (0.52, 1.0, 0.62)
LUMA_601 = (0.299, 0.587, 0.114)
LUMA_709 = (0.2126, 0.7152, 0.0722)


def luma601(planes):
    """Rec. 601 luma Y = 0.299 R + 0.587 G + 0.114 B of channel-first planes (3, ...): a numpy
    array or a torch tensor, in its own dtype. The one form every luma of a frame is computed in
    (metering, the classical strategies' grey image, the image statistics)."""
    return LUMA_601[0] * planes[0] + LUMA_601[1] * planes[1] + LUMA_601[2] * planes[2]


@dataclass(frozen=True)
class IspConfig:
    white_balance: bool = True            # False: unit gains whatever the option says
    colour_correction: bool = True        # False: identity CCM (and raw = scene RGB)
    ccm: tuple[tuple[float, ...], ...] = CCM_DEFAULT
    raw_sensitivity: tuple[float, float, float] = RAW_SENSITIVITY_DEFAULT
    highlight_clip: bool = True           # clip white-balanced raw at 1 before the CCM, so a blown-
                                          # out white stays white (the real captures' lamp core)
    highlight_desaturation: bool = True   # blend colours toward neutral as the brightest white-
    highlight_knee: float = 0.85          # balanced raw channel rises from this level to clipping
    backlight: bool = True                # False: the backlight option does nothing
    blc_strength: float = 0.5             # s: the lifting exponent when the switch is on
    blc_reference: float = 0.18           # Y_ref: local mean level below which shadows are lifted
    blc_max_gain: float = 4.0             # G_max
    blc_block_px: int = 16                # the local mean is taken over blocks of this size (at 640 wide)
    tone_curve: bool = True               # False: linear output (gamma option ignored)
    tone_epsilon: float = 1e-3            # ε: keeps the curve's slope finite at black
    gamma_reference: float = 3.0          # γ at the default gamma option 300 (UVC: gamma = 100·γ)
    noise_filter: bool = True
    nr_threshold: float = 10.0            # τ, code values (calibrated: docs/sensor-model.md)
    nr_spread: float = 1.0                # β: weight of the 3×3 neighbours (1: box, 0.5: binomial)
    nr_passes: int = 2                    # the filter applied this many times (support 2·passes + 1)
    sharpen: bool = True
    sharpen_max: float = 1.5              # κ at sharpness 100
    reference_width: int = 640

    @property
    def camera_matrix(self) -> np.ndarray:
        """Linear sRGB → camera raw (per unit radiance): diag(sensitivity) · CCM⁻¹."""
        if not self.colour_correction:
            return np.eye(3)
        return np.diag(self.raw_sensitivity) @ np.linalg.inv(np.array(self.ccm, dtype=np.float64))

    @property
    def ccm_matrix(self) -> np.ndarray:
        return np.array(self.ccm, dtype=np.float64) if self.colour_correction else np.eye(3)


# ------------------------------------------------------------------------------------ demosaic
def demosaic_rggb(v: torch.Tensor) -> torch.Tensor:
    """Bilinear demosaic of RGGB planes (B, 4, h + 2, w + 2) (R, Gr, Gb, B) → (B, 3, 2h, 2w).

    Each output pixel interpolates its missing colours from the nearest sites of that colour. The
    outer ring of 2×2 blocks, which lacks neighbours, is consumed: the sensor carries a margin (as
    real sensors carry extra pixels for demosaicking), so there are no edge special cases.
    """
    b, _, hp, wp = v.shape
    h, w = hp - 2, wp - 2
    r, gr, gb, bl = v.unbind(1)

    def at(p: torch.Tensor, di: int, dj: int) -> torch.Tensor:
        return p[:, 1 + di:1 + di + h, 1 + dj:1 + dj + w]

    out = v.new_empty(b, 3, h, 2, w, 2)
    o = out.permute(1, 3, 5, 0, 2, 4)                    # o[c, i, j] is the (B, h, w) plane
    rh = at(r, 0, 0) + at(r, 0, 1)                        # horizontal pairs, reused below
    o[0, 0, 0] = at(r, 0, 0)
    o[0, 0, 1] = rh * 0.5
    o[0, 1, 0] = (at(r, 0, 0) + at(r, 1, 0)) * 0.5
    o[0, 1, 1] = (rh + at(r, 1, 0) + at(r, 1, 1)) * 0.25
    o[1, 0, 0] = (at(gb, -1, 0) + at(gb, 0, 0) + at(gr, 0, -1) + at(gr, 0, 0)) * 0.25
    o[1, 0, 1] = at(gr, 0, 0)
    o[1, 1, 0] = at(gb, 0, 0)
    o[1, 1, 1] = (at(gr, 0, 0) + at(gr, 1, 0) + at(gb, 0, 0) + at(gb, 0, 1)) * 0.25
    o[2, 0, 0] = (at(bl, -1, -1) + at(bl, -1, 0) + at(bl, 0, -1) + at(bl, 0, 0)) * 0.25
    o[2, 0, 1] = (at(bl, -1, 0) + at(bl, 0, 0)) * 0.5
    o[2, 1, 0] = (at(bl, 0, -1) + at(bl, 0, 0)) * 0.5
    o[2, 1, 1] = at(bl, 0, 0)
    return out.view(b, 3, 2 * h, 2 * w)


def demosaic(v: torch.Tensor, cfa: str | None) -> torch.Tensor:
    """Black-subtracted DN samples with the sensor margin → (B, 3, ·, ·) colour image. A
    three-value-per-pixel sensor (cfa None) is passed through."""
    if cfa is None:
        return v
    if cfa != "rggb":
        raise ValueError(f"no demosaic for colour filter array {cfa!r}")
    return demosaic_rggb(v)


# ------------------------------------------------------------------------------ white balance
WB_OPTION = option("white_balance")


def _colour():
    """colour-science, imported without its warnings about optional packages."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import colour
    return colour


def illuminant_gains(xy: np.ndarray, camera_matrix: np.ndarray) -> np.ndarray:
    """White-balance gains (N, 3), green 1, that make illuminants of CIE 1931 chromaticity `xy`
    (N, 2) neutral: the illuminant's camera-raw colour w = M_cam · RGB_sRGB(XYZ(xy)), and the von
    Kries scaling 1/w, normalised to green. The rule of every white-balance setting's gains."""
    xy = np.atleast_2d(np.asarray(xy, dtype=np.float64))
    xyz = np.stack([xy[:, 0] / xy[:, 1], np.ones(len(xy)), (1 - xy[:, 0] - xy[:, 1]) / xy[:, 1]], 1)
    rgb = xyz @ np.asarray(_colour().RGB_COLOURSPACES["sRGB"].matrix_XYZ_to_RGB).T
    raw = rgb @ np.asarray(camera_matrix).T
    gains = 1.0 / raw
    return gains / gains[:, 1:2]


@lru_cache(maxsize=8)
def _wb_table(camera_matrix: tuple[tuple[float, ...], ...]) -> np.ndarray:
    """Gains (N, 3) for each white-balance setting on the device grid, green gain 1.

    The assumed illuminant at setting T has the chromaticity of the Planckian locus at T (Kang
    et al. 2002, via colour-science); the gains are `illuminant_gains` of it.
    """
    temps = np.arange(WB_OPTION.lo, WB_OPTION.hi + 1, WB_OPTION.step, dtype=np.float64)
    return illuminant_gains(_colour().temperature.CCT_to_xy_Kang2002(temps), camera_matrix)


def wb_raw_white(cfg: IspConfig) -> np.ndarray:
    """(N, 3) raw colour of the illuminant each white-balance setting assumes (green 1)."""
    return 1.0 / _wb_table(_key(cfg.camera_matrix))


def wb_gains(temperature: torch.Tensor, cfg: IspConfig) -> torch.Tensor:
    """(B,) colour temperatures (K) → (B, 3) gains, linear between grid points (differentiable)."""
    if not cfg.white_balance:
        return torch.ones(temperature.shape[0], 3, dtype=temperature.dtype, device=temperature.device)
    table = torch.as_tensor(_wb_table(_key(cfg.camera_matrix)), dtype=temperature.dtype,
                            device=temperature.device)
    pos = ((temperature - WB_OPTION.lo) / WB_OPTION.step).clamp(0, table.shape[0] - 1)
    i0 = pos.detach().floor().long().clamp(max=table.shape[0] - 2)
    frac = (pos - i0.to(pos.dtype)).unsqueeze(1)
    return table[i0] * (1 - frac) + table[i0 + 1] * frac


def _key(m: np.ndarray) -> tuple[tuple[float, ...], ...]:
    return tuple(tuple(float(x) for x in row) for row in m)


def colour_coefficients(temperature: torch.Tensor, cfg: IspConfig, signal_range: float,
                        override: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
    """(B, 3, 3) matrix from black-subtracted DN to linear sRGB, CCM · diag(gains) / range, and the
    (B, 3) offset ε that the tone curve needs (folded in here to save a pass). Rows of `override`
    (B, 3) that are not NaN replace the gains of the temperature (auto white balance)."""
    g = wb_gains(temperature, cfg)
    if override is not None and cfg.white_balance:
        g = torch.where(torch.isnan(override), g, override.to(g.dtype))
    g = g / signal_range
    ccm = torch.as_tensor(cfg.ccm_matrix, dtype=temperature.dtype, device=temperature.device)
    eps = tone_epsilon(cfg)
    off = torch.full((temperature.shape[0], 3), eps, dtype=temperature.dtype, device=temperature.device)
    if cfg.highlight_clip:
        return g, off
    return ccm.unsqueeze(0) * g.unsqueeze(1), off


def colour_forward(v: torch.Tensor, m: torch.Tensor, off: torch.Tensor, cfg: IspConfig,
                   ip: bool = False) -> torch.Tensor:
    """Demosaicked DN (B, 3, H, W) → x + ε, x linear sRGB clipped to [0, 1] (the ADC's white)."""
    eps = tone_epsilon(cfg)
    if not cfg.highlight_clip:
        return iop(mix(v, m, off), ip, "clamp", eps, 1.0 + eps)
    y = v * m.view(-1, 3, 1, 1)               # m holds the gains: white-balanced raw, 1 = clipping
    h = highlight_weight(y, cfg, ip) if cfg.highlight_desaturation else None
    y = iop(y, ip, "clamp_max", 1.0)          # clip before the CCM: a clipped white stays white
    ccm = torch.as_tensor(cfg.ccm_matrix, dtype=v.dtype, device=v.device)
    x = iop(mix(y, ccm.expand(v.shape[0], 3, 3), off), ip, "clamp", eps, 1.0 + eps)
    if h is None:
        return x
    # toward neutral at the brightest channel's level: partly clipped pixels (one channel at the
    # ADC's or the white balance's limit, the others not) would otherwise take a false colour
    if ip:         # the same x + h·(max − x), in one buffer (IEEE + and · commute: same bits)
        return torch.sub(x.amax(1, keepdim=True), x).mul_(h).add_(x)
    return x + h * (x.amax(1, keepdim=True) - x)


def highlight_weight(y: torch.Tensor, cfg: IspConfig, ip: bool = False) -> torch.Tensor:
    """(B, 1, H, W) highlight desaturation weight from white-balanced raw y (1 = clipping):
    0 below `highlight_knee`, rising linearly to 1 where the brightest channel clips. `ip`: the
    same arithmetic in the fresh maximum's buffer."""
    knee = cfg.highlight_knee
    top = y.amax(1, keepdim=True)
    if ip:
        return top.sub_(knee).div_(1.0 - knee).clamp_(0.0, 1.0)
    return ((top - knee) / (1.0 - knee)).clamp(0.0, 1.0)


# -------------------------------------------------------------------------- backlight compensation
def backlight_gain(x: torch.Tensor, expo: torch.Tensor, cfg: IspConfig) -> torch.Tensor:
    """(B, 1, H, W) local gain that lifts regions whose local mean luma is below Y_ref.

    Ȳ is the linear Rec. 709 luma averaged over blocks of `blc_block_px` and smoothed;
    G = clamp((Y_ref / (Ȳ + 1e-4))^expo, 1, G_max), computed per block and upsampled
    bilinearly. expo (B,) = blc_strength · backlight_compensation.
    """
    b, _, h, w = x.shape
    block = max(1, round(cfg.blc_block_px * w / cfg.reference_width))
    wts = torch.tensor([LUMA_709], dtype=x.dtype, device=x.device).expand(b, 1, 3)
    low = F.avg_pool2d(x, block, stride=block, ceil_mode=True) if block > 1 else x
    low = blur121(blur121(mix(low, wts)))
    g = torch.exp(col(expo) * torch.log(cfg.blc_reference / (low + 1e-4)))
    g = g.clamp(1.0, cfg.blc_max_gain)
    if g.shape[-2:] != (h, w):
        g = F.interpolate(g, size=(h, w), mode="bilinear", align_corners=False)
    return g


def backlight_forward(x: torch.Tensor, expo: torch.Tensor, cfg: IspConfig, ip: bool = False
                      ) -> torch.Tensor:
    """Apply the backlight gain to x + ε (B, 3, H, W), keeping it within [ε, 1 + ε]."""
    if not cfg.backlight:
        return x
    x = iop(x, ip, "mul", backlight_gain(x, expo, cfg))
    return iop(x, ip, "clamp_max", 1.0 + tone_epsilon(cfg))


# ---------------------------------------------------------------------------------- tone curve
def tone_epsilon(cfg: IspConfig) -> float:
    return cfg.tone_epsilon if cfg.tone_curve else 0.0


def tone_exponent(gamma: torch.Tensor, cfg: IspConfig) -> torch.Tensor:
    """p = 1 / (gamma_reference · gamma/300); with the UVC reading γ_ref = 3, p = 100/gamma:
    300 → 1/3, 100 → 1 (linear), 500 → 1/5. Higher gamma lifts the midtones."""
    if not cfg.tone_curve:
        return torch.ones_like(gamma)
    return 300.0 / (cfg.gamma_reference * gamma)


def tone_power(x: torch.Tensor, p: torch.Tensor, cfg: IspConfig, ip: bool = False) -> torch.Tensor:
    """w = (x + ε)^p = exp(p·log(x + ε)) of the ε-offset image; the rest of the tone curve is
    affine (`tone_affine`) and folded into the output matrix."""
    if not cfg.tone_curve:
        return x
    return iop(iop(iop(x, ip, "log"), ip, "mul", col(p)), ip, "exp")


def _sigma_pass(w: torch.Tensor, b: float, k: float, dim: int, ip: bool = False) -> torch.Tensor:
    """One 3-tap sigma-filter pass along ``dim`` (-1: W, -2: H), edges replicated: each neighbour
    counts with weight β·exp(k·(255·Δ)²), Δ its difference from the centre.

    ``ip``: the no-grad path, same bits. A pair of neighbours shares its weight (the upper
    neighbour's Δ of pixel i is, negated, the lower neighbour's Δ of pixel i + 1, and squaring
    drops the sign exactly), so the weights are computed once per pair, n − 1 along ``dim``, and
    both sides read them shifted; at the replicated edges Δ = 0 and the weight is β. Half the
    exponentials of the grad path, which computes each side's own (the capture's costliest step).
    """
    n = w.shape[dim]
    p = F.pad(w, (1, 1, 0, 0) if dim == -1 else (0, 0, 1, 1), mode="replicate")
    lo, hi = p.narrow(dim, 0, n), p.narrow(dim, 2, n)
    if not ip:
        g_lo = torch.exp((lo - w).square() * k) * b
        g_hi = torch.exp((hi - w).square() * k) * b
        return (w + g_lo * lo + g_hi * hi) / (1.0 + g_lo + g_hi)
    shape = list(w.shape)
    shape[dim] = n + 1
    g = w.new_empty(shape)                             # g[j]: the weight of the pair (j − 1, j)
    g.narrow(dim, 0, 1).fill_(b)
    g.narrow(dim, n, 1).fill_(b)
    torch.sub(w.narrow(dim, 1, n - 1), w.narrow(dim, 0, n - 1), out=g.narrow(dim, 1, n - 1))
    g.narrow(dim, 1, n - 1).square_().mul_(k).exp_().mul_(b)
    g_lo, g_hi = g.narrow(dim, 0, n), g.narrow(dim, 1, n)
    den = (g_lo + 1.0).add_(g_hi)
    num = torch.mul(g_lo, lo).add_(w).add_(torch.mul(g_hi, hi))
    return num.div_(den)


def noise_filter(w: torch.Tensor, cfg: IspConfig, ip: bool = False) -> torch.Tensor:
    """The image processor's spatial noise filter on the power-law image w (B, 3, H, W), edges
    replicated (module docstring, stage 4): a separable 3 × 3 sigma filter, each neighbour
    weighted by how close it is to the centre, so a neighbour across an edge does not count.
    Differentiable; the identity when off."""
    if not cfg.noise_filter or cfg.nr_threshold <= 0 or w.shape[-1] < 3 or w.shape[-2] < 3:
        return w
    b = float(cfg.nr_spread)
    k = -(255.0 ** 2) / (2.0 * cfg.nr_threshold ** 2)
    for _ in range(int(cfg.nr_passes)):
        w = _sigma_pass(_sigma_pass(w, b, k, -1, ip), b, k, -2, ip)
    return w


def tone_affine(p: torch.Tensor, cfg: IspConfig) -> tuple[torch.Tensor, torch.Tensor]:
    """(a, b) with y = a·w − b mapping [0, 1] onto [0, 1]."""
    if not cfg.tone_curve:
        return torch.ones_like(p), torch.zeros_like(p)
    e = cfg.tone_epsilon
    lo = e ** p
    a = 1.0 / ((1.0 + e) ** p - lo)
    return a, a * lo


# ------------------------------------------------------------------------- YCbCr adjustments
_RGB2YCC = torch.tensor([[0.299, 0.587, 0.114],
                         [-0.299 / 1.772, -0.587 / 1.772, 0.886 / 1.772],
                         [0.701 / 1.402, -0.587 / 1.402, -0.114 / 1.402]], dtype=torch.float64)
_YCC2RGB = torch.linalg.inv(_RGB2YCC)


def post_coefficients(opts: dict[str, torch.Tensor], a: torch.Tensor, b: torch.Tensor, cfg: IspConfig
                      ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """The tone-curve affine part, the YCbCr adjustments, sharpening and the 8-bit scale folded
    into (P (B, 3, 3), o (B, 3), κ' (B,)) with

        code = P·w + o − κ'·blur₁₂₁(Y_w)·(1, 1, 1)ᵀ,   Y_w = luma₆₀₁ · w

    for w = (x + ε)^p. This equals 255·out + ½ for out of the module docstring: the YCbCr adjust
    is A = T⁻¹·diag(c, sat·R(hue))·T with A·1 = c·1 (white is pure luma), so the tone offset −b
    becomes −b·c on each channel, and the unsharp term κ·c·a·(Y_w − blur Y_w) splits into a
    rank-one update of P and the blur term.
    """
    contrast, saturation, hue, brightness = (opts[k] for k in ("contrast", "saturation", "hue", "brightness"))
    dt, dev = contrast.dtype, contrast.device
    fwd, inv = _RGB2YCC.to(dev, dt), _YCC2RGB.to(dev, dt)
    c = contrast / 50.0
    th = hue * (math.pi / 180.0)
    cos, sin = torch.cos(th) * saturation / 64.0, torch.sin(th) * saturation / 64.0
    zero = torch.zeros_like(c)
    d = torch.stack([torch.stack([c, zero, zero], -1),
                     torch.stack([zero, cos, -sin], -1),
                     torch.stack([zero, sin, cos], -1)], -2)            # (B, 3, 3) in YCbCr
    p = (inv @ d @ fwd) * (255.0 * a).view(-1, 1, 1)
    off = 255.0 * (0.5 * (1.0 - c) + brightness / 255.0 - b * c) + 0.5
    off = off.unsqueeze(-1).expand(-1, 3)
    if not cfg.sharpen:
        return p, off, torch.zeros_like(c)
    kappa = (cfg.sharpen_max / 100.0) * opts["sharpness"] * c * a * 255.0
    luma = torch.tensor(LUMA_601, dtype=dt, device=dev)
    p = p + kappa.view(-1, 1, 1) * luma.view(1, 1, 3)
    return p, off, kappa / 16.0


def post_forward(w: torch.Tensor, p: torch.Tensor, off: torch.Tensor, kappa: torch.Tensor,
                 margin: int, ip: bool = False, sharpen: bool = True) -> torch.Tensor:
    """Power-law image w (B, 3, H + 2m, W + 2m) → code values (B, 3, H, W) in [0, 255.5], before
    the final floor; m = margin ≥ 1 supplies the blur's neighbours."""
    out = mix(w, p, off)
    m = margin
    out = out[..., m:out.shape[-2] - m, m:out.shape[-1] - m]
    if sharpen:
        luma = torch.tensor([LUMA_601], dtype=w.dtype, device=w.device).expand(w.shape[0], 1, 3)
        y = mix(w, luma)
        y = y[..., m - 1:y.shape[-2] - m + 1, m - 1:y.shape[-1] - m + 1]
        out = iop(out, ip, "sub", iop(blur121_valid(y), ip, "mul", col(kappa)))
    return iop(out, ip, "clamp", 0.0, 255.5)
