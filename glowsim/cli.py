"""The `glowsim` command line. Thin: each command parses its arguments and calls one library
function. A `UserError` becomes one line on stderr and exit code 2, a `WriteError` (a file that
could not be written) one line and exit code 74, never a traceback; `glowsim --verbose COMMAND`
adds the details (the traceback, what a native library printed about a bad file). Every command
has a one-line summary of its own (the list in `glowsim --help`), and every help page ends with
examples and the lists it refers to (protocols, suites, the paper's four strategies), read when
the page is shown from where they are defined."""
from __future__ import annotations

import sys
from pathlib import Path
from typing import Callable

import click

from glowsim.errors import UserError, set_verbose, verbose

# ------------------------------------------------------------------------------------ help
#: A help page's closing sections: (title, [(term, meaning), ...]), made when the page is shown.
Sections = Callable[[], list[tuple[str, list[tuple[str, str]]]]]


class _WithSections:
    """A command whose help ends with sections (examples, and lists read from where they are
    defined) made only when its help is shown, so a help page imports only what it lists."""

    def __init__(self, *args, sections: Sections | None = None, **kwargs) -> None:
        self.sections = sections
        super().__init__(*args, **kwargs)

    def format_epilog(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        super().format_epilog(ctx, formatter)
        for title, rows in (self.sections() if self.sections else []):
            with formatter.section(title):
                formatter.write_dl(rows)


class _Command(_WithSections, click.Command):
    pass


class _Group(_WithSections, click.Group):
    command_class = _Command
    group_class = type            # subgroups are _Group too


def _examples(*rows: tuple[str, str], more: Sections | None = None) -> Sections:
    return lambda: [("Examples", list(rows)), *(more() if more else [])]


def _description(protocol_file: Path) -> str:
    """A protocol file's description: a TOML read, not the whole validation (which imports the
    optimisers)."""
    import tomllib

    return tomllib.loads(protocol_file.read_text(encoding="utf-8")).get("description", "")


def _protocols() -> list[tuple[str, list[tuple[str, str]]]]:
    """The shipped protocols with their descriptions."""
    from glowsim.bench.protocol import protocol_names, protocol_path

    rows = [(name, _description(protocol_path(name))) for name in protocol_names()]
    return [("Protocols (--protocol NAME: benchmarks/protocols/NAME.toml, or a path)", rows)]


def _bench_lists() -> list[tuple[str, list[tuple[str, str]]]]:
    """The protocols, the suites (each its own protocols), and the paper's four strategies (the
    default of --strategy) as the strategy registry describes them."""
    from glowsim.bench.suite import suite_dir, suite_names
    from glowsim.strategies.paper import PAPER_STRATEGIES
    from glowsim.strategies.registry import STRATEGIES

    suites = []
    for name in suite_names():
        folder = suite_dir(name)
        own = sorted(f.stem for f in folder.glob("*.toml"))
        main_file = folder / f"{name}.toml"
        text = _description(main_file) if main_file.is_file() else ""
        suites.append((name, f"{text} (--protocol: {', '.join(own)})".strip()))
    return [*_protocols(), ("Suites (--suite NAME: benchmarks/suites/NAME/)", suites),
            ("The paper's four strategies (the default of --strategy)",
             [(n, STRATEGIES.entry(n).description) for n in PAPER_STRATEGIES])]


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]},
             sections=_examples(
                 ("glowsim bench --protocol ci --strategy nf_grad",
                  "a first run: the ci smoke protocol, the paper's method; results in "
                  "out/bench/ci/"),
                 ("glowsim bench", "the paper's protocol with the paper's four strategies"),
                 ("glowsim strategies", "every registered strategy, one line each"),
                 ("glowsim COMMAND --help", "a command's options, with examples"),
                 more=_protocols))
@click.version_option(package_name="glowsim")
@click.option("-v", "--verbose", "verbose_flag", is_flag=True,
              help="show the details of an error: its traceback and what a native library "
                   "(OpenEXR) printed about a bad file")
