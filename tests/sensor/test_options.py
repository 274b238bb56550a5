"""Each camera option visibly does its job, alone (every other option at its default)."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from glowsim.sensor.camera import Camera
from glowsim.sensor.params import CameraParams
from glowsim.sensor.synthetic import flat_field

D = CameraParams.default()


def grab(cam, hdr, params, seed=0):
    """float64 (B, H, W, 3) images."""
    view = cam.prepare(hdr)
    return cam.capture(view, params, seed=seed).images.permute(0, 2, 3, 1).double().numpy()


def luma(img):
    return img @ np.array([0.299, 0.587, 0.114])


@pytest.fixture(scope="module")
def grey(ideal, sat_radiance):
    return flat_field(16, 16, 0.12 * sat_radiance(ideal))


@pytest.fixture(scope="module")
def patches(ideal, sat_radiance):
    """Four colour patches (red, green, blue, grey) side by side, 16 × 64."""
    s = 0.15 * sat_radiance(ideal)
    cols = [(0.8, 0.15, 0.1), (0.15, 0.7, 0.15), (0.1, 0.2, 0.9), (0.4, 0.4, 0.4)]
    img = np.concatenate([np.broadcast_to(np.array(c, np.float32) * s, (16, 16, 3)) for c in cols], 1)
    return np.ascontiguousarray(img)


def test_exposure(ideal, grey):
    y = luma(grab(ideal, grey, [D.replace(exposure=e) for e in (40, 80, 166, 300)])).mean((1, 2))
    assert np.all(np.diff(y) > 5)


def test_gain_brightens_and_amplifies_noise(d435, sat_radiance):
    # one sensor pixel per output pixel: a 32-row frame would otherwise average 1139 of them
    cam = Camera(dataclasses.replace(d435.config, pixel=dataclasses.replace(
        d435.config.pixel, sensor_rows=None)))
    hdr = flat_field(32, 32, 0.02 * sat_radiance(cam))
    lo, hi = D.replace(gain=0, sharpness=0), D.replace(gain=128, sharpness=0)
    a = grab(cam, hdr, [lo, lo, hi, hi], seed=[1, 2, 1, 2])
    assert luma(a[2]).mean() > luma(a[0]).mean() + 20
    noise = lambda x, y: np.std(luma(x) - luma(y))
    assert noise(a[2], a[3]) > 1.5 * noise(a[0], a[1])


def test_brightness_is_a_luma_offset_in_codes(ideal, grey):
    y = luma(grab(ideal, grey, [D.replace(brightness=b) for b in (-32, 0, 32)])).mean((1, 2))
    assert y[1] - y[0] == pytest.approx(32, abs=1.5) and y[2] - y[1] == pytest.approx(32, abs=1.5)


def test_contrast_spreads_levels_about_mid_grey(ideal, sat_radiance):
    ramp = np.linspace(0.0, 0.6, 64, dtype=np.float32) * sat_radiance(ideal)
    hdr = np.ascontiguousarray(np.broadcast_to(ramp[None, :, None], (8, 64, 3)))
    imgs = grab(ideal, hdr, [D.replace(contrast=c, sharpness=0) for c in (0, 25, 50, 100)])
    spread = luma(imgs)[:, :, 4:-4].std((1, 2))
    assert np.all(np.diff(spread) > 1)
    assert np.abs(luma(imgs[0]) - 128).max() <= 1.5          # contrast 0: flat mid-grey


def test_saturation_scales_chroma(ideal, patches):
    imgs = grab(ideal, patches, [D.replace(saturation=s) for s in (0, 32, 64, 100)])
    chroma = imgs.std(-1).mean((1, 2))
    assert imgs[0].std(-1).max() <= 1.0                       # saturation 0: grey
    assert np.all(np.diff(chroma) > 2)
    y = luma(imgs).mean((1, 2))
    assert np.ptp(y[1:]) < 3                                  # luma untouched (saturation alone)


def test_hue_rotates_chroma(ideal, patches):
    a, b = grab(ideal, patches, [D, D.replace(hue=180)])
    red_a, red_b = a[:, :16].mean((0, 1)), b[:, :16].mean((0, 1))
    assert red_a[0] > red_a[1] + 40 and red_b[1] > red_b[0] + 40 and red_b[2] > red_b[0] + 40
    assert abs(luma(a[:, :48]).mean() - luma(b[:, :48]).mean()) < 8


def test_gamma_lifts_midtones(ideal, grey):
    y = luma(grab(ideal, grey, [D.replace(gamma=g) for g in (100, 200, 300, 400, 500)])).mean((1, 2))
    assert np.all(np.diff(y) > 5)


def test_white_balance_temperature(ideal, sat_radiance):
    hdr = flat_field(16, 16, 0.15 * sat_radiance(ideal))     # a D65-grey scene
    imgs = grab(ideal, hdr, [D.replace(white_balance=t) for t in (2800, 3500, 4600, 5500, 6500)])
    m = imgs.mean((1, 2))
    blue_over_red = m[:, 2] - m[:, 0]
    assert np.all(np.diff(blue_over_red) < -3)               # assuming warmer light adds blue
    assert np.abs(m[-1] - m[-1].mean()).max() < 6            # 6500 K ≈ D65: near neutral


def test_sharpness_adds_overshoot_at_edges(ideal, sat_radiance):
    hdr = np.zeros((8, 32, 3), np.float32)
    hdr[:, 16:] = 0.3 * sat_radiance(ideal)
    hdr[:, :16] = 0.05 * sat_radiance(ideal)
    imgs = luma(grab(ideal, hdr, [D.replace(sharpness=s) for s in (0, 50, 100)]))[:, 4]
    energy = np.abs(np.diff(imgs, 2, axis=1)).sum(1)
    assert np.all(np.diff(energy) > 5)
    assert imgs[2].max() > imgs[0].max() + 3 and imgs[2].min() < imgs[0].min() - 3


def test_backlight_compensation_lifts_shadows(ideal, scene_hdr):
    off, on = grab(ideal, scene_hdr, [D, D.replace(backlight_compensation=1)])
    y_off, y_on = luma(off), luma(on)
    dark = y_off < np.percentile(y_off, 30)
    assert y_on[dark].mean() > 1.3 * y_off[dark].mean()
    lamp = off.max(-1) >= 254
    assert lamp.any() and np.all(on.max(-1)[lamp] >= 250)   # the lamp stays blown out
    # it only ever lifts: exactly before the noise filter; after it, at a few edge pixels the
    # lifted side's larger steps keep more of their noise (measured: 4 of 3072 pixels, ≤ 2.7 codes)
    assert np.all(y_on >= y_off - 3.0) and np.mean(y_on < y_off - 1.5) < 0.005


def test_options_in_float_path_move_the_image(ideal, grey):
    """Every option changes capture_float too (one test for the whole table)."""
    view = ideal.prepare(grey)
    base = torch.tensor(D.vector()[None], dtype=torch.float64)
    ref = ideal.capture_float(view, base, 0)
    for i, (lo, hi) in enumerate([(1, 10000), (0, 128), (-64, 64), (0, 100), (0, 100), (0, 100),
                                  (100, 500), (2800, 6500), (0, 1), (-180, 180)]):
        if i in (5, 8):      # sharpness on a flat field and backlight on a uniform frame: no-ops
            continue
        x = base.clone()
        x[0, i] = hi if abs(hi - x[0, i]) > abs(lo - x[0, i]) else lo
        assert not torch.equal(ideal.capture_float(view, x, 0), ref), i
