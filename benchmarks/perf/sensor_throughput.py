"""Throughput of the sensor model: batched captures per second at 640×480.

    python benchmarks/perf/sensor_throughput.py                  # uint8 captures, batch 32
    python benchmarks/perf/sensor_throughput.py --float          # differentiable path, fwd + bwd
    python benchmarks/perf/sensor_throughput.py --hdr out/render/view_000/hdr.exr
    python benchmarks/perf/sensor_throughput.py --no-noise-filter   # what the noise filter costs

Options vary per capture (random points of the paper7 space, so backlight compensation is on for
about half), as in an optimiser's population. The view is prepared once (glare, vignetting,
mosaic) and timed separately. Prints the median of --repeats timed batches and the machine.
"""
from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

import numpy as np
import torch

from glowsim.sensor.camera import Camera
from glowsim.sensor.params import OPTION_NAMES, SearchSpace
from glowsim.sensor.synthetic import backlit_hdr


def _cpu_name() -> str:
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=480)
    ap.add_argument("--threads", type=int, default=None, help="torch threads (default: torch's)")
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--preset", default="d435")
    ap.add_argument("--hdr", default=None, help="an EXR to capture (default: synthetic backlit view)")
    ap.add_argument("--float", dest="float_path", action="store_true",
                    help="time capture_float forward + backward instead of uint8 capture")
    ap.add_argument("--no-noise-filter", action="store_true",
                    help="the image processor's noise filter off (what it costs)")
    args = ap.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)

    if args.hdr:
        from glowsim.sensor.hdrio import read_exr
        hdr = read_exr(args.hdr)
    else:
        hdr = backlit_hdr(args.height, args.width, seed=0)
    cam = Camera(args.preset, device=args.device)
    if args.no_noise_filter:
        cam = Camera(cam.config.replace(**{"isp.noise_filter": False}), device=args.device)
    t0 = time.perf_counter()
    view = cam.prepare(hdr)
    prep_s = time.perf_counter() - t0

    space = SearchSpace.named("paper7")
    params = space.from_unit(np.random.default_rng(0).random((args.batch, space.dim)))
    seeds = list(range(args.batch))

    if args.float_path:
        x = torch.tensor(np.stack([p.vector() for p in params]), dtype=torch.float32)

        def once() -> None:
            xx = x.clone().requires_grad_(True)
            cam.capture_float(view, xx, seeds, names=OPTION_NAMES).mean().backward()
    else:
        def once() -> None:
            cam.capture(view, params, seeds)

    once()                                  # warm-up (allocator, caches, thread pool)
    if args.device.startswith("cuda"):
        torch.cuda.synchronize()
    rates, cpu = [], []
    for _ in range(args.repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        once()
        if args.device.startswith("cuda"):
            torch.cuda.synchronize()
        rates.append(args.batch / (time.perf_counter() - t0))
        cpu.append((time.process_time() - c0) / args.batch)
    h, w = hdr.shape[:2]
    what = "capture_float fwd+bwd" if args.float_path else "capture (uint8)"
    print(f"{what}, {w}x{h}, batch {args.batch}, preset {args.preset}, device {args.device}")
    print(f"machine: {_cpu_name()}, {os.cpu_count()} CPUs, torch {torch.__version__}, "
          f"{torch.get_num_threads()} torch threads, load average {os.getloadavg()[0]:.2f}")
    print(f"prepare (once per view): {prep_s * 1e3:.0f} ms")
    print(f"images/s: median {statistics.median(rates):.1f}  (min {min(rates):.1f}, max {max(rates):.1f}, "
          f"{args.repeats} batches)")
    # CPU time per image does not depend on what else runs on a shared machine: the rate the
    # threads would reach on cores of their own
    per = statistics.median(cpu)
    print(f"CPU time per image: median {per * 1e3:.2f} ms  → {torch.get_num_threads() / per:.0f} images/s "
          f"on {torch.get_num_threads()} idle cores")


if __name__ == "__main__":
    main()