def cli(verbose_flag: bool) -> None:
    """glowsim: simulated camera-parameter optimisation for robot perception under severe lighting."""
    if verbose_flag:
        set_verbose(True)


# --------------------------------------------------------------------------------------- assets
@cli.group(short_help="Rebuild the procedural meshes and textures in assets/.")
def assets() -> None:
    """Procedural meshes and textures for the object classes."""


@assets.command("build", short_help="Rebuild the meshes, textures and manifest in assets/.",
                sections=_examples(
    ("glowsim assets build", "rewrite assets/ and assets/manifest.json")))
@click.option("--out", "out", type=click.Path(path_type=Path), default=None,
              help="assets folder (default: the repository's assets/)")
def assets_build(out: Path | None) -> None:
    """Generate assets/meshes/*.ply, assets/textures/*.png and assets/manifest.json."""
    from glowsim.scene.assets import build_assets

    build_assets(out)


# ---------------------------------------------------------------------------------------- scene
@cli.group(short_help="Check a scene file; list members of the scene family.")
def scene() -> None:
    """Inspect scenes written to glowsim's Mitsuba XML convention."""


@scene.command("check", short_help="List a scene's objects, scenery and emitters.",
               sections=_examples(
    ("glowsim scene check scenes/tabletop_backlit.xml", "the benchmark scene")))
@click.argument("scene_xml", type=click.Path(path_type=Path))
def scene_check(scene_xml: Path) -> None:
    """Load SCENE_XML and list its objects by class, its scenery and its emitters."""
    from glowsim.scene.load import check_scene_report

    click.echo(check_scene_report(scene_xml))


@scene.command("family", short_help="List (or write) members of the scene family.",
               sections=_examples(
    ("glowsim scene family --count 5 --variant general", "the first five members"),
    ("glowsim render family:3 --views 4 --out out/family3", "render member 3")))
@click.option("--count", type=int, default=10, show_default=True, help="members to list")
@click.option("--seed0", type=int, default=0, show_default=True, help="first member's seed")
@click.option("--variant", type=click.Choice(["train", "ood", "dim", "lamp", "general"]), default="train",
              show_default=True, help="the family variant (glowsim.scene.family.VARIANTS)")
@click.option("--write", "write_dir", type=click.Path(path_type=Path), default=None,
              help="also write the members' XML files into this folder")
def scene_family(count: int, seed0: int, variant: str, write_dir: Path | None) -> None:
    """List (and optionally write) members of the in-distribution scene family by seed.

    Render one with `glowsim render family:SEED ...` (or `family-ood:SEED`)."""
    from glowsim.scene.family import list_family, write_family
    from glowsim.io import ensure_writable_dir

    if count <= 0:
        raise UserError(f"--count must be positive, got {count}")
    for member in list_family(count, seed0=seed0, variant=variant):
        click.echo(member.description)
    if write_dir is not None:
        paths = write_family(ensure_writable_dir(write_dir), count, seed0=seed0, variant=variant)
        click.echo(f"wrote {len(paths)} scene files to {write_dir}")


# --------------------------------------------------------------------------------------- render
@cli.command(short_help="Render a scene to linear HDR with exact ground truth.",
             sections=_examples(
                 ("glowsim render scenes/tabletop_backlit.xml --views 8 --out out/render",
                  "8 views of the benchmark scene")))
@click.argument("scene_xml", metavar="SCENE", type=click.Path(path_type=Path))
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
    """Render SCENE (a .xml file, or family:SEED / family-ood:SEED) to linear HDR with exact
    ground truth from VIEWS sampled poses."""
    from glowsim.scene.render import render_command

    render_command(scene_xml, views=views, seed=seed, spp=spp, resolution=resolution, out=out,
                   variant=variant, max_depth=max_depth, use_cache=not no_cache)


# ---- further commands (sensor, perception, bench) are registered below this line ----


