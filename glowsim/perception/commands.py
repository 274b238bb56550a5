"""The bodies of `glowsim data make`, `glowsim train detector` and `glowsim train flow`: parse,
call the library function, print a summary."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import click

from glowsim.errors import UserError


def data_make_command(out: Path, images: int, seed: int, views_per_scene: int, spp: int,
                      resolution: str, val_fraction: float, jobs: int = 1,
                      family_variant: str = "train", metering: str | None = None,
                      radius: str = "0.35,0.6", elevation: str = "40,85",
                      gain_trade: float = 0.0, render_resolution: str | None = None,
                      denoise: bool = True, capture_resolution: str | None = None) -> None:
    from glowsim.perception.data import make_dataset
    from glowsim.scene.views import parse_resolution

    info = make_dataset(out, images, seed, views_per_scene=views_per_scene, spp=spp,
                        resolution=parse_resolution(resolution), val_fraction=val_fraction,
                        jobs=jobs, family_variant=family_variant, metering=metering,
                        radius=_band(radius, "--radius"), elevation=_band(elevation, "--elevation"),
                        gain_trade=gain_trade,
                        render_resolution=None if render_resolution is None
                        else parse_resolution(render_resolution), denoise=denoise,
                        capture_resolution=None if capture_resolution is None
                        else parse_resolution(capture_resolution))
    c = info["counts"]
    click.echo(f"wrote {c['train']['images']} training and {c['val']['images']} validation images "
               f"({c['train']['annotations'] + c['val']['annotations']} boxes) to {out} "
               f"in {info['seconds']:.0f} s; {info['hash']}")


def _band(text: str, flag: str) -> tuple[float, float]:
    """'LO,HI' as two floats; a one-line error otherwise."""
    try:
        lo, hi = (float(x) for x in text.split(","))
    except ValueError:
        raise UserError(f"{flag} {text!r} is not a band", f"write it as LO,HI, e.g. {flag} 0.3,0.9") from None
    return lo, hi


def _ap_line(metrics: dict[str, Any]) -> str:
    per = metrics.get("per_class_ap50", {})
    return ", ".join(f"{k} {v:.3f}" if v is not None else f"{k} -" for k, v in per.items())


def train_detector_command(data_dir: Path, out: Path | None, **kw: Any) -> None:
    from glowsim.perception.train import train_detector

    entry = train_detector(data_dir, out, **kw)
    m = entry["metrics"]
    click.echo(f"detector: val mAP@0.5 {m['map50'] or 0:.3f}, mAP@[.5:.95] {m['map50_95'] or 0:.3f}, "
               f"recall at score >= {m['score_threshold']} {m['recall_at_threshold']:.3f} "
               f"(epoch {m['epoch']})")
    click.echo(f"per-class AP@0.5: {_ap_line(m)}")
    click.echo(f"wrote {Path(out) if out else 'assets/models'}/detector.pt ({entry['bytes'] / 1e6:.1f} MB, "
               f"sha256 {entry['sha256'][:12]}…) and its manifest entry")


def train_flow_command(data_dir: Path, out: Path | None, **kw: Any) -> None:
    from glowsim.perception.train import train_flow

    entry = train_flow(data_dir, out, **kw)
    click.echo(f"wrote {Path(out) if out else 'assets/models'}/flow.pt ({entry['bytes'] / 1e6:.1f} MB, "
               f"sha256 {entry['sha256'][:12]}…) and its manifest entry")


def ood_command(out: Path, **kw: Any) -> None:
    from glowsim.perception.ood import run_ood, table

    res = run_ood(out, **kw)
    click.echo(table(res))
    click.echo(f"wrote {out}/ood.json, ood.md and ood.png in {res['seconds']:.0f} s")


def correlate_command(out: Path, **kw: Any) -> None:
    from glowsim.perception.correlate import run_correlate, table

    res = run_correlate(out, **kw)
    click.echo(table(res))
    click.echo(f"wrote {out}/correlate.json, correlate.md and correlate.png in {res['seconds']:.0f} s")
