"""Small tensor helpers shared by the sensor stages.

The per-capture stages are written once and run two ways: out of place (autograd, the
differentiable path) or in place (`ip=True`, the fast no-grad path, about twice as fast on CPU
because it allocates nothing). Both perform the same arithmetic in the same order, so their
results are bit-identical; `iop` picks the variant.
"""
from __future__ import annotations

import torch


def iop(x: torch.Tensor, ip: bool, name: str, *args, **kwargs) -> torch.Tensor:
    """`x.name_(*args)` when `ip`, else `x.name(*args)` (e.g. iop(x, ip, "clamp", 0, 1))."""
    return getattr(x, name + "_")(*args, **kwargs) if ip else getattr(x, name)(*args, **kwargs)


def iminimum(x: torch.Tensor, other: torch.Tensor, ip: bool) -> torch.Tensor:
    """Elementwise minimum with a broadcast tensor, in place when `ip`."""
    return torch.minimum(x, other, out=x) if ip else torch.minimum(x, other)


def ste_round(x: torch.Tensor, ip: bool = False) -> torch.Tensor:
    """round(x) forward (half to even); identity gradient backward (straight-through)."""
    if x.requires_grad:
        return x + (torch.round(x) - x).detach()
    return iop(x, ip, "round")


def ste_floor(x: torch.Tensor, ip: bool = False) -> torch.Tensor:
    """floor(x) forward; identity gradient backward."""
    if x.requires_grad:
        return x + (torch.floor(x) - x).detach()
    return iop(x, ip, "floor")


def col(t: torch.Tensor) -> torch.Tensor:
    """A (B,) per-sample parameter as (B, 1, 1, 1), to broadcast against (B, C, H, W)."""
    return t.view(-1, 1, 1, 1)


def mix(x: torch.Tensor, m: torch.Tensor, offset: torch.Tensor | None = None) -> torch.Tensor:
    """Per-sample colour matrix: out[b] = m[b] @ x[b] (+ offset[b]) for x (B, C, H, W), m (B, K, C),
    offset (B, K); returns (B, K, H, W)."""
    b, c, h, w = x.shape
    flat = x.reshape(b, c, h * w)
    out = torch.bmm(m, flat) if offset is None else torch.baddbmm(offset.unsqueeze(-1), m, flat)
    return out.view(b, m.shape[1], h, w)


def blur121_valid(y: torch.Tensor) -> torch.Tensor:
    """Separable [1, 2, 1] ⊗ [1, 2, 1] sum (not normalised) over the valid region: (..., H, W) →
    (..., H − 2, W − 2)."""
    # In-place adds on fresh sums are autograd-safe (addition saves nothing for backward).
    t = y[..., :-2] + y[..., 2:]
    t.add_(y[..., 1:-1], alpha=2)
    u = t[..., :-2, :] + t[..., 2:, :]
    return u.add_(t[..., 1:-1, :], alpha=2)


def blur121(x: torch.Tensor) -> torch.Tensor:
    """Normalised [1, 2, 1]/4 blur along H and W of (B, C, H, W), edges replicated."""
    if x.shape[-1] < 2 or x.shape[-2] < 2:
        return x
    p = torch.nn.functional.pad(x, (1, 1, 1, 1), mode="replicate")
    return blur121_valid(p) * (1.0 / 16.0)