# -------------------------------------------------------------------------------------- capture
@cli.command(short_help="Capture an HDR render as the D435 camera would.",
             sections=_examples(
                 ("glowsim capture out/render/view_000/hdr.exr --set exposure=300 --out a.png",
                  "one option over the defaults (--set again for more)"),
                 ("glowsim capture out/render/view_000/hdr.exr --auto --out auto.png",
                  "auto-exposure and auto white balance")))
@click.argument("hdr", type=click.Path(path_type=Path))
@click.option("--set", "settings", multiple=True, metavar="NAME=VALUE",
              help="a camera option over the defaults, e.g. --set exposure=300 (repeatable)")
@click.option("--out", "out", type=click.Path(path_type=Path), required=True, help="output PNG")
@click.option("--auto", is_flag=True, help="auto-exposure and auto white balance on")
@click.option("--seed", type=int, default=0, show_default=True, help="noise seed of the frame")
@click.option("--preset", "preset_name", default="d435", show_default=True,
              help="sensor preset (d435, ideal)")
def capture(hdr: Path, settings: tuple[str, ...], out: Path, auto: bool, seed: int,
            preset_name: str) -> None:
    """Capture HDR (an EXR from `glowsim render`) as the D435 would; print the options used."""
    from glowsim.sensor.commands import capture_command

    click.echo(capture_command(hdr, settings, out, auto=auto, seed=seed, preset_name=preset_name))


# ----------------------------------------------------------------------------- data (perception)
@cli.group(short_help="Make training images and COCO annotations.")
def data() -> None:
    """In-distribution training data for the detector and the flow."""


@data.command("make", short_help="Render and capture family scenes: PNGs, COCO annotations.",
              sections=_examples(
    ("glowsim data make --out out/data --images 400 --family-variant general",
     "400 images of the family the shipped weights are trained on (docs/perception.md)")))
@click.option("--out", "out", type=click.Path(path_type=Path), required=True, help="output folder")
@click.option("--images", type=int, required=True, help="number of images (train + val)")
@click.option("--seed", type=int, default=0, show_default=True, help="root seed of scenes, views and captures")
@click.option("--views-per-scene", type=int, default=8, show_default=True, help="views rendered per family member")
@click.option("--spp", type=int, default=16, show_default=True, help="samples per pixel of the renders")
@click.option("--resolution", default="320x240", show_default=True,
              help="stored WIDTHxHEIGHT (rendered and captured at --render-resolution, then area-reduced)")
@click.option("--render-resolution", "render_resolution", default=None,
              help="WIDTHxHEIGHT of the renders and captures, an integer multiple of --resolution "
                   "[default: twice --resolution]; equal to it stores the captures as they are")
@click.option("--val-fraction", type=float, default=0.1, show_default=True, help="fraction of scenes held out")
@click.option("--jobs", type=int, default=1, show_default=True, help="worker processes (one thread each)")
@click.option("--family-variant", default="train", show_default=True,
              help="scene family: train (normally lit), dim (dim rooms), lamp (a bright lamp "
                   "among the clutter, dark to normal rooms) or general (the COCO-like mix the "
                   "shipped weights are trained on: docs/perception.md)")
@click.option("--radius", default="0.35,0.6", show_default=True,
              help="camera distance band LO,HI in metres")
@click.option("--elevation", default="40,85", show_default=True,
              help="camera elevation band LO,HI in degrees (below 90)")
@click.option("--gain-trade", type=float, default=0.0, show_default=True,
              help="probability that a capture trades exposure for a random analog gain")
@click.option("--metering", default=None,
              help="exposure of the captures: frame (the camera's auto-exposure) or objects "
                   "(exposed for the objects' pixels); default objects for --family-variant lamp, "
                   "else frame")
@click.option("--denoise/--no-denoise", default=True, show_default=True,
              help="denoise each render (OIDN, albedo + normal) as the benchmark's renders are")
@click.option("--capture-resolution", "capture_resolution", default=None,
              help="WIDTHxHEIGHT the camera captures at, an integer multiple of the render size, "
                   "which is upsampled to it [default: the render size]; e.g. "
                   "--render-resolution 320x240 --capture-resolution 640x480: the benchmark's "
                   "camera at a quarter of the render cost")
