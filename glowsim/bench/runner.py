"""The benchmark run, ``glowsim bench``: render what is missing, compute every missing
(view, strategy) item, assemble and report::

    OUT/run.json                          the run's identity (protocol, scene, code, models)
    OUT/items/, OUT/images/               one item per (view, strategy): glowsim.bench.worker
    OUT/results.json, OUT/table.md, OUT/figures/   assembled at the end (glowsim.bench.results)

A run resumes: finished items are kept, only missing ones are computed (a resumed run says at
its start how many it reuses and computes; an interrupted one, how many it kept); a
folder whose ``run.json`` names another protocol, scene, code or models is refused, never mixed.
Every item is a pure function of the protocol, the scene, the code and the models (seeds:
glowsim.bench.context; ``--jobs``: glowsim.bench.executor). Items run in groups of the
protocol's ``[runner] lockstep`` views of one strategy (glowsim.bench.lockstep), and a group with
any item missing is run whole. The parts: settings and plug-ins (``config``), the views
(``renders``), a strategy's context (``context``), lockstep evaluation (``lockstep``), one group
(``worker``), where groups run (``executor``).
"""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from glowsim.bench.config import (BenchConfig, Components, ComponentsFactory, default_components,
                                  make_config)
from glowsim.bench.executor import run_units
from glowsim.bench.protocol import Protocol
from glowsim.bench.renders import check_protocol_views, ensure_renders, render_info, view_indices
from glowsim.bench.report import smoke_note
from glowsim.bench.run_folder import identity_hash, item_done, prepare_out, run_identity
from glowsim.bench.worker import Group, SceneRun, Unit, costliest_first, view_groups


@dataclass(frozen=True)
class BenchRun:
    out: Path
    results: dict[str, Any]
    computed: int
    reused: int
    wall_s: float


@dataclass(frozen=True)
class _Plan:
    """A scene's run made ready: its folder, identity and views, and the groups still to do."""

    run: SceneRun
    identity: dict[str, Any]
    views: list[int]
    todo: list[Group]

    @property
    def total(self) -> int:
        return len(self.views) * len(self.run.config.strategies)

    @property
    def to_compute(self) -> int:
        return sum(len(g.write) for g in self.todo)


def _scene_hash(config: BenchConfig) -> str:
    """The scene's content hash (or the given render folder's): a bad scene is one line, early."""
    from glowsim.scene.load import read_spec

    if config.renders is not None:     # given views: the scene is whatever rendered them
        return render_info(Path(config.renders)).get("scene_hash", "unknown")
    check_protocol_views(config.protocol)
    return read_spec(config.scene).content_hash


def _plan(config: BenchConfig, scene_hash: str, built: Components) -> _Plan:
    """The run's identity and folder, its renders (made when missing) and its missing groups."""
    identity = run_identity(config, scene_hash, built.identity)
    run_id = identity_hash(identity)
    prepare_out(config.out, identity)
    if config.renders is None:
        render_map = None
        if config.executor == "ray":                 # the views rendered on the cluster too
            from glowsim.bench.ray_executor import ray_render_map

            render_map = ray_render_map(config.address, config.jobs or None)
        render_dir = ensure_renders(config.protocol, config.scene, scene_hash, config.progress,
                                    render_map)
    else:
        render_dir = Path(config.renders)
    views = view_indices(render_dir)
    todo = []
    for chunk in view_groups(views, config.protocol.runner.lockstep):
        for s in config.strategies:
            missing = tuple(v for v in chunk if not item_done(config.out, s, v, run_id))
            if missing:
                todo.append(Group(s, chunk, missing))
    return _Plan(SceneRun(config, render_dir, run_id), identity, views, todo)


