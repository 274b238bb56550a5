"""The benchmark runner: ``glowsim bench``.

For each view of the protocol and each strategy, the runner builds a small context (search space,
camera defaults, seeded streams, ``capture``, ``detect``, ``perception``), lets the strategy
choose the options, captures one final frame at them, detects on it and writes the item::

    OUT/run.json                          the run's identity (protocol, scene, code, models)
    OUT/items/<strategy>/view_XXX.json    one finished (view, strategy), written atomically
    OUT/images/<strategy>/view_XXX.png    its final captured frame (8-bit RGB)
    OUT/images/<strategy>/view_XXX_grad.png   its gradient image (16-bit, scaled by gradient_max)
    OUT/results.json, OUT/table.md, OUT/figures/   assembled at the end (glowsim.bench.results)

A run resumes: finished items are kept, only missing ones are computed; a folder whose
``run.json`` names another protocol, scene, code or models is refused, never mixed. Views are
rendered through the render cache into a folder under the cache (``$GLOWSIM_CACHE/bench``).

Seeds (all from the protocol's ``root_seed``, ``glowsim.rng.derive_seed``): evaluation ``i`` of
strategy ``s`` on view ``v`` is captured with noise seed ``(root, "view", v, "strategy", s,
"eval", i)``, the final frame with ``(…, "final")``, and the strategy's own draws come from
``(…, *path)`` (the GA: ``"optimizer"``). So every item is a pure function of the protocol, the
scene, the code and the models: ``--jobs N`` gives the same bits as ``--jobs 1``, because every
worker (and a ``--jobs 1`` run) uses the same fixed number of torch threads (``--threads``,
default 1; torch's CPU kernels give other bits for other thread counts, so the count is part of
the run's identity) and deterministic algorithms.
"""
from __future__ import annotations

import hashlib
import importlib
import json
import os
import signal
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator, Sequence

import numpy as np

from glowsim.bench.protocol import Protocol
from glowsim.bench.run_folder import (ITEM_FORMAT, display_path, identity_hash, image_rel,
                                      item_done, item_path, prepare_out, run_identity)
from glowsim.errors import UserError
from glowsim.io import write_json_atomic
from glowsim.paths import cache_dir
from glowsim.rng import derive_generator, derive_seed

DEFAULT_SCENE = "scenes/tabletop_backlit.xml"
DEFAULT_COMPONENTS = "glowsim.bench.runner:default_components"



