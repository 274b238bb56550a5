"""Image files in the formats the field uses: OpenEXR (float32 RGB) for HDR, PNG for 8- and 16-bit.
Images are encoded in memory and written by ``glowsim.io.write_bytes_atomic`` (atomic; an
``OSError`` becomes one line naming the file). A file that cannot be decoded is one line too: what
the decoders print about it (OpenEXR writes to the terminal itself) is kept for ``--verbose``."""
from __future__ import annotations

import contextlib
import io
import os
import sys
import tempfile
from pathlib import Path
from typing import Iterator

import numpy as np

from glowsim.errors import UserError, verbose
from glowsim.io import write_bytes_atomic


@contextlib.contextmanager
def native_output_held() -> Iterator[list[str]]:
    """Hold what is printed while the block runs, by Python code (``sys.stdout``/``sys.stderr``) and
    by native code (file descriptors 1 and 2: OpenEXR's C library reports a damaged file there);
    yields a list that holds the text afterwards. With ``--verbose`` the text is shown on stderr."""
    held: list[str] = []
    for stream in (sys.stdout, sys.stderr):
        stream.flush()
    saved = [os.dup(1), os.dup(2)]
    py_buf = io.StringIO()
    with tempfile.TemporaryFile() as sink:
        try:
            os.dup2(sink.fileno(), 1)
            os.dup2(sink.fileno(), 2)
            with contextlib.redirect_stdout(py_buf), contextlib.redirect_stderr(py_buf):
                yield held
        finally:
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            for fd in saved:
                os.close(fd)
            sink.seek(0)
            held.append(py_buf.getvalue() + sink.read().decode("utf-8", "replace"))
            if verbose() and held[0].strip():
                print(held[0].rstrip("\n"), file=sys.stderr)


def pixels_sha256(a: np.ndarray) -> str:
    """SHA-256 of an array's raw pixels (C order), independent of any file encoding: the identity
    of a frame (``image_sha256``) or a render in results.json and the golden files."""
    import hashlib

    return hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest()


def write_exr(path: Path, rgb: np.ndarray) -> str:
    """Write float32 H×W×3 linear RGB as a ZIP-compressed scanline EXR (float32 keeps values above
    65504, which half floats would clip: the lamp is that bright); returns the file's sha256."""
    import OpenEXR

    rgb = np.ascontiguousarray(rgb, dtype=np.float32)
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"expected H×W×3 RGB, got shape {rgb.shape}")
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    # Encoded in memory (the same bytes as OpenEXR's own file writer): OpenEXR reports a full disk
    # as a RuntimeError without errno, the shared writer as the one-line WriteError.
    buf = io.BytesIO()
    with OpenEXR.File(header, {"RGB": rgb}) as f:
        f.write(buf)
    return write_bytes_atomic(Path(path), buf.getvalue())


def read_exr(path: Path) -> np.ndarray:
    """Read an RGB EXR as float32 H×W×3. A UserError if the file is missing or unreadable."""
    import OpenEXR

    path = Path(path)
    if not path.exists():
        raise UserError(f"HDR file {path} does not exist", "render it with `glowsim render`")
    try:
        with native_output_held():
            with OpenEXR.File(str(path)) as f:
                ch = f.channels()
                names = list(ch)
                if "RGB" in ch:
                    arr = np.asarray(ch["RGB"].pixels)
                elif all(c in ch for c in ("R", "G", "B")):
                    arr = np.stack([np.asarray(ch[c].pixels) for c in ("R", "G", "B")], axis=-1)
                else:
                    arr = None
    except Exception:
        raise UserError(f"cannot read EXR {path}: it is damaged or not an OpenEXR file",
                        "render it again; glowsim --verbose shows the decoder's messages") from None
    if arr is None:
        raise UserError(f"{path} has no RGB channels (found {', '.join(names)})",
                        "write linear RGB EXR files")
    return np.ascontiguousarray(arr, dtype=np.float32)


def write_png(path: Path, img: np.ndarray) -> str:
    """Write uint8 H×W×3 / H×W, or uint16 H×W (16-bit grayscale, e.g. instance ids), atomically
    (``glowsim.io.write_bytes_atomic``: a unique temporary name, so concurrent writers never share
    one); returns the sha256 of the file's bytes."""
    from PIL import Image

    img = np.ascontiguousarray(img)
    if img.dtype == np.uint16:
        if img.ndim != 2:
            raise ValueError("16-bit PNGs are written as H×W grayscale")
    elif img.dtype != np.uint8:
        raise ValueError(f"write_png takes uint8 or uint16, got {img.dtype}")
    buf = io.BytesIO()
    Image.fromarray(img).save(buf, format="PNG", optimize=False)
    return write_bytes_atomic(Path(path), buf.getvalue())


def read_png(path: Path) -> np.ndarray:
    from PIL import Image

    path = Path(path)
    if not path.exists():
        raise UserError(f"image {path} does not exist")
    try:
        with Image.open(path) as im:
            if im.mode in ("I;16", "I;16B", "I"):
                return (np.asarray(im, dtype=np.uint16) if im.mode != "I"
                        else np.asarray(im).astype(np.uint16))
            return np.asarray(im.convert("RGB") if im.mode not in ("L", "RGB") else im)
    except (OSError, ValueError, SyntaxError) as exc:   # PIL's errors for a damaged file
        raise UserError(f"cannot read PNG {path}: it is damaged or not a PNG file ({exc})",
                        "write it again") from None
