#!/usr/bin/env bash
# The `ci` protocol under each instruction-set pin, each in a fresh render cache, into
# OUT/ci_<name> (docs/reproducibility.md). Then compare two of them stage by stage:
#   python benchmarks/reproducibility/stage_diff.py OUT/ci_native OUT/ci_w16 \
#       --renders-a OUT/cache_native/bench/renders/* --renders-b OUT/cache_w16/bench/renders/*
set -euo pipefail
OUT="${1:-out/isa}"
mkdir -p "$OUT"
run() {
  local name=$1; shift
  rm -rf "$OUT/cache_$name" "$OUT/ci_$name"
  local t0=$SECONDS
  env GLOWSIM_CACHE="$OUT/cache_$name" "$@" python3 -m glowsim bench --protocol ci \
      --strategy default,auto,nf,nf_grad --out "$OUT/ci_$name" --no-progress > "$OUT/ci_$name.log" 2>&1
  echo "$name: $((SECONDS - t0)) s"
}
run native
run w16    GLOWSIM_LLVM_TARGET=x86-64-v3:16            # Dr.Jit at AVX-512's vector width
run w4     GLOWSIM_LLVM_TARGET=x86-64-v3:4
run atendef ATEN_CPU_CAPABILITY=default                # ATen's scalar kernels
run sse41  ONEDNN_MAX_CPU_ISA=SSE41                    # oneDNN without AVX
run pinned GLOWSIM_LLVM_TARGET=x86-64-v3:8 ATEN_CPU_CAPABILITY=avx2 ONEDNN_MAX_CPU_ISA=AVX2 MKL_CBWR=AVX2