def _execute(plans: list[_Plan], built: Components, components: ComponentsFactory) -> None:
    """Compute the missing groups of every plan with the configured executor, one progress bar
    over all of them; Ctrl-C says how much is kept and how to go on."""
    config = plans[0].run.config
    runs = [p.run for p in plans]
    todo = costliest_first([Unit(i, g) for i, p in enumerate(plans) for g in p.todo], runs)
    total = sum(p.total for p in plans)
    try:
        if config.executor == "ray":
            from glowsim.bench.ray_executor import run_units_ray

            run_units_ray(runs, built, components, todo, total, address=config.address,
                          actors=config.jobs or None)
        else:
            run_units(runs, built, components, todo, total)
    except KeyboardInterrupt:          # Ctrl-C: finished items are on disk; say how many
        done = sum(item_done(p.run.config.out, s, v, p.run.run_id)
                   for p in plans for v in p.views for s in p.run.config.strategies)
        where = config.out if len(plans) == 1 else config.out.parent.parent
        _note(f"{done} of {total} items are done and kept in {where}")
        raise                          # the CLI's last line says how to go on (cli.INTERRUPTED)


def _check_executor(config: BenchConfig) -> None:
    """``--executor ray`` without Ray installed: one line before anything is rendered."""
    if config.executor == "ray":
        from glowsim.bench.ray_executor import import_ray

        import_ray()


def _finish(plan: _Plan) -> dict[str, Any]:
    from glowsim.bench.results import assemble_results

    config = plan.run.config
    results = assemble_results(config, plan.identity, plan.run.render_dir, plan.views)
    if config.report:
        from glowsim.bench.report import build_report

        build_report(config.out, results)
    return results


def run_benchmark(config: BenchConfig, components: ComponentsFactory = default_components
                  ) -> BenchRun:
    """Render what is missing, run every missing (view, strategy) item, assemble the results.
    ``components`` builds the camera and the perception (tests pass fakes here)."""
    t_start = time.perf_counter()
    _check_executor(config)
    scene_hash = _scene_hash(config)
    built = components(config)
    plan = _plan(config, scene_hash, built)
    if plan.to_compute < plan.total:
        _note(f"resuming {config.out}: {plan.total - plan.to_compute} of {plan.total} items "
              f"reused, {plan.to_compute} to compute")
    _execute([plan], built, components)
    results = _finish(plan)
    wall = time.perf_counter() - t_start
    return BenchRun(config.out, results, plan.to_compute, plan.total - plan.to_compute, wall)


def run_suite(protocol: Protocol, config: BenchConfig,
              components: ComponentsFactory = default_components) -> BenchRun:
    """Every scene of the suite protocol ``protocol`` as its own run in ``config.out``/scenes/,
    all their missing groups computed together (one progress bar), then the suite's
    results.json, table.md and heat map in ``config.out`` (glowsim.bench.suite)."""
    from glowsim.bench.suite import (assemble_suite, prepare_suite_out, scene_names,
                                     scene_protocol, suite_identity)

    t_start = time.perf_counter()
    _check_executor(config)
    out = Path(config.out)
    configs = [replace(config, protocol=scene_protocol(protocol, i),
                       scene=scene_protocol(protocol, i).scene_paths()[0],
                       out=out / "scenes" / name)
               for i, name in enumerate(scene_names(protocol))]
    hashes = [_scene_hash(c) for c in configs]     # every scene checked before anything runs
    prepare_suite_out(out, suite_identity(protocol, config.strategies))
    built = components(configs[0])
    plans = [_plan(c, h, built) for c, h in zip(configs, hashes)]
    total = sum(p.total for p in plans)
    to_compute = sum(p.to_compute for p in plans)
    if to_compute < total:
        _note(f"resuming {out}: {total - to_compute} of {total} items reused, {to_compute} to "
              "compute")
    _execute(plans, built, components)
    scene_results = [_finish(p) for p in plans]
    wall = time.perf_counter() - t_start
    results = assemble_suite(protocol, config.strategies, scene_results, out,
                             timing={"executor": config.executor, "jobs": int(config.jobs),
                                     "wall_s": round(wall, 3)})
    if config.report:
        from glowsim.bench.report import build_report

        build_report(out, results)
    return BenchRun(out, results, to_compute, total - to_compute, wall)