# ----------------------------------------------------------------------------------- settings
@dataclass(frozen=True)
class BenchConfig:
    """Everything a run needs; picklable, so worker processes get it whole.

    ``renders``: an existing render folder (``glowsim render`` layout) to use instead of rendering
    the protocol's views. ``components``: ``"module:function"`` building the camera and the
    perception (see :func:`default_components`); tests plug in small fakes here.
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
    components: str = DEFAULT_COMPONENTS
    progress: bool = True
    report: bool = True
    #: test hook: ``"module:function"`` called as ``f(view, strategy)`` before each item.
    before_item: str | None = None


@dataclass
class Components:
    """The camera and the perception of a run, and what identifies them (weights' sha256, ...)."""

    camera: Any
    perception: Any
    identity: dict[str, Any] = field(default_factory=dict)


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
    identity = {"sensor": config.protocol.sensor.preset,
                "detector_sha256": sha256_file(det_path), "flow_sha256": sha256_file(flow_path)}
    return Components(camera, Perception(detector, flow), identity)


def _resolve(spec: str) -> Callable[..., Any]:
    module, _, name = spec.partition(":")
    return getattr(importlib.import_module(module), name)


# ------------------------------------------------------------------------------------- views
def check_protocol_views(protocol: Protocol) -> None:
    az = tuple(protocol.views.azimuth_deg)
    if az[1] - az[0] != 360.0:
        raise UserError(f"{_where(protocol)}: [views] azimuth_deg {list(az)}: only the full circle "
                        "is supported by the view sampler", "write azimuth_deg = [0.0, 360.0]")
    try:
        from glowsim.scene.views import _validate_band

        _validate_band(tuple(protocol.views.radius_m), tuple(protocol.views.elevation_deg))
    except UserError as exc:
        raise UserError(f"{_where(protocol)}: [views] {exc.message}",
                        "write e.g. radius_m = [0.35, 0.6] and elevation_deg = [40.0, 85.0]"
                        ) from None


def _where(protocol: Protocol) -> str:
    return display_path(protocol.source) if protocol.source else f"protocol {protocol.name!r}"


def render_key(protocol: Protocol, scene_hash: str) -> str:
    fields = {"scene_hash": scene_hash, "views": protocol.to_dict()["views"],
              "render": protocol.to_dict()["render"], "render_seed": protocol.seed("render")}
    return hashlib.sha256(json.dumps(fields, sort_keys=True).encode()).hexdigest()


def ensure_renders(protocol: Protocol, scene: Path, scene_hash: str, progress: bool) -> Path:
    """The protocol's views of ``scene``, rendered through the render cache (only missing views
    are rendered) into ``$GLOWSIM_CACHE/bench/renders/<key>``."""
    out = cache_dir() / "bench" / "renders" / render_key(protocol, scene_hash)[:20]
    if (out / "render.json").exists() and (out / "annotations.json").exists():
        return out
    from glowsim.scene.load import load_scene
    from glowsim.scene.render import render_scene
    from glowsim.scene.views import sample_views

    load_scene(scene)    # the checks of `glowsim scene check`: one-line errors before rendering
    v, r = protocol.views, protocol.render
    poses = sample_views(v.count, v.seed, radius=tuple(v.radius_m),
                         elevation_deg=tuple(v.elevation_deg))
    render_scene(scene, out, views=poses, seed=protocol.seed("render"), spp=r.spp,
                 resolution=tuple(r.resolution), max_depth=r.max_depth, progress=progress)
    return out


def _render_info(render_dir: Path) -> dict[str, Any]:
    try:
        return json.loads((Path(render_dir) / "render.json").read_text())
    except (OSError, ValueError):
        raise UserError(f"{render_dir} has no readable render.json",
                        "is it a folder written by `glowsim render`?") from None


def view_indices(render_dir: Path) -> list[int]:
    from glowsim.scene.dataset import read_annotations

    return sorted(int(img["id"]) for img in read_annotations(render_dir)["images"])


# -------------------------------------------------------------------------------- the context
class RunContext:
    """The ``StrategyContext`` of one (view, strategy); see ``glowsim.strategies.base``.

    Beyond that protocol: ``capture_float`` (the differentiable capture, for gradient-based
    strategies) and ``report``; and, set by the worker only for strategies whose class has
    ``uses_ground_truth = True`` (upper bounds), ``ground_truth`` (the view's
    ``glowsim.bench.scoring.GroundTruth``) and ``scoring`` (the protocol's thresholds).
    """

    def __init__(self, *, space, base_params, settings, root_seed: int, view: int,
                 strategy: str, camera, prepared, perception) -> None:
        self.space = space
        self.base_params = base_params
        self.defaults = np.asarray(space.to_unit(base_params), dtype=np.float64)
        self.settings = settings
        self.perception = perception
        self._root, self._view, self._strategy = root_seed, view, strategy
        self._camera, self._prepared = camera, prepared
        self._frames = 0
        self.exposures: list[int] = []
        self.extras: dict[str, Any] = {}

    def _path(self) -> tuple[Any, ...]:
        return ("view", self._view, "strategy", self._strategy)

    def rng(self, *path: str | int) -> np.random.Generator:
        return derive_generator(self._root, *self._path(), *path)

    def seed(self, *path: str | int) -> int:
        return derive_seed(self._root, *self._path(), *path)

    def params(self, x: np.ndarray) -> list:
        x = np.asarray(x, dtype=np.float64).reshape(-1, len(self.space.names))
        return list(self.space.from_unit(x, base=self.base_params))

    def capture(self, x: np.ndarray):
        """(k, n) unit points → uint8 (k, 3, H, W) frames, each a fresh noise draw."""
        params = self.params(x)
        seeds = [self.seed("eval", self._frames + i) for i in range(len(params))]
        cap = self._camera.capture(self._prepared, params, seeds)
        self._frames += len(params)
        self.exposures.extend(int(p.exposure) for p in cap.effective)
        return cap.images

    def capture_float(self, u):
        """Differentiable twin of :meth:`capture`: (k, n) unit points as a torch tensor (may
        require grad) → float (k, 3, H, W) frames in [0, 1] through ``Camera.capture_float``
        (straight-through rounding, reparameterised noise). Each frame gets the next evaluation
        seed, exactly as ``capture`` would, and counts as one evaluation; its forward values equal
        ``capture(u) / 255``. Auto modes are not run (strategies using it keep them off)."""
        import torch

        u = u.reshape(-1, len(self.space.names))
        lo = torch.tensor(np.array(self.space.lo, dtype=np.float64), dtype=u.dtype, device=u.device)
        hi = torch.tensor(np.array(self.space.hi, dtype=np.float64), dtype=u.dtype, device=u.device)
        opts = lo + u.clamp(0.0, 1.0) * (hi - lo)
        k = int(u.shape[0])
        seeds = [self.seed("eval", self._frames + i) for i in range(k)]
        images = self._camera.capture_float(self._prepared, opts, seeds,
                                            names=tuple(self.space.names), base=self.base_params)
        self._frames += k
        self.exposures.extend(int(p.exposure) for p in self.params(u.detach().cpu().numpy()))
        return images

    def detect(self, frames) -> list:
        return self.perception.detector.detect(frames)

    @property
    def frames(self) -> int:
        return self._frames

    def report(self, **values: Any) -> None:
        self.extras.update(values)


# --------------------------------------------------------------------------------- one item
class Worker:
    """Runs items in one process: holds the components and the last prepared views."""

    def __init__(self, config: BenchConfig, render_dir: Path, run_id: str,
                 components: Components | None = None) -> None:
        self.config = config
        self.render_dir = Path(render_dir)
        self.run_id = run_id
        self.components = components or _resolve(config.components)(config)
        self.space = config.protocol.search_space.build()
        self._prepared: dict[int, Any] = {}
        self._coco: dict[str, Any] | None = None

    def prepared(self, view: int):
        if view not in self._prepared:
            from glowsim.scene.dataset import load_render

            (rv,) = load_render(self.render_dir, views=[view])
            fx = (rv.meta.get("intrinsics") or {}).get("fx")
            cam = self.components.camera
            self._prepared = {view: cam.prepare(rv.hdr, focal_px=fx) if fx else cam.prepare(rv.hdr)}
        return self._prepared[view]

    def ground_truth(self, view: int):
        """The view's objects (``glowsim.bench.scoring.GroundTruth``), for strategies whose class
        has ``uses_ground_truth = True`` (upper bounds) only."""
        from glowsim.bench.results import ground_truth_of
        from glowsim.scene.dataset import read_annotations

        if self._coco is None:
            self._coco = read_annotations(self.render_dir)
        coco = self._coco
        categories = [c["name"] for c in sorted(coco["categories"], key=lambda c: c["id"])]
        anns = [a for a in coco["annotations"] if int(a["image_id"]) == int(view)]
        return ground_truth_of(anns, categories)

    def run_item(self, view: int, strategy: str) -> dict[str, Any]:
        """Run ``strategy`` on ``view``, write its images and item file, return the item."""
        from glowsim.sensor.params import CameraParams
        from glowsim.strategies.registry import STRATEGIES

        if self.config.before_item:
            _resolve(self.config.before_item)(view, strategy)
        t0 = time.perf_counter()
        cls = STRATEGIES.get(strategy)
        base = CameraParams.default().replace(**dict(getattr(cls, "base_options", {}) or {}))
        p = self.config.protocol
        ctx = RunContext(space=self.space, base_params=base, settings=p.optimizer,
                         root_seed=p.root_seed, view=view, strategy=strategy,
                         camera=self.components.camera, prepared=self.prepared(view),
                         perception=self.components.perception)
        if getattr(cls, "uses_ground_truth", False):
            # Only upper bounds see the answer: the view's objects and the scoring thresholds.
            ctx.ground_truth = self.ground_truth(view)
            ctx.scoring = p.scoring
        result = cls().run(ctx)
        item = self._final(ctx, result, view, strategy, cls)
        item["wall_s"] = round(time.perf_counter() - t0, 4)
        write_json_atomic(item_path(self.config.out, strategy, view), item)
        return item

    def _final(self, ctx: RunContext, result, view: int, strategy: str, cls) -> dict[str, Any]:
        from glowsim.bench.camera_time import camera_seconds, frames_seconds
        from glowsim.imageio import write_png

        x = np.clip(np.asarray(result.x, dtype=np.float64).reshape(-1), 0.0, 1.0)
        requested = ctx.params(x)[0]
        seed = ctx.seed("final")
        cap = ctx._camera.capture(ctx._prepared, [requested], [seed])
        effective = cap.effective[0]
        perception = ctx.perception
        dets = (perception.detect_for_scoring(cap.images)[0] if result.detections is None
                else result.detections)
        analysis = perception.analyse(cap.images)
        img = cap.images[0].permute(1, 2, 0).contiguous().cpu().numpy()
        grad = analysis.gradient.image[0].double().cpu().numpy()
        gmax = float(grad.max()) if grad.size else 0.0
        g16 = (np.zeros(grad.shape, np.uint16) if gmax <= 0 else
               np.round(grad / gmax * 65535.0).astype(np.uint16))
        out = self.config.out
        write_png(out / image_rel(strategy, view), img)
        write_png(out / image_rel(strategy, view, "_grad"), g16)
        exposures = ctx.exposures + [int(effective.exposure)]
        cam_s = camera_seconds(exposures)
        if effective.auto_exposure or effective.auto_white_balance:
            settle = int(self.components.camera.config.auto.frames)
            cam_s += frames_seconds(settle, float(effective.exposure))
        return {
            "format": ITEM_FORMAT, "run": self.run_id, "view": view, "strategy": strategy,
            "x": [float(v) for v in x], "options": effective.to_dict(),
            "requested": requested.to_dict(), "seed": seed,
            "objective": None if result.objective is None else float(result.objective),
            "evaluations": int(result.evaluations), "frames": ctx.frames + 1,
            "camera_s": float(cam_s),
            "trace": [float(v) for v in ctx.extras.get("trace", [])],
            "final": {"log_prob": float(analysis.gradient.log_prob[0]),
                      "roi_gradient": float(analysis.roi[0])},
            "detections": _detections_json(dets, perception.classes),
            "image": image_rel(strategy, view),
            "image_sha256": hashlib.sha256(np.ascontiguousarray(img).tobytes()).hexdigest(),
            "gradient_image": image_rel(strategy, view, "_grad"), "gradient_max": gmax,
        }


def _detections_json(dets, classes: Sequence[str]) -> list[dict[str, Any]]:
    from glowsim.bench.scoring import DetectionSet

    d = DetectionSet.named(dets, classes)
    return [{"label": name, "score": float(score), "box": [float(v) for v in box]}
            for box, name, score in zip(d.boxes, d.labels, d.scores)]


# ------------------------------------------------------------------------- torch determinism
@contextmanager
def torch_settings(threads: int) -> Iterator[None]:
    """A fixed torch thread count and deterministic algorithms (restored afterwards)."""
    import torch

    old_threads = torch.get_num_threads()
    old_det = torch.are_deterministic_algorithms_enabled()
    old_warn = torch.is_deterministic_algorithms_warn_only_enabled()
    os.environ.setdefault("CUBLAS_WORKSPACE_CONFIG", ":4096:8")   # deterministic cuBLAS
    torch.set_num_threads(int(threads))
    torch.use_deterministic_algorithms(True, warn_only=True)
    try:
        yield
    finally:
        torch.set_num_threads(old_threads)
        torch.use_deterministic_algorithms(old_det, warn_only=old_warn)


_WORKER: Worker | None = None


def _init_worker(config: BenchConfig, render_dir: str, run_id: str) -> None:
    global _WORKER
    signal.signal(signal.SIGINT, signal.SIG_IGN)   # the parent handles Ctrl-C and stops us
    os.environ.setdefault("OMP_NUM_THREADS", str(config.threads))
    os.environ.setdefault("CUBLAS_WORKSPACE_CONFIG", ":4096:8")   # deterministic cuBLAS
    import torch

    torch.set_num_threads(int(config.threads))
    torch.use_deterministic_algorithms(True, warn_only=True)
    _watch_parent(os.getppid())
    _WORKER = Worker(config, Path(render_dir), run_id)


def _watch_parent(parent: int) -> None:
    """End this worker when the runner that started it is gone (killed, not stopped cleanly), so
    no orphan keeps computing; a daemon thread that looks once a second."""
    import threading

    def watch() -> None:
        while True:
            time.sleep(1.0)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="glowsim-parent-watch", daemon=True).start()


