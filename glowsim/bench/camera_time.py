"""The time an evaluation would take on the real camera (an Intel RealSense D435 RGB stream).

On the robot each evaluation set the options, dropped 3 frames (the authors found 3 to be enough
for every option to take effect) and grabbed one (``opt_f`` in the authors'
``realsense_skills.py``). The model:

- The stream runs at ``fps`` = 30 frames per second, a frame period of 1/30 s, as long as the
  exposure fits in it. An exposure longer than the frame period lowers the frame rate: the period
  becomes the exposure time. The D435's RGB exposure option is in units of 100 µs, so
  ``exposure = 333`` is 33.3 ms, just within 1/30 s, and the authors' upper bound ``666`` is
  66.6 ms, 15 frames per second.
- An evaluation costs ``dropped + grabbed`` = 4 frame periods at the *new* options' exposure (the
  first dropped frame may still run at the old exposure; the model ignores that), plus an optional
  fixed ``overhead_s`` per evaluation for setting the options (0 by default: unknown, and not
  frame-bound).
- Auto modes: when auto-exposure is on, the exposure the camera converged to should be passed.

Only frame time is modelled; the robot's detector and normalising-flow compute is not.
"""
from __future__ import annotations

from typing import Iterable

import numpy as np

FPS = 30.0
EXPOSURE_UNIT_S = 100e-6
DROPPED_FRAMES = 3
GRABBED_FRAMES = 1


def frame_period_s(exposure: float | np.ndarray, fps: float = FPS) -> float | np.ndarray:
    """Seconds per frame at ``exposure`` (units of 100 µs): ``max(1 / fps, exposure * 100 µs)``.
    Broadcasts over arrays."""
    if fps <= 0:
        raise ValueError(f"fps must be > 0, got {fps}")
    e = np.asarray(exposure, dtype=np.float64)
    if np.any(e < 0) or not np.all(np.isfinite(e)):
        raise ValueError(f"exposure must be finite and >= 0 (units of 100 µs), got {exposure!r}")
    period = np.maximum(1.0 / fps, e * EXPOSURE_UNIT_S)
    return float(period) if period.ndim == 0 else period


def evaluation_seconds(exposure: float | np.ndarray, fps: float = FPS,
                       dropped: int = DROPPED_FRAMES, grabbed: int = GRABBED_FRAMES,
                       overhead_s: float = 0.0) -> float | np.ndarray:
    """Seconds one evaluation at ``exposure`` takes: ``(dropped + grabbed)`` frame periods plus
    ``overhead_s``. Broadcasts over arrays (one exposure per evaluation)."""
    if dropped < 0 or grabbed < 1:
        raise ValueError(f"need dropped >= 0 and grabbed >= 1, got {dropped} and {grabbed}")
    if overhead_s < 0:
        raise ValueError(f"overhead_s must be >= 0, got {overhead_s}")
    return (dropped + grabbed) * frame_period_s(exposure, fps) + overhead_s


def camera_seconds(exposures: Iterable[float], fps: float = FPS, dropped: int = DROPPED_FRAMES,
                   grabbed: int = GRABBED_FRAMES, overhead_s: float = 0.0) -> float:
    """Total seconds for a sequence of evaluations, one exposure (100 µs units) each."""
    e = np.fromiter((float(v) for v in exposures), dtype=np.float64)
    if e.size == 0:
        return 0.0
    return float(np.sum(evaluation_seconds(e, fps, dropped, grabbed, overhead_s)))


def frames_seconds(frames: int, exposure: float, fps: float = FPS) -> float:
    """Seconds for ``frames`` consecutive frames at one exposure (e.g. auto-exposure settling)."""
    if frames < 0:
        raise ValueError(f"frames must be >= 0, got {frames}")
    return float(frames * frame_period_s(exposure, fps))
