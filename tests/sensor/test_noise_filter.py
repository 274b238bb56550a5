"""The image processor's noise filter (isp.noise_filter, a sigma filter on the gamma-encoded
image): smooths flat noise, keeps steps well above its threshold, is the identity when off and
differentiable."""
from __future__ import annotations

import dataclasses

import pytest
import torch

from glowsim.sensor.isp import IspConfig, noise_filter


def _noisy_step(sigma_codes: float, step_codes: float, seed: int = 0) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    w = torch.full((1, 3, 64, 64), 0.3, dtype=torch.float64)
    w[..., 32:] += step_codes / 255.0
    return w + torch.randn(w.shape, generator=g, dtype=torch.float64) * (sigma_codes / 255.0)


def test_flat_noise_is_reduced_and_a_strong_edge_is_kept():
    cfg = IspConfig()
    w = _noisy_step(sigma_codes=3.0, step_codes=80.0)
    out = noise_filter(w, cfg)
    flat_in, flat_out = w[..., 4:28, 4:28].std(), out[..., 4:28, 4:28].std()
    assert flat_out < flat_in / 2.5                      # two 3×3 passes: well below half
    step_in = (w[..., 36:, :].mean() - w[..., :28, :].mean()) * 255
    step_out = (out[..., 34:, :].mean() - out[..., :30, :].mean()) * 255
    assert abs(step_out - step_in) < 1.0                 # the edge keeps its height
    edge = (out[..., 31:33].mean(-2) * 255)              # and stays sharp: no ramp across it
    assert float((edge[..., 1] - edge[..., 0]).mean()) > 60


def test_off_or_zero_threshold_is_the_identity():
    w = _noisy_step(3.0, 20.0)
    assert torch.equal(noise_filter(w, IspConfig(noise_filter=False)), w)
    assert torch.equal(noise_filter(w, IspConfig(nr_threshold=0.0)), w)


def test_more_passes_smooth_more():
    w = _noisy_step(3.0, 0.0)
    sd = [noise_filter(w, dataclasses.replace(IspConfig(), nr_passes=n))[..., 4:-4, 4:-4].std()
          for n in (1, 2, 3)]
    assert sd[0] > sd[1] > sd[2]


def test_gradcheck():
    w = _noisy_step(3.0, 30.0)[..., :8, :8].clone().requires_grad_(True)
    cfg = dataclasses.replace(IspConfig(), nr_passes=1)
    assert torch.autograd.gradcheck(lambda x: noise_filter(x, cfg), (w,), eps=1e-6, atol=1e-5)


def test_in_place_path_gives_the_same_bits():
    w = _noisy_step(3.0, 40.0)
    assert torch.equal(noise_filter(w.clone(), IspConfig(), ip=True), noise_filter(w, IspConfig()))


@pytest.mark.parametrize("shape", [(1, 3, 3, 3), (2, 3, 7, 11), (1, 3, 48, 64)])
def test_in_place_path_gives_the_same_bits_on_random_frames(shape):
    # the fast path shares each neighbour pair's weight; the grad path computes both sides' own
    gen = torch.Generator().manual_seed(sum(shape))
    w = torch.rand(shape, generator=gen) * 0.2 + 0.4       # differences of a few code values
    for cfg in (IspConfig(), dataclasses.replace(IspConfig(), nr_passes=3, nr_spread=0.7)):
        assert torch.equal(noise_filter(w.clone(), cfg, ip=True), noise_filter(w, cfg))