def _run_in_worker(task: tuple[int, str]) -> tuple[int, str, float]:
    assert _WORKER is not None
    item = _WORKER.run_item(*task)
    return task[0], task[1], item["wall_s"]


# --------------------------------------------------------------------------------- the run
@dataclass(frozen=True)
class BenchRun:
    out: Path
    results: dict[str, Any]
    computed: int
    reused: int
    wall_s: float


def make_config(protocol: Protocol, strategies: Sequence[str] | None = None,
                scene: Path | str | None = None, out: Path | str | None = None, **kw: Any
                ) -> BenchConfig:
    """A BenchConfig with the defaults of ``glowsim bench``: the protocol's scene, the paper's four
    strategies, ``out/bench/<protocol>`` (``-<scene>`` when the scene is overridden)."""
    from glowsim.strategies.paper import PAPER_STRATEGIES
    from glowsim.strategies.registry import STRATEGIES

    names = tuple(strategies) if strategies else PAPER_STRATEGIES
    for name in names:
        STRATEGIES.get(name)
    if scene is None:
        scenes = protocol.scene_paths()
        if len(scenes) != 1:
            raise UserError(f"{_where(protocol)}: scenes: this runner takes one scene, the "
                            f"protocol lists {len(scenes)}", "pick one with --scene")
        scene_path = scenes[0]
    else:
        scene_path = Path(scene)
    if out is None:
        suffix = "" if scene is None else f"-{scene_path.stem}"
        out = Path("out") / "bench" / f"{protocol.name}{suffix}"
    jobs = int(kw.pop("jobs", 1))
    threads = int(kw.pop("threads", 1))
    if jobs < 1 or threads < 1:
        raise UserError(f"--jobs and --threads must be >= 1, got {jobs} and {threads}")
    return BenchConfig(protocol=protocol, scene=scene_path, strategies=names, out=Path(out),
                       jobs=jobs, threads=threads, **kw)