def data_make(out: Path, images: int, seed: int, views_per_scene: int, spp: int, resolution: str,
              render_resolution: str | None, val_fraction: float, jobs: int, family_variant: str,
              radius: str, elevation: str, gain_trade: float, metering: str | None,
              denoise: bool, capture_resolution: str | None) -> None:
    """Render and capture family scenes: 8-bit PNGs and COCO train/val annotations in OUT."""
    from glowsim.perception.commands import data_make_command

    data_make_command(out, images, seed, views_per_scene, spp, resolution, val_fraction, jobs,
                      family_variant, metering, radius, elevation, gain_trade, render_resolution,
                      denoise, capture_resolution)


# ---------------------------------------------------------------------------- train (perception)
@cli.group(short_help="Train the detector or the normalizing flow.")
def train() -> None:
    """Train the detector and the normalizing flow (writes assets/models by default)."""


def _train_options(f):
    f = click.option("--threads", type=int, default=None, help="torch CPU threads")(f)
    f = click.option("--device", default="cpu", show_default=True, help="torch device (cpu, cuda)")(f)
    f = click.option("--tiny", is_flag=True, help="CI mode: 8+8 images, one epoch; needs --out")(f)
    f = click.option("--seed", type=int, default=0, show_default=True)(f)
    f = click.option("--out", "out", type=click.Path(path_type=Path), default=None,
                     help="weights folder (default: assets/models)")(f)
    return click.option("--data", "data_dir", type=click.Path(path_type=Path), required=True,
                        help="data set folder from `glowsim data make`")(f)


@train.command("detector", short_help="Train the detector; report its mAP on validation.",
               sections=_examples(
    ("glowsim train detector --data out/data --out out/models", "weights into out/models/"),
    ("glowsim train detector --data out/data --tiny --out out/tiny", "a seconds-long check")))
@_train_options
@click.option("--epochs", type=int, default=60, show_default=True)
@click.option("--batch-size", type=int, default=16, show_default=True)
@click.option("--lr", type=float, default=2e-3, show_default=True)
@click.option("--also-train", "also_train", type=click.Path(path_type=Path), multiple=True,
              help="another data set whose training split is added (validation stays --data's)")
@click.option("--init", "init", type=click.Path(path_type=Path), default=None,
              help="start from these detector weights (fine-tune) instead of a fresh model")
@click.option("--photometric", type=click.Choice(["none", "yolov4"]), default="none", show_default=True,
              help="photometric augmentation: yolov4 = YOLOv4's hue/saturation/exposure jitter and blur")
@click.option("--input-size", "input_size", default=None,
              help="the network's working WIDTHxHEIGHT [default: 320x240]; the data set's images "
                   "must be at least as large")
def train_detector_cmd(data_dir: Path, out: Path | None, seed: int, tiny: bool, device: str,
                       threads: int | None, epochs: int, batch_size: int, lr: float,
                       also_train: tuple[Path, ...], init: Path | None, photometric: str,
                       input_size: str | None) -> None:
    """Train the CenterNet-style detector; report pycocotools mAP on the validation split."""
    from glowsim.perception.commands import train_detector_command
    from glowsim.scene.views import parse_resolution

    train_detector_command(data_dir, out, epochs=epochs, batch_size=batch_size, lr=lr, seed=seed,
                           tiny=tiny, device=device, threads=threads,
                           also_train=tuple(also_train), init=init, photometric=photometric,
                           input_size=None if input_size is None else parse_resolution(input_size))


@train.command("flow", short_help="Train the flow on detector features; report log p.",
               sections=_examples(
    ("glowsim train flow --data out/data --out out/models",
     "on the features of out/models/detector.pt")))
@_train_options
@click.option("--detector", "detector", type=click.Path(path_type=Path), default=None,
              help="detector weights whose features are modelled (default: OUT/detector.pt)")
