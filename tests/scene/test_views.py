from __future__ import annotations

import math

import numpy as np
import pytest

from glowsim.errors import UserError
from glowsim.scene.views import parse_resolution, sample_views


def test_views_deterministic_and_prefix_stable():
    a, b = sample_views(10, seed=3), sample_views(10, seed=3)
    assert a == b
    assert sample_views(4, seed=3) == a[:4]
    assert sample_views(10, seed=4) != a


def test_views_within_band_and_look_at_target():
    for v in sample_views(200, seed=1):
        o, t = np.array(v.origin), np.array(v.target)
        r = np.linalg.norm(o - t)
        assert 0.35 <= r <= 0.60 + 1e-9
        elev = math.degrees(math.asin((o - t)[2] / r))
        assert 40 - 1e-6 <= elev <= 85 + 1e-6
        assert abs(t[0]) <= 0.03 and abs(t[1]) <= 0.03 and t[2] == 0
        d = (t - o) / r
        assert abs(np.dot(d, v.up)) < 1e-9            # up orthogonal to the view direction
        assert abs(v.roll_deg) <= 5
        m = v.look_at_matrix()
        assert np.allclose(m[:3, 2], d)


def test_bad_counts_and_bands():
    with pytest.raises(UserError):
        sample_views(0, seed=0)
    with pytest.raises(UserError):
        sample_views(-3, seed=0)
    with pytest.raises(UserError):
        sample_views(2, seed=0, elevation_deg=(10, 95))


@pytest.mark.parametrize("text,wh", [("640x480", (640, 480)), ("320X240", (320, 240))])
def test_parse_resolution(text, wh):
    assert parse_resolution(text) == wh


@pytest.mark.parametrize("text", ["640", "640x", "x480", "0x480", "axb", "640x480x3", "-1x2"])
def test_bad_resolution(text):
    with pytest.raises(UserError, match="WIDTHxHEIGHT"):
        parse_resolution(text)
