"""The normalizing flow on detector features, as in "Making the Flow Glow" (RealNVP-style).

x (D,) → standardise with stored mean/std → 10 affine coupling layers on alternating halves →
z ~ N(0, I). Each coupling conditions on one half `a` and transforms the other half `b`:

    h = ReLU(W2 · ReLU(W1 · a))            two shared ReLU linear layers
    s = c · tanh(Wα · h)                    log-scale α, bounded by a learnable scalar c
    t = Wβ · h                              shift β
    b' = b · exp(s) + t,   log|det J| += Σ s

Even layers transform the second half given the first, odd layers the reverse. The heads start at
zero, so a fresh flow is the identity (after standardisation).

    log p(x) = log N(z; 0, I) + Σ_layers Σ s − Σ log std

(the last term is the Jacobian of the standardisation, so p is a density over raw features).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import torch
from torch import Tensor, nn


@dataclass(frozen=True)
class FlowConfig:
    dim: int = 256
    hidden: int = 256
    layers: int = 10

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @staticmethod
    def from_dict(d: dict[str, Any]) -> "FlowConfig":
        return FlowConfig(**{k: v for k, v in d.items() if k in FlowConfig.__dataclass_fields__})


class AffineCoupling(nn.Module):
    """One affine coupling layer; `flip` chooses which half is transformed."""

    def __init__(self, dim: int, hidden: int, flip: bool) -> None:
        super().__init__()
        self.flip = flip
        self.n_a = dim // 2 if not flip else dim - dim // 2   # size of the conditioning half
        n_b = dim - self.n_a
        self.shared = nn.Sequential(nn.Linear(self.n_a, hidden), nn.ReLU(),
                                    nn.Linear(hidden, hidden), nn.ReLU())
        self.alpha = nn.Linear(hidden, n_b)
        self.beta = nn.Linear(hidden, n_b)
        self.c = nn.Parameter(torch.ones(1))
        for head in (self.alpha, self.beta):
            nn.init.zeros_(head.weight)
            nn.init.zeros_(head.bias)

    def _split(self, x: Tensor) -> tuple[Tensor, Tensor]:
        if self.flip:
            return x[:, -self.n_a:], x[:, :-self.n_a]
        return x[:, :self.n_a], x[:, self.n_a:]

    def _join(self, a: Tensor, b: Tensor) -> Tensor:
        return torch.cat([b, a], dim=1) if self.flip else torch.cat([a, b], dim=1)

    def _st(self, a: Tensor) -> tuple[Tensor, Tensor]:
        h = self.shared(a)
        return self.c * torch.tanh(self.alpha(h)), self.beta(h)

    def forward(self, x: Tensor) -> tuple[Tensor, Tensor]:
        a, b = self._split(x)
        s, t = self._st(a)
        return self._join(a, b * torch.exp(s) + t), s.sum(dim=1)

    def inverse(self, y: Tensor) -> Tensor:
        a, b = self._split(y)
        s, t = self._st(a)
        return self._join(a, (b - t) * torch.exp(-s))


class FeatureFlow(nn.Module):
    """Density model p(F(I)) over `(B, D)` detector features; see the module docstring."""

    def __init__(self, config: FlowConfig | None = None) -> None:
        super().__init__()
        self.config = config or FlowConfig()
        d = self.config.dim
        self.couplings = nn.ModuleList(
            AffineCoupling(d, self.config.hidden, flip=bool(i % 2)) for i in range(self.config.layers))
        self.register_buffer("feat_mean", torch.zeros(d))
        self.register_buffer("feat_std", torch.ones(d))
        # Mean held-out log-likelihood, set by training: the reference that makes p usable as a
        # number (p itself underflows in 256 dimensions); see gradient.py, mode "p".
        self.register_buffer("ref_log_prob", torch.zeros(()))

    def set_standardisation(self, features: Tensor, rel_floor: float = 1e-2) -> None:
        """Store the per-dimension mean and std of training features `(N, D)`.

        The std is floored at `rel_floor` × the mean std: a feature that is (nearly) constant on the
        training data (a ReLU channel that never fires) would otherwise get a near-zero std, a
        spuriously high density and, on any image where it does fire, unbounded gradients.
        """
        std = features.std(dim=0)
        floor = max(float(std.mean()) * rel_floor, 1e-8)
        self.feat_mean.copy_(features.mean(dim=0))
        self.feat_std.copy_(std.clamp(min=floor))

    def forward(self, x: Tensor) -> tuple[Tensor, Tensor]:
        """x `(B, D)` raw features → (z `(B, D)`, log|det ∂z/∂x| `(B,)`)."""
        self._check(x)
        z = (x - self.feat_mean) / self.feat_std
        logdet = -torch.log(self.feat_std).sum().expand(x.shape[0])
        for layer in self.couplings:
            z, ld = layer(z)
            logdet = logdet + ld
        return z, logdet

    def inverse(self, z: Tensor) -> Tensor:
        """z `(B, D)` → x `(B, D)`, the exact inverse of `forward`."""
        self._check(z)
        for layer in reversed(self.couplings):
            z = layer.inverse(z)
        return z * self.feat_std + self.feat_mean

    def log_prob(self, x: Tensor) -> Tensor:
        """log p(x) `(B,)` in nats."""
        z, logdet = self(x)
        base = -0.5 * (z * z).sum(dim=1) - 0.5 * z.shape[1] * math.log(2 * math.pi)
        return base + logdet

    def sample(self, n: int, generator: torch.Generator | None = None) -> Tensor:
        z = torch.randn(n, self.config.dim, generator=generator, dtype=self.feat_mean.dtype,
                        device=self.feat_mean.device)
        return self.inverse(z)

    def _check(self, x: Tensor) -> None:
        if x.ndim != 2 or x.shape[1] != self.config.dim:
            raise ValueError(f"flow expects features of shape (B, {self.config.dim}), "
                             f"got {tuple(x.shape)}")

    def frozen(self) -> "FeatureFlow":
        self.eval()
        for p in self.parameters():
            p.requires_grad_(False)
        return self
