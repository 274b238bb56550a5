"""Named sensor configurations: `d435` (the calibrated model of the real camera) and `ideal` (no
noise, no glare, no vignetting: the same processing on a perfect sensor).

`SensorConfig.replace(**{"optics.glare_fraction": 0.08})` changes single constants, e.g. from a
protocol file or the calibration script.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

from glowsim.sensor.auto import AutoConfig
from glowsim.sensor.errors import SensorInputError
from glowsim.sensor.isp import IspConfig
from glowsim.sensor.optics import OpticsConfig
from glowsim.sensor.pixel import PixelConfig

# ---- calibrated constants (benchmarks/calibration/calibrate.py --write-preset rewrites this block)
D435_RADIOMETRIC_CONSTANT = 1816.29
D435_GLARE_FRACTION = 0.124185
D435_GLARE_EXPONENT = 3
D435_GLARE_CORE_PX = 10
D435_GAMMA_REFERENCE = 3
D435_GLARE_TINT = (1, 1, 1)
D435_VIGNETTING_EXPONENT = 1.23815
D435_HALO_FRACTION = 0.219731
D435_HALO_PX = 150
D435_HALO_EXPONENT = 6
# ---- end of calibrated constants

# The auto-exposure's exposure limit (100 µs units). The D435's RGB sensor ships with auto-exposure
# priority on (RS2_OPTION_AUTO_EXPOSURE_PRIORITY: "allows sensor to dynamically adjust the frame
# rate depending on lighting conditions"; with it on and auto-exposure on, a 60 fps RGB stream
# drops to about 30 fps in room light, IntelRealSense/realsense-ros#1338), so the AE is not held to
# the 30 fps frame time (333). How far the frame rate falls is not published; 666, the frame time
# of the 640x480 RGB profiles' next rate (15 fps; the profiles are 6, 15, 30 and 60 fps), is the one
# of those rates whose converged flat-region noise lies nearest the real auto captures' (0.87 code
# values; 333 gives 1.51 and no limit 0.48 over 12 `paper` views: docs/sensor-model.md, "Auto-
# exposure"). A longer exposure at the same brightness means a lower analog gain: less noise.
D435_AE_MAX_EXPOSURE = 666


@dataclass(frozen=True)
class SensorConfig:
    name: str = "custom"
    optics: OpticsConfig = field(default_factory=OpticsConfig)
    pixel: PixelConfig = field(default_factory=PixelConfig)
    isp: IspConfig = field(default_factory=IspConfig)
    auto: AutoConfig = field(default_factory=AutoConfig)

    def replace(self, **changes: Any) -> SensorConfig:
        """A copy with `section.field=value` changes (sections: optics, pixel, isp, auto) or `name`."""
        out = self
        for key, value in changes.items():
            if key == "name":
                out = dataclasses.replace(out, name=value)
                continue
            section, _, fname = key.partition(".")
            if section not in ("optics", "pixel", "isp", "auto") or not fname:
                raise SensorInputError(f"unknown sensor constant {key!r}",
                                       "write section.field, sections optics, pixel, isp, auto")
            sub = getattr(out, section)
            names = [f.name for f in dataclasses.fields(sub)]
            if fname not in names:
                raise SensorInputError(f"unknown sensor constant {key!r}",
                                       f"{section} has {', '.join(names)}")
            out = dataclasses.replace(out, **{section: dataclasses.replace(sub, **{fname: value})})
        return out

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def parse_change(text: str) -> tuple[str, Any]:
    """``SECTION.FIELD=VALUE`` (a command line's change of one sensor constant, for
    `SensorConfig.replace`) as ``(key, value)``: true/false/on/off as a bool, anything else as a
    float. A malformed change is a `SensorInputError` that says how to write it."""
    key, _, value = text.partition("=")
    if not value.strip() or "." not in key:
        raise SensorInputError(f"{text!r} is not a sensor change", "write SECTION.FIELD=VALUE, e.g. optics.glare=false")
    low = value.strip().lower()
    if low in ("true", "false", "on", "off"):
        return key.strip(), low in ("true", "on")
    try:
        return key.strip(), float(value)
    except ValueError:
        raise SensorInputError(f"{text!r}: {value.strip()!r} is not a number or true/false",
                               "write e.g. optics.halo_exponent=8") from None


def _d435() -> SensorConfig:
    return SensorConfig(
        name="d435",
        optics=OpticsConfig(glare_fraction=D435_GLARE_FRACTION, glare_exponent=D435_GLARE_EXPONENT,
                            glare_core_px=D435_GLARE_CORE_PX, glare_tint=D435_GLARE_TINT,
                            vignetting_exponent=float(D435_VIGNETTING_EXPONENT),
                            halo_fraction=float(D435_HALO_FRACTION), halo_px=float(D435_HALO_PX),
                            halo_exponent=float(D435_HALO_EXPONENT)),
        pixel=PixelConfig(radiometric_constant=D435_RADIOMETRIC_CONSTANT),
        isp=IspConfig(gamma_reference=D435_GAMMA_REFERENCE),
        auto=AutoConfig(max_exposure=D435_AE_MAX_EXPOSURE),
    )


def _ideal() -> SensorConfig:
    d = _d435()
    return SensorConfig(
        name="ideal",
        optics=dataclasses.replace(d.optics, glare=False, vignetting=False, blur_sigma_px=0.0),
        pixel=dataclasses.replace(d.pixel, shot_noise=False, read_noise=False, dark_current=False,
                                  fixed_pattern=False),
        isp=d.isp,
        auto=d.auto,
    )


PRESETS = {"d435": _d435, "ideal": _ideal}


def preset(name: str) -> SensorConfig:
    """The named configuration; a SensorInputError listing the presets otherwise."""
    try:
        return PRESETS[name]()
    except KeyError:
        raise SensorInputError(f"unknown sensor preset {name!r}",
                               f"choose one of {', '.join(PRESETS)}") from None


def preset_digest(name: str) -> str:
    """sha256 (16 hex digits) of the preset `name`'s constants: what a data set's config, a
    weights entry and a benchmark run record as the camera they were made through."""
    import hashlib
    import json

    text = json.dumps(preset(name).to_dict(), sort_keys=True)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]
