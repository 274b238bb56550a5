"""The platform a run's bits come from: CPU, instruction sets the kernels used, library versions.

Bits of a render, a camera frame or a network's output depend on more than the code: Dr.Jit's LLVM
back end compiles for the host's vector width (16 lanes with AVX-512, 8 with AVX2) and ATen and
oneDNN dispatch to AVX2 or AVX-512 kernels. A golden result records this so that ``glowsim
verify`` can compare exactly where the platform is the same and within documented tolerances
where it is not (docs/reproducibility.md).
"""
from __future__ import annotations

import os
import platform as _platform
import sys
from pathlib import Path
from typing import Any

#: Environment variables that pin an instruction set; a run records the ones that are set.
PIN_ENV = ("ATEN_CPU_CAPABILITY", "ONEDNN_MAX_CPU_ISA", "MKL_CBWR", "MKL_ENABLE_INSTRUCTIONS",
           "GLOWSIM_LLVM_TARGET")
#: The fields whose equality makes two platforms "the same" for bit-identical results.
KEY_FIELDS = ("cpu_vendor", "torch_isa", "avx512", "amx", "llvm_cpu", "llvm_vector_width", "pins",
              "versions")


def _cpuinfo() -> tuple[str | None, str | None, set[str]]:
    vendor = model = None
    flags: set[str] = set()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            key, _, value = line.partition(":")
            key = key.strip().lower()
            if key == "vendor_id" and vendor is None:
                vendor = value.strip()
            elif key == "model name" and model is None:
                model = " ".join(value.split())
            elif key == "flags" and not flags:
                flags = set(value.split())
    except OSError:
        pass
    return vendor, model or _platform.processor() or _platform.machine(), flags


def _versions() -> dict[str, str | None]:
    out: dict[str, str | None] = {"python": ".".join(map(str, sys.version_info[:3]))}
    for mod in ("torch", "numpy", "mitsuba", "drjit"):
        try:
            out[mod] = __import__(mod).__version__
        except Exception:          # noqa: BLE001 - a missing library is recorded as None
            out[mod] = None
    return out


def current_platform() -> dict[str, Any]:
    """This process's platform: CPU vendor and model, the ISA ATen dispatches to, AVX-512 / AMX,
    Dr.Jit's LLVM target (CPU and vector width), the pins in force and the library versions."""
    import torch

    from glowsim.scene.variant import effective_llvm_target

    vendor, model, flags = _cpuinfo()
    llvm = effective_llvm_target()
    return {"cpu_vendor": vendor, "cpu_model": model, "machine": _platform.machine(),
            "torch_isa": torch.backends.cpu.get_cpu_capability(),
            "avx512": "avx512f" in flags, "amx": "amx_tile" in flags,
            "llvm_cpu": llvm["cpu"], "llvm_vector_width": llvm["vector_width"],
            "pins": {k: os.environ[k] for k in PIN_ENV if os.environ.get(k)},
            "versions": _versions()}


def platform_key(p: dict[str, Any] | None) -> dict[str, Any] | None:
    """The part of a platform record that decides bit-identity (None: unknown)."""
    if not p or any(k not in p for k in KEY_FIELDS):
        return None
    return {k: p[k] for k in KEY_FIELDS}


def same_platform(a: dict[str, Any] | None, b: dict[str, Any] | None) -> bool:
    """True when both records are complete and agree on every field of KEY_FIELDS."""
    ka, kb = platform_key(a), platform_key(b)
    return ka is not None and ka == kb


def describe(p: dict[str, Any] | None) -> str:
    """A platform in a few words, e.g. ``AMD EPYC, ATen AVX2, Dr.Jit x86-64-v3 × 8``."""
    if not p:
        return "an unrecorded platform"
    if platform_key(p) is None:
        return f"{p.get('cpu_model') or p.get('machine') or 'unknown CPU'} (platform not fully recorded)"
    pins = ", pinned " + " ".join(f"{k}={v}" for k, v in p["pins"].items()) if p["pins"] else ""
    return (f"{p['cpu_model']}, ATen {p['torch_isa']}, Dr.Jit {p['llvm_cpu']} × "
            f"{p['llvm_vector_width']}{pins}")
