"""What a benchmark run is given: its settings (:class:`BenchConfig`) and its plug-ins, the camera
and the perception (:class:`Components`, built by a :data:`ComponentsFactory`).

The factory is not part of the settings: ``glowsim bench`` always uses :func:`default_components`
(the D435 model and the shipped or given weights); ``glowsim.bench.runner.run_benchmark`` takes
another one as an argument, which is how tests run on fakes. A factory must be a module-level
function, so that ``--jobs N`` workers receive it by name.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

from glowsim.bench.protocol import Protocol
from glowsim.bench.run_folder import display_path
from glowsim.errors import UserError

DEFAULT_SCENE = "scenes/tabletop_backlit.xml"
#: ``--executor``: where the groups of items run (glowsim.bench.executor, .ray_executor).
EXECUTORS = ("local", "ray")


@dataclass(frozen=True)
class BenchConfig:
    """Everything a run needs; picklable, so worker processes get it whole.

    ``renders``: an existing render folder (``glowsim render`` layout) to use instead of rendering
    the protocol's views.
    """

    protocol: Protocol
    scene: Path
    strategies: tuple[str, ...]
    out: Path
    jobs: int = 1
    threads: int = 1
    device: str = "cpu"
    detector_weights: Path | None = None
    flow_weights: Path | None = None
    renders: Path | None = None
    progress: bool = True
    report: bool = True
    #: Where groups run: ``local`` (this process or ``jobs`` spawned ones) or ``ray`` (actors on
    #: the cluster at ``address``, a local instance when None; ``jobs`` 0: one per CPU).
    executor: str = "local"
    address: str | None = None


@dataclass
class Components:
    """The camera and the perception of a run, and what identifies them (weights' sha256, ...)."""

    camera: Any
    perception: Any
    identity: dict[str, Any] = field(default_factory=dict)


#: Builds a run's components from its config (a module-level function: workers get it by name).
ComponentsFactory = Callable[[BenchConfig], Components]


def default_components(config: BenchConfig) -> Components:
    """The D435 camera model of the protocol's preset and the shipped (or given) weights."""
    from glowsim.perception.weights import default_path, load_detector, load_flow, sha256_file
    from glowsim.sensor.camera import Camera
    from glowsim.strategies.objectives import Perception

    camera = Camera(config.protocol.sensor.preset, device=config.device)
    detector = load_detector(config.detector_weights).to(config.device)
    flow = load_flow(config.flow_weights, detector_path=config.detector_weights).to(config.device)
    det_path = Path(config.detector_weights or default_path("detector"))
    flow_path = Path(config.flow_weights or default_path("flow"))
    from glowsim.sensor.presets import preset_digest

    identity = {"sensor": config.protocol.sensor.preset,
                "sensor_config": preset_digest(config.protocol.sensor.preset),
                "detector_sha256": sha256_file(det_path), "flow_sha256": sha256_file(flow_path)}
    return Components(camera, Perception(detector, flow), identity)


def protocol_where(protocol: Protocol) -> str:
    """How a message names the protocol: its file, or its name when it has none."""
    return display_path(protocol.source) if protocol.source else f"protocol {protocol.name!r}"


def make_config(protocol: Protocol, strategies: Sequence[str] | None = None,
                scene: Path | str | None = None, out: Path | str | None = None,
                seeded: bool = False, **kw: Any) -> BenchConfig:
    """A BenchConfig with the defaults of ``glowsim bench``: the protocol's scene, the paper's four
    strategies, ``out/bench/<protocol>`` (``-<scene>`` when the scene is overridden, then
    ``-seed<N>`` when ``seeded``: the root seed was given on the command line)."""
    from glowsim.strategies.paper import PAPER_STRATEGIES
    from glowsim.strategies.registry import STRATEGIES

    names = tuple(strategies) if strategies else PAPER_STRATEGIES
    for name in names:
        STRATEGIES.get(name)
    if scene is None:
        scenes = protocol.scene_paths()
        if len(scenes) != 1:
            raise UserError(f"{protocol_where(protocol)}: scenes: this runner takes one scene, "
                            f"the protocol lists {len(scenes)}", "pick one with --scene")
        scene_path = scenes[0]
    else:
        scene_path = Path(scene)
    if out is None:
        suffix = "" if scene is None else f"-{scene_path.stem}"
        if seeded:
            suffix += f"-seed{protocol.root_seed}"
        out = Path("out") / "bench" / f"{protocol.name}{suffix}"
    executor = kw.pop("executor", "local") or "local"
    if executor not in EXECUTORS:
        raise UserError(f"--executor {executor!r}: unknown executor",
                        f"write one of: {', '.join(EXECUTORS)}")
    given = kw.pop("jobs", None)
    threads = int(kw.pop("threads", 1))
    if given is not None and int(given) < 1:
        raise UserError(f"--jobs must be >= 1, got {given}",
                        "pass --jobs 1 (one worker) or the number of CPUs to use")
    if threads < 1:
        raise UserError(f"--threads must be >= 1, got {threads}", "pass --threads 1")
    jobs = (0 if executor == "ray" else 1) if given is None else int(given)
    address = kw.pop("address", None) or None
    if address is not None and executor != "ray":
        raise UserError(f"--address {address}: an address is for --executor ray",
                        "add --executor ray, or leave --address out")
    if address is not None:
        check_address(address)
    device = check_device(kw.pop("device", "cpu"))
    return BenchConfig(protocol=protocol, scene=scene_path, strategies=names, out=Path(out),
                       jobs=jobs, threads=threads, device=device, executor=executor,
                       address=address, **kw)


def check_address(address: str) -> str:
    """``--address``: ``auto`` (the cluster ``ray start`` made on this machine), ``HOST:PORT`` of
    the head (``ray start --head`` prints it), or ``ray://HOST:PORT`` (Ray Client); a one-line
    error otherwise (checked before anything connects)."""
    import re

    if address == "auto" or re.fullmatch(r"(ray://)?[A-Za-z0-9.\-]+:\d{1,5}", address):
        return address
    raise UserError(f"--address {address!r} is not a Ray cluster address",
                    "write HOST:PORT of the head node (e.g. 10.0.0.5:6379, printed by "
                    "`ray start --head`), auto, or leave it out to start a local Ray instance")


def check_device(device: str) -> str:
    """``device`` (``--device``) when torch can run on it here: ``cpu``, or ``cuda``/``cuda:N``
    when torch sees a GPU; a one-line error otherwise."""
    import torch

    try:
        dev = torch.device(device)
    except (RuntimeError, TypeError):
        raise UserError(f"--device {device!r} is not a torch device", "write cpu or cuda") from None
    if dev.type not in ("cpu", "cuda"):
        raise UserError(f"--device {device}: only cpu and cuda are supported", "write cpu or cuda")
    if dev.type == "cuda" and not torch.cuda.is_available():
        raise UserError(f"--device {device}: torch sees no GPU on this machine",
                        "run with --device cpu (the default)")
    if dev.type == "cuda" and dev.index is not None and dev.index >= torch.cuda.device_count():
        raise UserError(f"--device {device}: torch sees {torch.cuda.device_count()} GPU(s)",
                        "write cuda or cuda:0")
    return str(device)
