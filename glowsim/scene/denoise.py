"""Denoise a path-traced HDR render with Intel Open Image Denoise (OIDN, PyPI package `pyoidn`).

`denoise_hdr(rgb, albedo, normal)` runs OIDN's `RT` filter in HDR mode on linear radiance, with
Mitsuba's albedo and shading-normal AOVs as auxiliary images when given (they let it keep texture
and geometric edges that the colour alone does not tell from noise). It removes the render's Monte
Carlo noise only: the camera model (glowsim.sensor) adds the sensor's noise afterwards, to the
denoised radiance (issue 27, part 3; numbers in docs/rendering.md).

Determinism. Measured on a 2-core machine (tests/scene/test_denoise.py): the same input twice
gives the same bytes, in one process and in a fresh one, and 1 and 2 threads give the same bytes.
Higher thread counts could not be tried here, and a parallel CPU kernel may well split its work by
thread count, so every device is created with a fixed thread count, `DENOISE_THREADS` (override
per call with ``threads=``), not the machine's core count: OIDN lowers it on a machine with fewer
hardware threads (1 thread: the same bytes as 2, above), and a device that runs more threads than
asked for is an error, not a silent change of bits.
"""
from __future__ import annotations

import threading
from typing import Any

import numpy as np

from glowsim.errors import UserError

#: OIDN's CPU thread count for every denoise: fixed, so the output bytes do not depend on the
#: machine (docs/rendering.md). Two: the benchmark machines' core count.
DENOISE_THREADS = 2
#: OIDN quality presets by name (OIDN_QUALITY_*): "high" is the reference network; "balanced"
#: and "fast" trade quality for speed (interactive use).
QUALITIES = {"high": 6, "balanced": 5, "fast": 4}
DEFAULT_QUALITY = "high"
#: The pyoidn versions this module is written and tested against (pyproject.toml pins the range).
PYOIDN_HINT = "pip install 'pyoidn>=2.5.1,<2.6'"

_lock = threading.Lock()
_devices: dict[int, Any] = {}


def _pyoidn():
    try:
        import pyoidn
    except ImportError as exc:       # also a wheel whose bundled library cannot load
        raise UserError(f"denoising needs the Open Image Denoise bindings (pyoidn): {exc}",
                        f"{PYOIDN_HINT}, or render without denoise") from None
    return pyoidn


def _device(threads: int):
    """The committed CPU device for `threads` threads (one per thread count, kept per process)."""
    pyoidn = _pyoidn()
    dev = _devices.get(threads)
    if dev is None:
        dev = pyoidn.Device(pyoidn.OIDN_DEVICE_TYPE_CPU)
        _check(dev, "creating the CPU device")
        dev.set_int("numThreads", threads)
        dev.set_bool("setAffinity", False)   # never pin threads on a machine shared with others
        dev.commit()
        _check(dev, "committing the CPU device")
        got = dev.get_int("numThreads")
        # OIDN caps the count at the machine's hardware threads (a 1-core machine runs 1, whose
        # bytes equal 2 threads' on the tests' images); more than asked for is never accepted.
        if not 1 <= got <= threads:
            dev.release()
            raise UserError(f"Open Image Denoise runs {got} threads where {threads} were asked "
                            "for; its output might not be reproducible", "unset OIDN_NUM_THREADS")
        _devices[threads] = dev
    return dev


def oidn_version() -> str:
    """The Open Image Denoise library's version, e.g. "2.5.1" (a UserError without pyoidn)."""
    v = int(_device(DENOISE_THREADS).get_int("version"))
    return f"{v // 10000}.{v // 100 % 100}.{v % 100}"


def _check(dev, what: str) -> None:
    err = dev.get_error()
    if err:
        raise RuntimeError(f"Open Image Denoise failed {what}: {err}")


def _image(x: Any, name: str, shape: tuple[int, ...] | None, lo: float, hi: float) -> np.ndarray:
    a = np.asarray(x, dtype=np.float32)
    if a.ndim != 3 or a.shape[2] != 3 or min(a.shape[:2]) == 0:
        raise ValueError(f"{name} must be an (H, W, 3) image, got shape {a.shape}")
    if shape is not None and a.shape != shape:
        raise ValueError(f"{name} has shape {a.shape}, the colour {shape}")
    # OIDN wants finite values in range: NaN/inf (a failed path) count as 0, as in the film.
    a = np.nan_to_num(a, nan=0.0, posinf=0.0, neginf=0.0)
    return np.ascontiguousarray(np.clip(a, lo, hi), dtype=np.float32)


def denoise_hdr(rgb: np.ndarray, albedo: np.ndarray | None = None,
                normal: np.ndarray | None = None, *, quality: str = DEFAULT_QUALITY,
                threads: int = DENOISE_THREADS, clean_aux: bool = False) -> np.ndarray:
    """The denoised copy of a linear HDR render, float32 (H, W, 3).

    rgb: linear radiance (H, W, 3), ≥ 0 (non-finite values count as 0). albedo: the first hit's
    albedo in [0, 1] (Mitsuba `aov` integrator, `albedo`); normal: its shading normal in world
    space, [-1, 1] (`sh_normal`); both optional, the normal only with the albedo (as OIDN
    requires). quality: a key of `QUALITIES`. threads: OIDN's CPU threads (fixed for
    reproducible bytes; module docstring). clean_aux: tell OIDN the auxiliary images are
    noise-free (its `cleanAux`; it then uses another, for "high" larger and slower network);
    off, it expects them as noisy as the colour, which AOVs of 16-32 anti-aliased samples are
    near enough. Pure: the inputs are not modified, and the same inputs give the same bytes.
    """
    if quality not in QUALITIES:
        raise ValueError(f"quality must be one of {', '.join(QUALITIES)}, got {quality!r}")
    if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
        raise ValueError(f"threads must be a positive int, got {threads!r}")
    if normal is not None and albedo is None:
        raise ValueError("a normal image needs an albedo image too (OIDN's RT filter)")
    color = _image(rgb, "rgb", None, 0.0, np.inf)
    images = {"color": color}
    if albedo is not None:
        images["albedo"] = _image(albedo, "albedo", color.shape, 0.0, 1.0)
    if normal is not None:
        images["normal"] = _image(normal, "normal", color.shape, -1.0, 1.0)
    out = np.zeros_like(color)
    pyoidn = _pyoidn()
    with _lock:
        dev = _device(threads)
        flt = pyoidn.Filter(dev, pyoidn.OIDN_FILTER_TYPE_RT)
        try:
            _check(dev, "creating the RT filter")
            for name, img in images.items():
                flt.set_image(name, img, pyoidn.OIDN_FORMAT_FLOAT3)
            flt.set_image("output", out, pyoidn.OIDN_FORMAT_FLOAT3)
            flt.set_bool("hdr", True)
            flt.set_bool("cleanAux", bool(clean_aux))
            flt.set_quality(QUALITIES[quality])
            flt.commit()
            _check(dev, "committing the RT filter")
            flt.execute()
            _check(dev, "denoising")
        finally:
            flt.release()
    return out
