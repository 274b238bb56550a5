"""YOLOv4's photometric augmentation (glowsim.perception.train.yolov4_photometric)."""
from __future__ import annotations

import colour
import numpy as np
import pytest
import torch

from glowsim.perception import train as T


def test_hsv_matches_colour_science_and_round_trips():
    x = torch.rand(2, 3, 16, 20, generator=torch.Generator().manual_seed(0))
    x[0, :, 0, 0] = 0.5            # a grey pixel: hue and saturation 0
    x[0, :, 0, 1] = 0.0            # black
    hsv = T.rgb_to_hsv(x)
    for i in range(2):
        ref = colour.RGB_to_HSV(x[i].permute(1, 2, 0).double().numpy())
        np.testing.assert_allclose(hsv[i].permute(1, 2, 0).double().numpy(), ref, atol=1e-6)
    assert torch.allclose(T.hsv_to_rgb(hsv), x, atol=1e-6)


def test_jitter_is_within_yolov4_ranges_and_seeded():
    x = torch.rand(8, 3, 24, 32, generator=torch.Generator().manual_seed(1)) * 0.6 + 0.2
    a = T.yolov4_photometric(x.clone(), np.random.default_rng(5))
    b = T.yolov4_photometric(x.clone(), np.random.default_rng(5))
    assert torch.equal(a, b)
    assert a.shape == x.shape and float(a.min()) >= 0.0 and float(a.max()) <= 1.0
    assert not torch.allclose(a, x, atol=1e-3)
    # value (the max channel) scaled by at most 1.5 either way, unless clipped or blurred
    ratio = a.amax(1).mean((1, 2)) / x.amax(1).mean((1, 2))
    assert float(ratio.min()) > 1 / 1.5 - 0.05 and float(ratio.max()) < 1.5 + 0.05


def test_hue_shift_moves_a_pure_colour():
    x = torch.zeros(1, 3, 4, 4)
    x[:, 0] = 0.8                  # pure red: hue 0
    rng = np.random.default_rng(0)
    out = T.yolov4_photometric(x, rng)
    hue = T.rgb_to_hsv(out)[0, 0]
    shift = torch.minimum(hue, 1 - hue)   # distance from red in turns
    assert 0.0 < float(shift.mean()) <= T.HSV_JITTER[0] + 1e-6


def test_blur_keeps_the_mean_and_smooths():
    img = torch.zeros(3, 21, 21)
    img[:, 10, 10] = 1.0
    out = T._blur(img, 1.0)
    assert float(out.sum()) == pytest.approx(3.0, rel=1e-4)
    assert float(out.max()) < 0.2


def test_unknown_photometric_is_a_user_error(tmp_path):
    from glowsim.errors import UserError

    with pytest.raises(UserError, match="photometric"):
        T.train_detector(tmp_path, tmp_path / "o", photometric="mosaic")