def run_benchmark(config: BenchConfig) -> BenchRun:
    """Render what is missing, run every missing (view, strategy) item, assemble the results."""
    from glowsim.bench.results import assemble_results
    from glowsim.scene.load import read_spec

    t_start = time.perf_counter()
    protocol = config.protocol
    if config.renders is not None:     # given views: the scene is whatever rendered them
        render_dir = Path(config.renders)
        scene_hash = _render_info(render_dir).get("scene_hash", "unknown")
    else:
        check_protocol_views(protocol)
        scene_hash = read_spec(config.scene).content_hash   # a bad scene: one line, early
    components = _resolve(config.components)(config)
    identity = run_identity(config, scene_hash, components.identity)
    run_id = identity_hash(identity)
    prepare_out(config.out, identity)
    if config.renders is None:
        render_dir = ensure_renders(protocol, config.scene, scene_hash, config.progress)
    views = view_indices(render_dir)
    todo = [(v, s) for v in views for s in config.strategies
            if not item_done(config.out, s, v, run_id)]
    total = len(views) * len(config.strategies)
    _run_items(config, render_dir, run_id, components, todo, total)
    results = assemble_results(config, identity, render_dir, views)
    wall = time.perf_counter() - t_start
    if config.report:
        from glowsim.bench.report import build_report

        build_report(config.out, results)
    return BenchRun(config.out, results, len(todo), total - len(todo), wall)


