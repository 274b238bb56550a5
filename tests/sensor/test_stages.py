"""Reference values of single stages."""
from __future__ import annotations

import numpy as np
import pytest
import torch

from glowsim.sensor import isp
from glowsim.sensor.camera import Camera
from glowsim.sensor.params import CameraParams
from glowsim.sensor.pixel import RGGB_SITES, mosaic


def test_bilinear_demosaic_is_exact_on_linear_ramps():
    h, w = 12, 16                                     # with a 2-pixel margin on each side
    yy, xx = torch.meshgrid(torch.arange(h + 4.0), torch.arange(w + 4.0), indexing="ij")
    rgb = torch.stack([2 * xx + yy, 0.5 * xx - 3 * yy + 40, xx + 7 * yy])
    out = isp.demosaic_rggb(mosaic(rgb, "rggb").unsqueeze(0))[0]
    assert torch.allclose(out, rgb[:, 2:-2, 2:-2], atol=1e-4)
    assert [c for c, _, _ in RGGB_SITES] == [0, 1, 1, 2]


def test_white_balance_table_and_neutral_points():
    cfg = isp.IspConfig()
    t = torch.tensor([2800.0, 4600.0, 6500.0], dtype=torch.float64)
    g = isp.wb_gains(t, cfg)
    assert torch.allclose(g[:, 1], torch.ones(3, dtype=torch.float64))
    white = torch.tensor(isp.wb_raw_white(cfg)[[0, 180, 370]])
    assert torch.allclose(g * white, torch.ones_like(g), atol=1e-9)       # the assumed light → neutral
    mid = isp.wb_gains(torch.tensor([4605.0], dtype=torch.float64), cfg)
    assert torch.allclose(mid, (isp.wb_gains(torch.tensor([4600.0, 4610.0], dtype=torch.float64), cfg)).mean(0))


def test_tone_curve_end_points_and_gamma_semantics():
    cfg = isp.IspConfig()
    x = torch.tensor([0.0, 0.5, 1.0], dtype=torch.float64).view(1, 3, 1, 1) + cfg.tone_epsilon
    for gamma in (100.0, 300.0, 500.0):
        p = isp.tone_exponent(torch.tensor([gamma], dtype=torch.float64), cfg)
        a, b = isp.tone_affine(p, cfg)
        y = (a * isp.tone_power(x, p, cfg) - b).flatten()
        assert y[0] == pytest.approx(0.0, abs=1e-12) and y[2] == pytest.approx(1.0)
        assert y[1] == pytest.approx(0.5 ** (100.0 / gamma), abs=0.05)      # y ≈ x^(1/γ) (the toe: −0.04 at most)
        e, q = cfg.tone_epsilon, 100.0 / gamma
        assert y[1] == pytest.approx(((0.5 + e) ** q - e ** q) / ((1 + e) ** q - e ** q))


def test_neutral_options_map_y_to_codes():
    opts = {k: torch.tensor([float(v)], dtype=torch.float64) for k, v in CameraParams(sharpness=0).to_dict().items()
            if not isinstance(v, bool)}
    cfg = isp.IspConfig()
    a, b = torch.ones(1, dtype=torch.float64), torch.zeros(1, dtype=torch.float64)
    p, off, kappa = isp.post_coefficients(opts, a, b, cfg)
    assert torch.allclose(p[0], 255 * torch.eye(3, dtype=torch.float64), atol=1e-9)
    assert torch.allclose(off, torch.full((1, 3), 0.5, dtype=torch.float64)) and kappa.item() == 0


def test_prepare_does_the_per_view_work_once(d435, scene_hdr):
    view = d435.prepare(scene_hdr)
    h, w = scene_hdr.shape[:2]
    m = view.margin
    assert view.phi.shape == (4, h // 2 + 2 * m, w // 2 + 2 * m) and view.phi.is_contiguous()
    stride = d435.config.auto.preview_stride
    assert view.preview.shape == (4, -(-h // 2 // stride) + 2 * m, -(-w // 2 // stride) + 2 * m)
    three = Camera(d435.config.replace(**{"pixel.cfa": None}))
    v3 = three.prepare(scene_hdr)
    assert v3.phi.shape == (3, h + 2 * v3.margin, w + 2 * v3.margin)
    assert three.capture(v3, CameraParams(), 0).images.shape == (1, 3, h, w)
