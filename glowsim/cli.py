"""The `glowsim` command line. Thin: each command parses its arguments and calls one library
function. A `UserError` becomes one line on stderr and exit code 2, never a traceback."""
from __future__ import annotations

import sys
from pathlib import Path

import click

from glowsim.errors import UserError


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="glowsim")
def cli() -> None:
    """glowsim: simulated camera-parameter optimisation for robot perception under severe lighting."""


# --------------------------------------------------------------------------------------- assets
@cli.group()
def assets() -> None:
    """Procedural meshes and textures for the object classes."""


@assets.command("build")
@click.option("--out", "out", type=click.Path(path_type=Path), default=None,
              help="assets folder (default: the repository's assets/)")
def assets_build(out: Path | None) -> None:
    """Generate assets/meshes/*.ply, assets/textures/*.png and assets/manifest.json."""
    from glowsim.scene.assets import build_assets

    build_assets(out)


# ---------------------------------------------------------------------------------------- scene
@cli.group()
def scene() -> None:
    """Inspect scenes written to glowsim's Mitsuba XML convention."""


@scene.command("check")
@click.argument("scene_xml", type=click.Path(path_type=Path))
def scene_check(scene_xml: Path) -> None:
    """Load SCENE_XML and list its objects by class, its scenery and its emitters."""
    from glowsim.scene.load import check_scene_report

    click.echo(check_scene_report(scene_xml))


# --------------------------------------------------------------------------------------- render
@cli.command()
@click.argument("scene_xml", type=click.Path(path_type=Path))
@click.option("--views", type=int, default=8, show_default=True, help="number of camera poses")
@click.option("--seed", type=int, default=0, show_default=True, help="seed of the pose sampler and renderer")
@click.option("--spp", type=int, default=64, show_default=True, help="samples per pixel")
@click.option("--resolution", default="640x480", show_default=True, help="WIDTHxHEIGHT")
@click.option("--out", "out", type=click.Path(path_type=Path), required=True, help="output folder")
@click.option("--variant", default=None, help="Mitsuba variant (default: llvm_ad_rgb, scalar_rgb fallback)")
@click.option("--max-depth", type=int, default=8, show_default=True, help="path tracer depth")
@click.option("--no-cache", is_flag=True, help="render even when the cache has the view")
def render(scene_xml: Path, views: int, seed: int, spp: int, resolution: str, out: Path,
           variant: str | None, max_depth: int, no_cache: bool) -> None:
    """Render SCENE_XML to linear HDR with exact ground truth from VIEWS sampled poses."""
    from glowsim.scene.render import render_command

    render_command(scene_xml, views=views, seed=seed, spp=spp, resolution=resolution, out=out,
                   variant=variant, max_depth=max_depth, use_cache=not no_cache)


# ---- further commands (sensor, perception, bench) are registered below this line ----


# ------------------------------------------------------------------------------- bench (issue 5)
@cli.command("strategies")
def strategies_cmd() -> None:
    """List the registered strategies, one line each."""
    from glowsim.bench.runner import strategies_listing

    click.echo(strategies_listing())


@cli.command("bench")
@click.option("--strategy", "strategy", default=None,
              help="a strategy, a comma-separated list, or 'all' (default: the paper's four)")
@click.option("--protocol", "protocol", default=None,
              help="protocol name (benchmarks/protocols/NAME.toml) or path (default: paper)")
@click.option("--scene", "scene", type=click.Path(path_type=Path), default=None,
              help="scene XML instead of the protocol's (default: scenes/tabletop_backlit.xml)")
@click.option("--out", "out", type=click.Path(path_type=Path), default=None,
              help="results folder (default: out/bench/PROTOCOL); an interrupted run resumes")
@click.option("--jobs", type=int, default=1, show_default=True,
              help="worker processes over views (same results as --jobs 1)")
@click.option("--threads", type=int, default=1, show_default=True,
              help="torch threads per worker (part of the run's identity: other bits otherwise)")
@click.option("--device", default="cpu", show_default=True, help="torch device (cpu, cuda)")
@click.option("--detector", "detector", type=click.Path(path_type=Path), default=None,
              help="detector weights (default: assets/models/detector.pt)")
@click.option("--flow", "flow", type=click.Path(path_type=Path), default=None,
              help="flow weights (default: assets/models/flow.pt)")
@click.option("--no-progress", is_flag=True, help="no progress bar")
def bench_cmd(strategy: str | None, protocol: str | None, scene: Path | None, out: Path | None,
              jobs: int, threads: int, device: str, detector: Path | None, flow: Path | None,
              no_progress: bool) -> None:
    """Run strategies on every view of a protocol; write results.json, table.md, images, figures."""
    from glowsim.bench.runner import bench_command

    bench_command(strategy=strategy, protocol=protocol, scene=scene, out=out, jobs=jobs,
                  threads=threads, device=device, detector=detector, flow=flow,
                  progress=not no_progress)


@cli.command("report")
@click.argument("folder", type=click.Path(path_type=Path))
@click.option("--view", type=int, default=None, help="the view of the figures (default: the one "
              "where the strategies differ most)")
def report_cmd(folder: Path, view: int | None) -> None:
    """Rebuild table.md and the figures of a bench folder from its results.json alone."""
    from glowsim.bench.report import report_command

    report_command(folder, view)


def main(argv: list[str] | None = None) -> int:
    try:
        cli.main(args=argv, prog_name="glowsim", standalone_mode=False)
    except UserError as exc:
        click.echo(f"glowsim: error: {exc.one_line()}", err=True)
        return exc.exit_code
    except click.exceptions.Abort:
        click.echo("glowsim: aborted", err=True)
        return 130
    except click.ClickException as exc:
        click.echo(f"glowsim: error: {exc.format_message()}", err=True)
        return exc.exit_code
    except KeyboardInterrupt:
        click.echo("glowsim: interrupted", err=True)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
