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