@click.option("--also-train", "also_train", type=click.Path(path_type=Path), multiple=True,
              help="another data set whose training split is added (held-out log p stays --data's)")
@click.option("--epochs", type=int, default=200, show_default=True)
@click.option("--batch-size", type=int, default=128, show_default=True)
@click.option("--lr", type=float, default=1e-4, show_default=True)
def train_flow_cmd(data_dir: Path, out: Path | None, seed: int, tiny: bool, device: str,
                   threads: int | None, detector: Path | None, also_train: tuple[Path, ...],
                   epochs: int, batch_size: int, lr: float) -> None:
    """Train the normalizing flow on detector features; report held-out log-likelihood."""
    from glowsim.perception.commands import train_flow_command

    train_flow_command(data_dir, out, detector_path=detector, epochs=epochs, batch_size=batch_size,
                       lr=lr, seed=seed, tiny=tiny, device=device, threads=threads,
                       also_train=tuple(also_train))


# ------------------------------------------------------------------- ood, correlate (perception)
def _experiment_options(f):
    f = click.option("--flow", "flow", type=click.Path(path_type=Path), default=None,
                     help="flow weights (default: assets/models/flow.pt)")(f)
    f = click.option("--detector", "detector", type=click.Path(path_type=Path), default=None,
                     help="detector weights (default: assets/models/detector.pt)")(f)
    f = click.option("--spp", type=int, default=16, show_default=True, help="samples per pixel of the renders")(f)
    f = click.option("--seed", type=int, default=0, show_default=True)(f)
    return click.option("--data", "data_dir", type=click.Path(path_type=Path), default=None,
                        help="use this data set's validation split as in-distribution images "
                             "(default: render held-out family members)")(f)


@cli.command("ood", short_help="The paper's OOD detection by -log p and by the gradient.",
             sections=_examples(("glowsim ood --out out/ood", "the shipped weights")))
@click.option("--out", "out", type=click.Path(path_type=Path), default=Path("out/ood"), show_default=True)
@click.option("--views", type=int, default=16, show_default=True, help="images per OOD set")
@click.option("--id-views", type=int, default=32, show_default=True, help="in-distribution images rendered when --data is not given")
@_experiment_options
def ood_cmd(out: Path, views: int, id_views: int, data_dir: Path | None, seed: int, spp: int,
            detector: Path | None, flow: Path | None) -> None:
    """TPR@5%FPR and AUROC of -log p and of the mean gradient on four OOD sets (paper Tables I-II)."""
    from glowsim.perception.commands import ood_command

    ood_command(out, data_dir=data_dir, views=views, id_views=id_views, seed=seed, spp=spp,
                detector_path=detector, flow_path=flow)


@cli.command("correlate", short_help="The paper's gradient in correct vs incorrect boxes.",
             sections=_examples(("glowsim correlate --out out/correlate", "the shipped weights")))
@click.option("--out", "out", type=click.Path(path_type=Path), default=Path("out/correlate"), show_default=True)
@click.option("--views", type=int, default=24, show_default=True, help="views per exposure setting")
@_experiment_options
def correlate_cmd(out: Path, views: int, data_dir: Path | None, seed: int, spp: int,
                  detector: Path | None, flow: Path | None) -> None:
    """Mean gradient inside correct vs incorrect boxes, in and out of distribution."""
    from glowsim.perception.commands import correlate_command

    correlate_command(out, data_dir=data_dir, views=views, seed=seed, spp=spp,
                      detector_path=detector, flow_path=flow)


# ------------------------------------------------------------------------------- bench (issue 5)
@cli.command("strategies", short_help="List the registered strategies, one line each.",
             sections=_examples(
    ("glowsim strategies", "each strategy's name and what it does")))
def strategies_cmd() -> None:
    """List the registered strategies, one line each."""
    from glowsim.bench.runner import strategies_listing

    click.echo(strategies_listing())


