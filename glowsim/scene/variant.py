"""Choose the Mitsuba variant once, in one place.

Preference: the variant asked for (argument or $GLOWSIM_VARIANT); otherwise `llvm_ad_rgb` when a
usable libLLVM is present; otherwise `scalar_rgb` with a one-line warning. Dr.Jit 1.5 needs
libLLVM >= 16 in practice: LLVM 14 and 15 abort the whole process with "LLVM ERROR: Cannot select
... fminimum", which cannot be caught, so we look for the library before Dr.Jit does.
"""
from __future__ import annotations

import glob
import os
import re
import shutil
import subprocess
from functools import lru_cache

from glowsim.errors import UserError, warn

DEFAULT_VARIANT = "llvm_ad_rgb"
FALLBACK_VARIANT = "scalar_rgb"
MIN_LLVM = 16
_selected: str | None = None

_LIB_DIRS = ("/usr/lib", "/usr/lib64", "/usr/local/lib", "/usr/lib/x86_64-linux-gnu",
             "/usr/lib/aarch64-linux-gnu", "/opt/homebrew/opt/llvm/lib", "/usr/local/opt/llvm/lib")


@lru_cache(maxsize=1)
def libllvm_versions() -> tuple[int, ...]:
    """Major versions of libLLVM shared libraries found on this machine (highest last)."""
    names: set[str] = set()
    env = os.environ.get("DRJIT_LIBLLVM_PATH")
    if env:
        names.add(os.path.basename(env))
    for d in _LIB_DIRS:
        for path in glob.glob(os.path.join(d, "libLLVM*")):
            names.add(os.path.basename(path))
    if shutil.which("ldconfig"):
        try:
            out = subprocess.run(["ldconfig", "-p"], capture_output=True, text=True, timeout=10).stdout
            names.update(re.findall(r"(libLLVM[^\s]*)", out))
        except (OSError, subprocess.SubprocessError):
            pass
    versions: set[int] = set()
    for name in names:
        m = re.match(r"libLLVM[-.]?(?:so\.)?(\d+)", name) or re.match(r"libLLVM\.so\.(\d+)", name)
        if m:
            versions.add(int(m.group(1)))
    return tuple(sorted(versions))


def llvm_usable() -> bool:
    v = libllvm_versions()
    return bool(v) and v[-1] >= MIN_LLVM


def _gpu_present() -> bool:
    return shutil.which("nvidia-smi") is not None or os.path.exists("/dev/nvidia0")


def select_variant(requested: str | None = None) -> str:
    """Set and return the Mitsuba variant; idempotent once chosen."""
    global _selected
    import mitsuba as mi

    requested = requested or os.environ.get("GLOWSIM_VARIANT") or None
    if _selected is not None and (requested is None or requested == _selected):
        return _selected
    available = list(mi.variants())
    if requested:
        if requested not in available:
            raise UserError(f"Mitsuba variant {requested!r} is not available",
                            f"choose one of: {', '.join(available)}")
        if requested.startswith("cuda") and not _gpu_present():
            raise UserError(f"variant {requested!r} needs an NVIDIA GPU and none was found",
                            f"use {DEFAULT_VARIANT} or {FALLBACK_VARIANT}")
        if requested.startswith("llvm") and not llvm_usable():
            raise UserError(f"variant {requested!r} needs libLLVM >= {MIN_LLVM} (found "
                            f"{list(libllvm_versions()) or 'none'})",
                            "run as root: apt-get update && apt-get install -y libllvm19")
        chosen = requested
    elif DEFAULT_VARIANT in available and llvm_usable():
        chosen = DEFAULT_VARIANT
    else:
        warn(f"no usable libLLVM >= {MIN_LLVM} found; rendering with the slow {FALLBACK_VARIANT} "
             "variant (fix: apt-get update && apt-get install -y libllvm19)")
        chosen = FALLBACK_VARIANT
    mi.set_variant(chosen)
    _selected = chosen
    return chosen


def current_variant() -> str | None:
    return _selected
