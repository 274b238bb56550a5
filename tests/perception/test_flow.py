"""The normalizing flow: invertibility, log-determinant against a brute-force Jacobian, density."""
from __future__ import annotations

import pytest
import torch

from glowsim.perception.flow import AffineCoupling, FeatureFlow, FlowConfig


def _random_flow(dim: int = 6, hidden: int = 8, layers: int = 10, seed: int = 0) -> FeatureFlow:
    """A flow with non-zero heads and standardisation, so every term of the log-det is exercised."""
    gen = torch.Generator().manual_seed(seed)
    flow = FeatureFlow(FlowConfig(dim=dim, hidden=hidden, layers=layers)).double()
    with torch.no_grad():
        for p in flow.parameters():
            p.copy_(torch.randn(p.shape, generator=gen, dtype=p.dtype) * 0.5)
        flow.set_standardisation(torch.randn(50, dim, generator=gen, dtype=torch.float64) * 3 + 1)
    return flow


def test_forward_inverse_roundtrip():
    flow = _random_flow()
    x = torch.randn(7, 6, dtype=torch.float64)
    z, _ = flow(x)
    assert torch.allclose(flow.inverse(z), x, atol=1e-10)
    assert torch.allclose(flow(flow.inverse(z))[0], z, atol=1e-10)


@pytest.mark.parametrize("dim", [5, 6])   # odd dimension: the two halves differ in size
def test_logdet_matches_bruteforce_jacobian(dim):
    flow = _random_flow(dim=dim, seed=dim)
    x = torch.randn(3, dim, dtype=torch.float64)
    _, logdet = flow(x)
    for i in range(x.shape[0]):
        jac = torch.autograd.functional.jacobian(lambda v: flow(v[None])[0][0], x[i])
        sign, logabs = torch.linalg.slogdet(jac)
        assert sign != 0
        assert torch.allclose(logabs, logdet[i], atol=1e-9), (logabs, logdet[i])


def test_log_prob_is_base_plus_logdet():
    flow = _random_flow()
    x = torch.randn(4, 6, dtype=torch.float64)
    z, logdet = flow(x)
    base = torch.distributions.Normal(0.0, 1.0).log_prob(z).sum(1)
    assert torch.allclose(flow.log_prob(x), base + logdet, atol=1e-10)


def test_fresh_flow_is_a_standardised_gaussian():
    flow = FeatureFlow(FlowConfig(dim=4, hidden=8)).double()
    mean, std = torch.tensor([1.0, -2.0, 0.0, 3.0]), torch.tensor([2.0, 0.5, 1.0, 4.0])
    flow.feat_mean.copy_(mean)
    flow.feat_std.copy_(std)
    x = torch.randn(5, 4, dtype=torch.float64)
    ref = torch.distributions.Normal(mean.double(), std.double()).log_prob(x).sum(1)
    assert torch.allclose(flow.log_prob(x), ref, atol=1e-10)


def test_density_integrates_to_one_in_2d():
    flow = _random_flow(dim=2, hidden=8, seed=3)
    flow.feat_mean.zero_()
    flow.feat_std.fill_(1.0)
    g = torch.linspace(-12, 12, 481, dtype=torch.float64)
    xx, yy = torch.meshgrid(g, g, indexing="ij")
    with torch.no_grad():
        p = flow.log_prob(torch.stack([xx.flatten(), yy.flatten()], 1)).exp()
    cell = float(g[1] - g[0]) ** 2
    assert abs(float(p.sum()) * cell - 1.0) < 0.02


def test_coupling_scale_is_bounded_by_c():
    layer = AffineCoupling(6, 8, flip=False)
    with torch.no_grad():
        layer.alpha.bias.fill_(100.0)
        layer.c.fill_(0.7)
    _, ld = layer(torch.randn(2, 6))
    assert torch.allclose(ld, torch.full((2,), 0.7 * 3))


def test_paper_architecture_defaults():
    flow = FeatureFlow()
    assert len(flow.couplings) == 10
    assert [c.flip for c in flow.couplings] == [False, True] * 5
    first = flow.couplings[0]
    assert isinstance(first.shared[1], torch.nn.ReLU) and isinstance(first.shared[3], torch.nn.ReLU)


def test_wrong_feature_shape_is_refused():
    flow = FeatureFlow(FlowConfig(dim=8, hidden=8))
    with pytest.raises(ValueError, match=r"\(B, 8\)"):
        flow.log_prob(torch.zeros(3, 7))


def test_samples_are_finite_and_likely():
    flow = _random_flow()
    with torch.no_grad():
        x = flow.sample(64, generator=torch.Generator().manual_seed(0))
        lp = flow.log_prob(x)
    assert x.shape == (64, 6) and torch.isfinite(lp).all()
