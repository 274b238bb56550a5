#!/usr/bin/env bash
# Installs the system libraries glowsim needs on Debian/Ubuntu.
# Dr.Jit 1.5 (Mitsuba's llvm_ad_rgb variant) needs libLLVM >= 16: LLVM 14 and 15 abort with
# "LLVM ERROR: Cannot select ... fminimum". Debian 12's libllvm19 works.
set -euo pipefail
have_llvm() {
  for v in 16 17 18 19 20 21; do
    if ls /usr/lib/*/libLLVM-"$v"*.so* /usr/lib/*/libLLVM.so."$v"* >/dev/null 2>&1; then return 0; fi
  done
  return 1
}
if have_llvm; then
  echo "libLLVM >= 16 found"
  exit 0
fi
if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null; then
  apt-get update -qq
  for pkg in libllvm19 libllvm18 libllvm17 libllvm16; do
    if apt-get install -y -qq "$pkg" >/dev/null 2>&1; then echo "installed $pkg"; exit 0; fi
  done
  echo "warning: could not install libLLVM >= 16; glowsim will fall back to Mitsuba's scalar_rgb variant (slow)" >&2
else
  echo "warning: libLLVM >= 16 not found. Run as root: apt-get update && apt-get install -y libllvm19" >&2
  echo "         (glowsim falls back to Mitsuba's slow scalar_rgb variant until then)" >&2
fi
