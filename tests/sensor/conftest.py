from __future__ import annotations

import numpy as np
import pytest

from glowsim.sensor.camera import Camera
from glowsim.sensor.params import CameraParams
from glowsim.sensor.pixel import analog_gain
from glowsim.sensor.synthetic import backlit_hdr

H, W = 48, 64


def saturation_radiance(cam: Camera, p: CameraParams | None = None) -> float:
    """The grey radiance that just fills the ADC in the green channel at options p (no glare)."""
    p = p or CameraParams.default()
    pix = cam.config.pixel
    dn_per_radiance = (pix.radiometric_constant * p.exposure * 1e-4
                       * analog_gain(p.gain, pix) * pix.conversion_gain)
    return pix.signal_range / dn_per_radiance


@pytest.fixture(scope="session")
def sat_radiance():
    return saturation_radiance


@pytest.fixture(scope="session")
def d435() -> Camera:
    return Camera("d435")


@pytest.fixture(scope="session")
def ideal() -> Camera:
    return Camera("ideal")


@pytest.fixture(scope="session")
def scene_hdr(d435: Camera) -> np.ndarray:
    """A small backlit view, scaled so that the objects sit in the camera's range at defaults."""
    hdr = backlit_hdr(H, W, seed=3)
    return hdr * np.float32(0.5 * saturation_radiance(d435) / 0.3)