def _note(message: str) -> None:
    """A line about the run's progress on stderr (stdout holds its results)."""
    print(f"glowsim: {message}", file=sys.stderr, flush=True)


# ------------------------------------------------------------------------------- commands
def strategies_listing() -> str:
    """`glowsim strategies`: one line per registered strategy."""
    from glowsim.strategies.registry import STRATEGIES

    entries = STRATEGIES.entries()
    width = max((len(e.name) for e in entries), default=0)
    return "\n".join(f"{e.name:<{width}}  {e.description}" for e in entries)


def bench_command(strategy: str | None, protocol: str | None, scene: Path | None,
                  out: Path | None, jobs: int | None = None, threads: int = 1, device: str = "cpu",
                  detector: Path | None = None, flow: Path | None = None,
                  progress: bool = True, suite: str | None = None, executor: str = "local",
                  address: str | None = None, root_seed: int | None = None) -> BenchRun:
    """`glowsim bench`: parse the names, run, print where the results are and the totals."""
    from glowsim.bench.protocol import load_protocol
    from glowsim.bench.results import upper_bounds
    from glowsim.errors import UserError
    from glowsim.strategies.registry import STRATEGIES

    names = STRATEGIES.select(strategy) if strategy else None
    settings = dict(jobs=jobs, threads=threads, device=device, detector_weights=detector,
                    flow_weights=flow, progress=progress, executor=executor, address=address)
    if suite is not None:
        if root_seed is not None:
            raise UserError("--root-seed and --suite: a suite's scenes carry their own seeds",
                            "leave --root-seed out, or run one protocol without --suite")
        return _suite_command(suite, protocol, scene, out, names, settings)
    proto = load_protocol(protocol or "paper", root_seed=root_seed)
    config = make_config(proto, names, scene=scene, out=out, seeded=root_seed is not None,
                         **settings)
    run = run_benchmark(config)
    n_views = len(run.results["views"])
    recs = run.results["strategies"]
    bounds = dict(zip(recs, upper_bounds(list(recs), run.results)))
    totals = ", ".join(f"{s}{' (upper bound)' if bounds[s] else ''} {r['correct_total']}"
                       for s, r in recs.items())
    print(f"{proto.name}: {n_views} views, correct detections: {totals}")
    print(f"wrote {run.out}/results.json, table.md, images/ and figures/ "
          f"({run.computed} items computed, {run.reused} reused) in {run.wall_s:.1f} s")
    smoke = smoke_note(proto.name)
    if smoke:
        print(smoke)
    return run


def _suite_command(suite: str, protocol: str | None, scene: Path | None, out: Path | None,
                   names, settings: dict[str, Any]) -> BenchRun:
    """`glowsim bench --suite NAME [--protocol P]`: run the suite, print the leaderboard."""
    from glowsim.bench.suite import load_suite, scene_protocol
    from glowsim.errors import UserError

    if scene is not None:
        raise UserError("--scene and --suite: a suite brings its own scenes",
                        "leave --scene out, or run one scene without --suite")
    proto = load_suite(suite, protocol)
    if out is None:
        out = Path("out") / "bench" / proto.name
    config = make_config(scene_protocol(proto, 0), names, out=out, **settings)
    run = run_suite(proto, config)
    print(f"suite {proto.name}: {len(proto.scenes)} scenes; leaderboard (mean recall over "
          "scenes):")
    for e in run.results["leaderboard"]:
        rank = "-" if e["rank"] is None else str(e["rank"])
        bound = " (upper bound)" if e["upper_bound"] else ""
        print(f"  {rank:>2}. {e['strategy']}{bound}: {e['mean_recall']:.3f}, "
              f"{e['camera_s_per_view']:.1f} camera s per view")
    print(f"wrote {run.out}/results.json, table.md, figures/heatmap.png and scenes/ "
          f"({run.computed} items computed, {run.reused} reused) in {run.wall_s:.1f} s")
    return run