@cli.command("bench", short_help="Benchmark strategies on a protocol's views (the main job).",
             sections=_examples(
                 ("glowsim bench --protocol ci --strategy nf_grad",
                  "a first run: the ci smoke protocol, the paper's method; results in "
                  "out/bench/ci/"),
                 ("glowsim bench", "the paper's protocol, the paper's four strategies"),
                 ("glowsim bench --strategy all --jobs 2 --out out/all", "every strategy"),
                 ("glowsim bench --suite severe --protocol ci", "every scene of a suite"),
                 more=_bench_lists))
@click.option("--strategy", "strategy", default=None,
              help="a strategy, a comma-separated list, or 'all' (default: the paper's four, "
                   "listed below)")
@click.option("--protocol", "protocol", default=None,
              help="a protocol (listed below) or the path of a protocol file (default: paper)")
@click.option("--scene", "scene", type=click.Path(path_type=Path), default=None,
              help="scene XML instead of the protocol's (default: scenes/tabletop_backlit.xml)")
@click.option("--out", "out", type=click.Path(path_type=Path), default=None,
              help="results folder (default: out/bench/PROTOCOL); an interrupted run resumes")
@click.option("--suite", "suite", default=None,
              help="a suite (benchmarks/suites/NAME/): every scene of it, with a leaderboard; "
                   "--protocol then names one of its protocols (default: NAME)")
@click.option("--jobs", type=int, default=None,
              help="worker processes over views (same results as --jobs 1) [default: 1; with "
                   "--executor ray, the most actors: default one per CPU of the cluster]")
@click.option("--executor", type=click.Choice(["local", "ray"]), default="local",
              show_default=True, help="where items run: this machine, or a Ray cluster")
@click.option("--address", default=None,
              help="with --executor ray: the cluster's head (HOST:PORT from `ray start "
                   "--head`); empty: start a local Ray instance")
@click.option("--threads", type=int, default=1, show_default=True,
              help="torch threads per worker (part of the run's identity: other bits otherwise)")
@click.option("--device", default="cpu", show_default=True, help="torch device (cpu, cuda)")
@click.option("--detector", "detector", type=click.Path(path_type=Path), default=None,
              help="detector weights (default: assets/models/detector.pt)")
@click.option("--flow", "flow", type=click.Path(path_type=Path), default=None,
              help="flow weights (default: assets/models/flow.pt)")
@click.option("--root-seed", "root_seed", type=int, default=None,
              help="replace the protocol's root seed (views, noise, optimiser): another draw of "
                   "the experiment, for error bars; default out: out/bench/PROTOCOL-seedN")
@click.option("--no-progress", is_flag=True, help="no progress bar")
def bench_cmd(strategy: str | None, protocol: str | None, scene: Path | None, out: Path | None,
              suite: str | None, jobs: int | None, executor: str, address: str | None,
              threads: int, device: str, detector: Path | None, flow: Path | None,
              root_seed: int | None, no_progress: bool) -> None:
    """Run strategies on every view of a protocol (or of a suite's scenes); write results.json,
    table.md, images, figures."""
    from glowsim.bench.runner import bench_command

    bench_command(strategy=strategy, protocol=protocol, scene=scene, out=out, jobs=jobs,
                  threads=threads, device=device, detector=detector, flow=flow,
                  progress=not no_progress, suite=suite, executor=executor, address=address,
                  root_seed=root_seed)


@cli.command("report", short_help="Rebuild table.md and the figures of a bench folder.",
             sections=_examples(
                 ("glowsim report out/bench/ci", "from its results.json"),
                 ("glowsim report out/bench/paper --view 77 --fig4 fig4.jpg",
                  "view 77's figures, its Fig. 4 also as a JPEG")))
@click.argument("folder", type=click.Path(path_type=Path))
@click.option("--view", type=int, default=None, help="the view of the figures (default: the one "
              "where the strategies differ most)")
@click.option("--fig4", "fig4", type=click.Path(path_type=Path), default=None,
              help="also write the view's Fig. 4 to this file (.png or .jpg)")
