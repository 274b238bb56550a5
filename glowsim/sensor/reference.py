"""The real D435 reference captures: where they are, and reading them.

The captures of the real experiment (640×480 JPEGs, ``default_options/`` at the device defaults and
``auto_exposure/`` with the auto modes on) live outside the repository, in
``../shared/reference/d435-backlit/`` beside it; they are read, never copied into it.
``$GLOWSIM_REFERENCE`` names another copy of that folder.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from glowsim.sensor.errors import SensorInputError

#: The environment variable naming the ``d435-backlit`` folder (default: ``DEFAULT_ROOT``).
REFERENCE_ENV = "GLOWSIM_REFERENCE"
#: ``../shared/reference/d435-backlit`` beside the repository the package lives in.
DEFAULT_ROOT = Path(__file__).resolve().parents[2].parent / "shared" / "reference" / "d435-backlit"
#: Each capture condition's folder under the root, in the order the scripts report them.
CONDITIONS: dict[str, str] = {"default": "default_options", "auto": "auto_exposure"}
#: What a missing or empty folder's error says to do.
FIX = f"pass --reference DIR, or set {REFERENCE_ENV}, to the d435-backlit folder"


def default_root() -> Path:
    """The ``d435-backlit`` folder: ``$GLOWSIM_REFERENCE`` when set, else ``DEFAULT_ROOT``."""
    env = os.environ.get(REFERENCE_ENV)
    return Path(env) if env else DEFAULT_ROOT


def capture_folder(condition_or_folder: str | os.PathLike, root: str | os.PathLike | None = None
                   ) -> Path:
    """The folder of a condition: a condition's name (``"default"``, ``"auto"``) or its folder's
    name (``"default_options"``, ``"auto_exposure"``), as a ``str``, is that folder under ``root``
    (``default_root()`` when None); anything else is a folder, taken as given."""
    if isinstance(condition_or_folder, str) and (condition_or_folder in CONDITIONS
                                                 or condition_or_folder in CONDITIONS.values()):
        base = default_root() if root is None else Path(root)
        return base / CONDITIONS.get(condition_or_folder, condition_or_folder)
    return Path(condition_or_folder)


def capture_files(condition_or_folder: str | os.PathLike, root: str | os.PathLike | None = None
                  ) -> list[Path]:
    """The ``*.jpg`` files of a condition or folder (``capture_folder``), sorted by name (hidden
    files left out); a missing or empty folder is a `SensorInputError` naming it."""
    folder = capture_folder(condition_or_folder, root)
    files = sorted(p for p in folder.glob("*.jpg") if not p.name.startswith(".")) if folder.is_dir() else []
    if not files:
        missing = "" if folder.is_dir() else ": no such folder"
        raise SensorInputError(f"no reference JPEGs in {folder}{missing}", FIX)
    return files


def load_captures(condition_or_folder: str | os.PathLike, root: str | os.PathLike | None = None,
                  limit: int | None = None) -> list[np.ndarray]:
    """The captures of a condition or folder (``capture_files``) as (H, W, 3) uint8 RGB arrays, in
    file-name order; with ``limit``, the first ``limit`` of them."""
    files = capture_files(condition_or_folder, root)
    return [read_capture(f) for f in (files if limit is None else files[:limit])]


def read_capture(path: str | os.PathLike) -> np.ndarray:
    """One capture file as an (H, W, 3) uint8 RGB array."""
    from PIL import Image

    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"))


#: Two captures of different conditions are of one pose when taken at most this far apart (s): the
#: arm held each pose while the camera switched its auto modes on (the pairs lie 1.4 s apart).
PAIR_WINDOW_S = 5.0


def capture_time(path: str | os.PathLike) -> float:
    """A capture's time stamp (POSIX seconds) from its file name, ``YYYY-MM-DD_HH_MM_SS.ffffff.jpg``
    (the colons of the original names replaced by underscores); a `SensorInputError` naming the
    file when it does not have that form."""
    from datetime import datetime, timezone

    stem = Path(path).name.removesuffix(".jpg")
    try:
        return datetime.strptime(stem, "%Y-%m-%d_%H_%M_%S.%f").replace(tzinfo=timezone.utc).timestamp()
    except ValueError:
        raise SensorInputError(f"{path}: not a capture's time-stamped name",
                               "name captures YYYY-MM-DD_HH_MM_SS.ffffff.jpg, as in d435-backlit") from None


def paired_files(first: str | os.PathLike = "default", second: str | os.PathLike = "auto",
                 root: str | os.PathLike | None = None, window_s: float = PAIR_WINDOW_S
                 ) -> list[tuple[Path, Path]]:
    """The captures of two conditions (or folders) taken at one pose: each file of ``first`` with the
    file of ``second`` nearest in time, where that is within ``window_s``; in ``first``'s order."""
    a, b = capture_files(first, root), capture_files(second, root)
    tb = np.array([capture_time(p) for p in b])
    out = []
    for p in a:
        t = capture_time(p)
        j = int(np.argmin(np.abs(tb - t)))
        if abs(tb[j] - t) <= window_s:
            out.append((p, b[j]))
    return out