def _run_items(config: BenchConfig, render_dir: Path, run_id: str, components: Components,
               todo: list[tuple[int, str]], total: int) -> None:
    from tqdm import tqdm

    if not todo:
        return
    bar = tqdm(total=total, initial=total - len(todo), desc="bench", unit="item",
               disable=not config.progress, dynamic_ncols=True)
    try:
        if config.jobs == 1 or len(todo) == 1:
            with torch_settings(config.threads):
                worker = Worker(config, render_dir, run_id, components)
                for view, strategy in todo:
                    bar.set_postfix_str(f"view {view} {strategy}")
                    worker.run_item(view, strategy)
                    bar.update(1)
            return
        from multiprocessing import get_context

        pool = get_context("spawn").Pool(min(config.jobs, len(todo)), initializer=_init_worker,
                                         initargs=(config, str(render_dir), run_id))
        try:
            for view, strategy, _ in pool.imap_unordered(_run_in_worker, todo):
                bar.set_postfix_str(f"view {view} {strategy}")
                bar.update(1)
            pool.close()
        except BaseException:
            pool.terminate()     # Ctrl-C or an error: stop the workers; finished items stay
            raise
        finally:
            pool.join()
    finally:
        bar.close()


# ------------------------------------------------------------------------------- commands
def strategies_listing() -> str:
    """`glowsim strategies`: one line per registered strategy."""
    from glowsim.strategies.registry import STRATEGIES

    entries = STRATEGIES.entries()
    width = max((len(e.name) for e in entries), default=0)
    return "\n".join(f"{e.name:<{width}}  {e.description}" for e in entries)