def report_cmd(folder: Path, view: int | None, fig4: Path | None) -> None:
    """Rebuild table.md and the figures of a bench folder from its results.json and images."""
    from glowsim.bench.report import report_command

    report_command(folder, view, fig4)


@cli.command("verify", short_help="Rerun a protocol and compare it with a golden result.",
             sections=_examples(
                 ("glowsim verify --protocol ci", "against benchmarks/golden/ci.json"),
                 ("glowsim verify --from-run out/bench/ci --golden g.json",
                  "write a golden from a finished run"),
                 more=_protocols))
@click.option("--protocol", "protocol", default="ci", show_default=True,
              help="a protocol (listed below) or the path of a protocol file")
@click.option("--golden", "golden", type=click.Path(path_type=Path), default=None,
              help="golden result (default: benchmarks/golden/PROTOCOL.json)")
@click.option("--update", is_flag=True, help="rewrite the golden file on purpose; say what changed")
@click.option("--out", "out", type=click.Path(path_type=Path), default=None,
              help="keep the run in this folder (default: a temporary one, removed afterwards)")
@click.option("--jobs", type=int, default=1, show_default=True, help="worker processes")
@click.option("--mode", "mode", type=click.Choice(["auto", "exact", "cross-platform"]),
              default="auto", show_default=True,
              help="exact: every hash identical; cross-platform: counts and options exact, "
                   "frames, renders and objectives within bounds; auto: exact only on the "
                   "golden's platform")
@click.option("--from-run", "from_run", type=click.Path(path_type=Path), default=None,
              help="write --golden from this finished bench folder instead of running")
@click.option("--no-progress", is_flag=True, help="no progress bar")
def verify_cmd(protocol: str, golden: Path | None, update: bool, out: Path | None, jobs: int,
               mode: str, from_run: Path | None, no_progress: bool) -> None:
    """Run a protocol and compare it with a golden result (exactly on the golden's platform,
    within documented bounds elsewhere); exit 1 and name every difference."""
    from glowsim.bench.verify import golden_from_run, verify_command

    if from_run is not None:
        if golden is None:
            raise UserError("--from-run needs --golden FILE", "e.g. --golden out/golden.json")
        print(golden_from_run(from_run, golden))
        return
    status = verify_command(protocol, golden, update, out, jobs=jobs, progress=not no_progress,
                            mode=mode)
    if status:
        sys.exit(status)


def _details(exc: BaseException) -> None:
    """With --verbose, the traceback the one-line error leaves out."""
    if verbose():
        import traceback

        traceback.print_exception(exc, file=sys.stderr)


#: What Ctrl-C prints, in every command and phase (rendering, the bench's items, ...): every file
#: written before is whole, and the rerun reuses what was finished (docs/reliability.md).
INTERRUPTED = "glowsim: interrupted; rerun the same command to resume"


def main(argv: list[str] | None = None) -> int:
    was_verbose = verbose()
    try:
        return _main(argv)
    finally:
        set_verbose(was_verbose)    # --verbose is for this command (main is called in-process too)


def _main(argv: list[str] | None) -> int:
    from glowsim.io import write_error, writes_full_disk

    try:
        cli.main(args=argv, prog_name="glowsim", standalone_mode=False)
    except UserError as exc:
        _details(exc)
        click.echo(f"glowsim: error: {exc.one_line()}", err=True)
        return exc.exit_code
    except OSError as exc:
        if not writes_full_disk(exc):
            raise
        # A full disk met outside the shared writer (e.g. a library's own log file): one line too.
        _details(exc)
        err = write_error(Path(exc.filename or Path.cwd()), exc)
        click.echo(f"glowsim: error: {err.one_line()}", err=True)
        return err.exit_code
    except (click.exceptions.Abort, KeyboardInterrupt):    # click turns Ctrl-C into Abort
        click.echo(INTERRUPTED, err=True)
        return 130
    except click.ClickException as exc:
        click.echo(f"glowsim: error: {exc.format_message()}", err=True)
        return exc.exit_code
    return 0


if __name__ == "__main__":
    sys.exit(main())
