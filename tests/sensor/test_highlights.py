"""A blown-out source stays neutral under every extreme of the options (docs/sensor-model.md,
"Highlights"): the image processor clips white-balanced raw before the colour correction and
desaturates pixels whose brightest channel clips."""
from __future__ import annotations

import itertools

import numpy as np
import pytest
import torch

from glowsim.sensor.camera import Camera
from glowsim.sensor.params import CameraParams, option

D = CameraParams.default()


def _lamp_hdr(tint=(1.0, 0.55, 0.8), level=2.0e4) -> np.ndarray:
    """A dark frame with a large, very bright, strongly tinted patch (a pink lamp, its raw channels
    reaching the clip level at very different exposures)."""
    hdr = np.full((64, 64, 3), 0.01, np.float32)
    hdr[16:48, 16:48] = np.asarray(tint, np.float32) * level
    return hdr


def _extremes() -> list[CameraParams]:
    names = ("brightness", "contrast", "saturation", "sharpness", "gamma", "white_balance",
             "backlight_compensation", "hue")
    out = []
    for name in names:
        o = option(name)
        out += [D.replace(**{name: o.lo}), D.replace(**{name: o.hi})]
    for c, s in itertools.product((option("contrast").lo + 10, option("contrast").hi),
                                  (option("saturation").lo, option("saturation").hi)):
        out.append(D.replace(contrast=c, saturation=s, brightness=40, backlight_compensation=1))
    return out


@pytest.mark.parametrize("exposure", [20, 166, 666])
def test_blown_out_patch_is_neutral_under_every_extreme(exposure):
    cam = Camera("d435")
    view = cam.prepare(_lamp_hdr())
    for p in _extremes():
        img = cam.capture(view, p.replace(exposure=exposure, gain=128), seed=0).images[0]
        core = img[:, 28:36, 28:36].to(torch.int32)         # well inside the patch
        spread = (core.amax(0) - core.amin(0)).max().item()
        assert spread <= 2, f"{p}: the clipped patch has colour (channel spread {spread} codes)"


def test_without_desaturation_the_partly_clipped_patch_takes_a_false_colour():
    """The check above can fail: with the desaturation off, the same patch at a short exposure,
    where only one of its channels clips, is visibly coloured."""
    from glowsim.sensor.presets import preset

    # glare off: the test is about the processor; the d435's strong veil would spread the patch
    no_glare = preset("d435").replace(**{"optics.glare": False})
    off = Camera(no_glare.replace(**{"isp.highlight_desaturation": False}))
    on = Camera(no_glare)
    # blue clips at the default options, red and green do not (level scaled with the calibrated
    # radiometric constant, so the regime stays the same when the preset is recalibrated)
    hdr = _lamp_hdr(level=40.0 * 1937.78 / no_glare.pixel.radiometric_constant)
    p = D.replace(exposure=166, gain=64)
    a = off.capture(off.prepare(hdr), p, seed=0).images[0][:, 28:36, 28:36].double().mean((1, 2))
    b = on.capture(on.prepare(hdr), p, seed=0).images[0][:, 28:36, 28:36].double().mean((1, 2))
    assert (a.max() - a.min()).item() > 20          # measured: (218, 214, 255)
    assert (b.max() - b.min()).item() <= 3          # measured: (254, 254, 255)


def test_mid_tones_keep_their_colour():
    """Below the knee nothing changes: a dim tinted patch keeps its colour."""
    cam = Camera("d435")
    img = cam.capture(cam.prepare(_lamp_hdr(level=2.0)), D, seed=0).images[0]
    core = img[:, 28:36, 28:36].to(torch.float64).mean((1, 2))
    assert core.max() < 250 and (core.max() - core.min()) > 20
