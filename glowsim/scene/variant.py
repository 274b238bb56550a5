"""Choose the Mitsuba variant once, in one place.

Preference: the variant asked for (argument or $GLOWSIM_VARIANT); otherwise `llvm_ad_rgb` when a
usable libLLVM is present; otherwise `scalar_rgb` with a one-line warning. Dr.Jit 1.5 needs
libLLVM >= 16 in practice: LLVM 14 and 15 abort the whole process with "LLVM ERROR: Cannot select
... fminimum", which cannot be caught, so we look for the library before Dr.Jit does.
"""
from __future__ import annotations

import ctypes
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
#: Pins Dr.Jit's LLVM code generation: ``CPU`` or ``CPU:WIDTH`` (e.g. ``x86-64-v3:8``, the AVX2
#: level every x86-64 CI machine of the last decade has). Unset: Dr.Jit's default, the host CPU
#: and its widest vectors (16 lanes with AVX-512, 8 with AVX2). docs/reproducibility.md.
LLVM_TARGET_ENV = "GLOWSIM_LLVM_TARGET"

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
    if chosen.startswith("llvm"):
        pin_llvm_target(os.environ.get(LLVM_TARGET_ENV) or None)
    _selected = chosen
    return chosen


def _drjit_core() -> ctypes.CDLL:
    import drjit

    return ctypes.CDLL(os.path.join(os.path.dirname(drjit.__file__), "libdrjit-core.so"))


def llvm_target() -> dict[str, object]:
    """Dr.Jit's LLVM code-generation target now: ``{"cpu", "vector_width", "avx512"}``.

    Read through Dr.Jit's C API (``jit_llvm_target_cpu`` and friends, not exposed in Python)."""
    try:
        lib = _drjit_core()
        cpu, feat, width = (lib._Z19jit_llvm_target_cpuv, lib._Z24jit_llvm_target_featuresv,
                            lib._Z21jit_llvm_vector_widthv)
    except (OSError, AttributeError):
        return {"cpu": None, "vector_width": None, "avx512": None}
    cpu.restype = feat.restype = ctypes.c_char_p
    width.restype = ctypes.c_uint32
    features = (feat() or b"").decode()
    return {"cpu": (cpu() or b"").decode() or None, "vector_width": int(width()),
            "avx512": "+avx512f" in features.split(",")}


#: LLVM's feature strings for the x86-64 micro-architecture levels (psABI); Dr.Jit reads the
#: string, not the CPU name, to choose its intrinsics, so both are passed.
_LEVEL_FEATURES = {
    "x86-64": "+sse2,+cx8,+cmov,+fxsr,+mmx,+sse",
    "x86-64-v2": "+sse2,+cx8,+cmov,+fxsr,+mmx,+sse,+cx16,+sahf,+popcnt,+sse3,+sse4.1,+sse4.2,"
                 "+ssse3",
    "x86-64-v3": "+sse2,+cx8,+cmov,+fxsr,+mmx,+sse,+cx16,+sahf,+popcnt,+sse3,+sse4.1,+sse4.2,"
                 "+ssse3,+avx,+avx2,+bmi,+bmi2,+f16c,+fma,+lzcnt,+movbe,+xsave",
}


def _parse_target(spec: str) -> tuple[str, int]:
    cpu, _, width_s = spec.partition(":")
    if cpu not in _LEVEL_FEATURES:
        raise UserError(f"${LLVM_TARGET_ENV}={spec!r}: unknown CPU level {cpu!r}",
                        f"use one of {', '.join(_LEVEL_FEATURES)}, optionally with :WIDTH "
                        "(4, 8 or 16), e.g. x86-64-v3:8")
    width = int(width_s) if width_s.isdigit() else (8 if cpu == "x86-64-v3" else 4)
    if width not in (4, 8, 16) or (width_s and not width_s.isdigit()):
        raise UserError(f"${LLVM_TARGET_ENV}={spec!r}: vector width {width_s!r}",
                        "use 4, 8 or 16, e.g. x86-64-v3:8")
    return cpu, width


def effective_llvm_target() -> dict[str, object]:
    """The LLVM target renders of this process use: the pin of $GLOWSIM_LLVM_TARGET when set,
    else Dr.Jit's host default (``{"cpu", "vector_width"}``)."""
    spec = os.environ.get(LLVM_TARGET_ENV)
    if spec:
        cpu, width = _parse_target(spec)
        return {"cpu": cpu, "vector_width": width}
    t = llvm_target()
    return {"cpu": t["cpu"], "vector_width": t["vector_width"]}


def pin_llvm_target(spec: str | None) -> None:
    """Pin Dr.Jit's LLVM target to ``spec`` (``CPU`` or ``CPU:WIDTH``, CPU one of
    ``x86-64``, ``x86-64-v2``, ``x86-64-v3``); ``None`` leaves Dr.Jit's host default. Must run
    before the first kernel is compiled (select_variant calls it)."""
    if not spec:
        return
    cpu, width = _parse_target(spec)
    lib = _drjit_core()
    fn = lib._Z19jit_llvm_set_targetPKcS0_j
    fn.argtypes = [ctypes.c_char_p, ctypes.c_char_p, ctypes.c_uint32]
    fn.restype = None
    fn(cpu.encode(), _LEVEL_FEATURES[cpu].encode(), width)


def current_variant() -> str | None:
    return _selected
