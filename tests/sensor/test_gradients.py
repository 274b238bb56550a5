"""float64 gradcheck of the continuous stages on small images (rounding and clipping are the only
non-smooth steps; inputs stay away from their kinks)."""
from __future__ import annotations

import dataclasses

import pytest
import torch
from torch.autograd import gradcheck as _gradcheck

from glowsim.sensor import isp, optics, pipeline, pixel
from glowsim.sensor.ops import blur121, mix
from glowsim.sensor.params import OPTIONS
from glowsim.sensor.presets import preset

DT = torch.float64
g = torch.Generator().manual_seed(0)


def gradcheck(fn, args, **kw):
    """torch's gradcheck in fast mode (a random projection of the Jacobian), to keep CI quick."""
    return _gradcheck(fn, args, fast_mode=True, **kw)


def rand(*shape, lo=0.0, hi=1.0):
    return (lo + (hi - lo) * torch.rand(*shape, generator=g, dtype=DT)).requires_grad_(True)


def test_optics_psf_and_vignetting():
    cfg = optics.OpticsConfig(glare_fraction=0.1, glare_tint=(1.2, 1.0, 0.8))
    assert gradcheck(lambda x: optics.optics_forward(x, cfg), (rand(3, 6, 8, lo=0.1),))
    k = optics.psf_kernel(6, 8, cfg)
    assert torch.allclose(k.sum((1, 2)), torch.ones(3, dtype=DT))
    near = [optics.glare_energy_within(r, cfg, 24, 32) for r in (0, 2, 8, 100)]
    assert near == sorted(near) and near[-1] == pytest.approx(1.0)
    assert optics.glare_energy_within(2, cfg, 24, 32, channel=0) < near[1]    # red glares more


def test_the_wide_halo_moves_light_far_from_the_source_and_is_off_by_default():
    """The second glare component: at η_h = 0 the PSF is the one-tail PSF to the bit; with it, the
    same total light, less of it within the tail's reach and more far out; shares over 1 refused."""
    base = optics.OpticsConfig(glare_fraction=0.2, glare_core_px=10.0, glare_exponent=3.0)
    k0 = optics.psf_kernel(48, 64, base)
    assert torch.equal(k0, optics.psf_kernel(48, 64, dataclasses.replace(base, halo_px=40.0)))
    wide = dataclasses.replace(base, glare_fraction=0.1, halo_fraction=0.1, halo_px=150.0)
    k1 = optics.psf_kernel(48, 64, wide)
    assert torch.allclose(k1.sum((1, 2)), torch.ones(3, dtype=DT))
    # at the reference width (lengths are px at 640): the same 20 % of glare, half of it wide
    e = {c: [optics.glare_energy_within(r, cfg, 480, 640) for r in (10, 40, 100)]
         for c, cfg in (("one", base), ("two", wide))}
    assert e["two"][1] - e["two"][0] < e["one"][1] - e["one"][0]     # less in the 10–40 px rim
    assert 1 - e["two"][2] > 1 - e["one"][2] + 0.02                  # more beyond 100 px
    assert gradcheck(lambda x: optics.optics_forward(x, wide), (rand(3, 6, 8, lo=0.1),))
    with pytest.raises(ValueError, match="at most 1"):
        optics.psf_kernel(6, 8, dataclasses.replace(base, glare_fraction=0.7, halo_fraction=0.4))


def test_pixel_stage_without_rounding():
    cfg = pixel.PixelConfig(adc_quantization=False, full_well=False)
    phi = torch.rand(4, 5, 6, generator=g, dtype=DT) * 2e4 + 1e3
    z = torch.randn(2, 4, 5, 6, generator=g, dtype=DT)

    def f(exposure, gain):
        return pixel.pixel_forward(phi, pixel.pixel_coefficients(exposure, gain, cfg), z, cfg)

    assert gradcheck(f, (rand(2, lo=20, hi=40), rand(2, lo=10, hi=60)))


def test_demosaic_colour_and_white_balance():
    cfg = isp.IspConfig()
    assert gradcheck(isp.demosaic_rggb, (rand(1, 4, 5, 6),))

    def colour(v, t):
        m, off = isp.colour_coefficients(t, cfg, 959.0)
        return isp.colour_forward(v, m, off, cfg)

    # values inside (0, 1) after the matrix; temperatures between grid points
    assert gradcheck(colour, (rand(2, 3, 4, 5, lo=200, hi=400), torch.tensor([3333.0, 5017.0], dtype=DT,
                                                                              requires_grad=True)))


def test_backlight_tone_and_post():
    cfg = isp.IspConfig(blc_block_px=40)        # 2-pixel blocks on a 32-wide test image
    x = rand(2, 3, 4, 32, lo=0.01, hi=0.3)
    assert gradcheck(lambda x, e: isp.backlight_forward(x, e, cfg), (x, rand(2, lo=0.2, hi=0.5)))
    assert gradcheck(lambda x, p: isp.tone_power(x, p, cfg), (x, rand(2, lo=0.3, hi=1.2)))

    opts = {n: rand(2, lo=lo, hi=hi) for n, lo, hi in [
        ("contrast", 30, 70), ("saturation", 40, 90), ("hue", -30, 30), ("brightness", -10, 10),
        ("sharpness", 20, 80)]}

    def post(w, *vals):
        o = dict(zip(opts, vals))
        a, b = isp.tone_affine(torch.full((2,), 0.45, dtype=DT), cfg)
        p, off, kappa = isp.post_coefficients(o, a, b, cfg)
        return isp.post_forward(w, p, off, kappa, margin=2)

    # w chosen so the output stays inside (0, 255.5), away from the final clamp
    assert gradcheck(post, (rand(2, 3, 8, 9, lo=0.45, hi=0.55), *opts.values()))
    assert gradcheck(blur121, (rand(1, 1, 5, 6),)) and gradcheck(lambda x, m: mix(x, m), (x, rand(2, 3, 3)))


def test_whole_pipeline_float64_without_rounding():
    """The full option-dependent pipeline (noise, ADC, demosaic, ISP) is differentiable in every
    option: gradcheck with the ADC rounding switched off."""
    cfg = preset("d435")
    cfg = dataclasses.replace(cfg, pixel=dataclasses.replace(cfg.pixel, adc_quantization=False),
                              isp=dataclasses.replace(cfg.isp, blc_block_px=80))
    phi = (torch.rand(4, 8, 10, generator=g, dtype=DT) * 0.02 + 0.005) * 1e5
    z = torch.randn(1, 4, 8, 10, generator=g, dtype=DT)
    mid = {"exposure": 150.0, "gain": 40.0, "brightness": 3.0, "contrast": 45.0, "saturation": 60.0,
           "sharpness": 40.0, "gamma": 280.0, "white_balance": 4613.0, "backlight_compensation": 0.4,
           "hue": 10.0}
    assert set(mid) == {o.name for o in OPTIONS}

    def f(*vals):
        opts = dict(zip(mid, vals))
        return pipeline.run(phi, pipeline.coefficients(opts, cfg), z, cfg)

    args = tuple(torch.tensor([v], dtype=DT, requires_grad=True) for v in mid.values())
    assert gradcheck(f, args, atol=1e-4, rtol=1e-3)