def bench_command(strategy: str | None, protocol: str | None, scene: Path | None,
                  out: Path | None, jobs: int = 1, threads: int = 1, device: str = "cpu",
                  detector: Path | None = None, flow: Path | None = None,
                  progress: bool = True) -> BenchRun:
    """`glowsim bench`: parse the names, run, print where the results are and the totals."""
    from glowsim.bench.protocol import load_protocol
    from glowsim.strategies.registry import STRATEGIES

    proto = load_protocol(protocol or "paper")
    names = STRATEGIES.select(strategy) if strategy else None
    config = make_config(proto, names, scene=scene, out=out, jobs=jobs, threads=threads,
                         device=device, detector_weights=detector, flow_weights=flow,
                         progress=progress)
    run = run_benchmark(config)
    n_views = len(run.results["views"])
    from glowsim.bench.report import upper_bounds

    recs = run.results["strategies"]
    bounds = dict(zip(recs, upper_bounds(list(recs), run.results)))
    totals = ", ".join(f"{s}{' (upper bound)' if bounds[s] else ''} {r['correct_total']}"
                       for s, r in recs.items())
    print(f"{proto.name}: {n_views} views, correct detections: {totals}")
    print(f"wrote {run.out}/results.json, table.md, images/ and figures/ "
          f"({run.computed} items computed, {run.reused} reused) in {run.wall_s:.1f} s")
    return run
