"""``--executor ray``: the groups of a run (or of a suite's runs) computed by long-lived Ray
actors, one per CPU of the cluster, each building the camera and the perception once.

What goes where:

- **Renders** are Ray tasks too (:func:`ray_render_map`): the views missing from the driver's
  render cache are cut into chunks of 8, each rendered by a task holding one CPU on any node,
  and their files (HDR, instance ids, view metadata) come back to the driver's cache.
- The **driver** (the ``glowsim bench`` process) plans the units (the protocol's groups,
  exactly as the local executor cuts them: ``glowsim.bench.worker.view_groups``), reads each
  group's views (HDR and focal length) and its render folder's annotations once, puts them in
  Ray's object store, and writes **every** file: the item images and the sealed item files, as
  each unit comes back. Workers need no shared file system; they need glowsim, its assets and
  the same code (checked: an actor whose item-determining sources or models differ from the
  driver's is refused with one line).
- An **actor** (:class:`_Actor`) sets the same process settings as a local pool worker
  (``glowsim.bench.executor.prepare_process``: the run's torch thread count, deterministic
  algorithms), builds the components with the run's factory, and runs whole units with a
  :class:`_RemoteWorker` — a ``Worker`` that reads the views it is sent and returns the files it
  would have written. So a unit's bits are those of the local executor, whatever the number of
  actors, the machines or the order the units finish in.
- **Faults**: actors are created with ``max_restarts`` and ``max_task_retries``: a worker process
  that dies mid-unit is restarted by Ray (its components built again) and the unit is run again
  from its start (a unit is a pure function of its inputs, so the retry gives the same bytes).
  A driver killed mid-run leaves the finished items on disk, and the same command resumes.

Ray is an optional dependency (``pip install 'glowsim[ray]'``); asking for it without it is a
one-line error.
"""
from __future__ import annotations

import os
import socket
from collections import Counter
from typing import Any, Sequence

import numpy as np

from glowsim.bench.config import Components, ComponentsFactory
from glowsim.bench.executor import Workers, prepare_process, progress_bar
from glowsim.bench.run_folder import source_sha256, strategy_weights
from glowsim.bench.worker import SceneRun, Unit, Worker
from glowsim.errors import UserError

#: How often Ray restarts a dead actor, and retries the unit it was running, before giving up.
MAX_RESTARTS = 4
MAX_TASK_RETRIES = 4


def import_ray():
    """The ``ray`` module, or a one-line error saying how to install it."""
    try:
        import ray
    except ImportError:
        raise UserError("--executor ray needs Ray, which is not installed",
                        "pip install 'glowsim[ray]' (or pip install 'ray>=2.9'), or use "
                        "--executor local") from None
    return ray


def connect(address: str | None, num_cpus: int | None = None) -> bool:
    """Connect to the Ray cluster at ``address`` (``host:port`` of ``ray start --head``, or
    ``auto``), or start a local instance when it is empty; True when this call started the
    connection (and should end it). An instance already connected in this process is reused."""
    ray = import_ray()
    if ray.is_initialized():
        return False
    kw: dict[str, Any] = {"log_to_driver": False, "include_dashboard": False}
    if address:
        kw["address"] = address
    else:
        kw["address"] = "local"
        kw["num_cpus"] = num_cpus
    try:
        ray.init(**kw)
    except (ConnectionError, ValueError, RuntimeError) as exc:
        where = f"--address {address}" if address else "a local Ray instance"
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise UserError(f"cannot connect to {where}: {first}",
                        "start the head with `ray start --head` and pass the address it prints "
                        "(host:6379), or leave --address out to start a local instance") from None
    return True


class _RemoteWorker(Worker):
    """A ``Worker`` on a machine without the driver's files: views from what the driver sent,
    files collected (in the order a local worker writes them) and returned to the driver."""

    def __init__(self, *args: Any, **kw: Any) -> None:
        super().__init__(*args, **kw)
        self.views: dict[int, tuple[np.ndarray, float | None]] = {}
        self.coco: dict[str, Any] = {}
        self.files: list[tuple[str, Any, Any]] = []

    def load_view(self, view: int):
        hdr, fx = self.views[int(view)]
        return np.array(hdr), fx          # a writable copy of the object store's read-only one

    def annotations(self) -> dict[str, Any]:
        return self.coco

    def write_image(self, rel: str, image: np.ndarray) -> None:
        self.files.append(("image", rel, np.ascontiguousarray(image)))

    def write_item(self, item: dict[str, Any]) -> None:
        self.files.append(("item", item["view"], item))


class _Actor:
    """One Ray actor: the components, built once, and a worker per scene run."""

    def __init__(self, runs: Sequence[SceneRun], factory: ComponentsFactory) -> None:
        config = runs[0].config
        prepare_process(config.threads)
        self.workers = Workers(runs, factory(config), worker_class=_RemoteWorker)
        self.strategies = _strategies_of(runs)

    def identity(self) -> dict[str, Any]:
        """What must match the driver's: the item sources, the components' identity and the
        strategies' own weights."""
        return {"source_sha256": source_sha256(),
                "components": self.workers.components.identity,
                "weights": strategy_weights(self.strategies),
                "host": socket.gethostname(), "pid": os.getpid()}

    def run(self, unit: Unit, data: dict[str, Any]) -> list[tuple[str, Any, Any]]:
        worker = self.workers.of(unit.run)
        worker.views = data["views"]
        worker.coco = data["coco"]
        worker.files = []
        worker.run_group(*unit.group)
        files, worker.files = worker.files, []
        return files


def _unit_data(run: SceneRun, views: Sequence[int], coco_cache: dict[int, Any],
               index: int) -> dict[str, Any]:
    """What an actor needs of the driver's files for a group: its views and the annotations."""
    from glowsim.bench.views import load_view
    from glowsim.scene.dataset import read_annotations

    if index not in coco_cache:
        coco_cache[index] = read_annotations(run.render_dir)
    return {"views": {int(v): load_view(run.render_dir, int(v)) for v in views},
            "coco": coco_cache[index]}


def _strategies_of(runs: Sequence[SceneRun]) -> tuple[str, ...]:
    """The strategies the scene runs select, each once, in order: whose own weights the driver and
    every actor must agree on."""
    return tuple(dict.fromkeys(s for r in runs for s in r.config.strategies))


def _check_identity(got: dict[str, Any], components: Components, weights: dict[str, str]) -> None:
    """Refuse actors whose sources, components or strategies' own weights (``weights``: the
    driver's ``strategy_weights``, e.g. the learned policy's digest) differ from the driver's."""
    if got["source_sha256"] != source_sha256():
        raise UserError(f"the Ray worker on {got['host']} runs other glowsim sources "
                        f"({got['source_sha256'][:12]}, the driver {source_sha256()[:12]})",
                        "install the same glowsim checkout on every node")
    if got["components"] != components.identity:
        raise UserError(f"the Ray worker on {got['host']} has other models or sensor "
                        f"({got['components']}, the driver {components.identity})",
                        "install the same weights on every node (assets/models/)")
    if got.get("weights") != weights:
        raise UserError(f"the Ray worker on {got['host']} has other strategy weights "
                        f"({got.get('weights')}, the driver {weights})",
                        "install the same assets/models/ (policy.pt included) on every node")


def run_units_ray(runs: Sequence[SceneRun], components: Components, factory: ComponentsFactory,
                  todo: list[Unit], total: int, address: str | None = None,
                  actors: int | None = None) -> None:
    """Compute the ``todo`` units on Ray actors (``actors`` of them; default one per CPU of the
    cluster), writing every file here, with one progress bar over the ``total`` items."""
    if not todo:
        return
    ray = import_ray()
    started = connect(address, num_cpus=actors)
    bar, done = progress_bar(runs, todo, total)
    handles: list[Any] = []
    try:
        cpus = int(ray.cluster_resources().get("CPU", 1))
        n = max(1, min(actors or cpus, cpus, len(todo)))
        actor_class = ray.remote(num_cpus=1, max_restarts=MAX_RESTARTS,
                                 max_task_retries=MAX_TASK_RETRIES)(_Actor)
        handles = [actor_class.remote(list(runs), factory) for _ in range(n)]
        weights = strategy_weights(_strategies_of(runs))
        for got in ray.get([h.identity.remote() for h in handles]):
            _check_identity(got, components, weights)
        workers = Workers(runs, components)       # the driver's own: it writes every file
        coco: dict[int, Any] = {}
        data_refs: dict[tuple[int, tuple[int, ...]], Any] = {}

        def data_of(unit: Unit):
            key = (unit.run, unit.group.views)
            if key not in data_refs:
                data_refs[key] = ray.put(_unit_data(runs[unit.run], unit.group.views, coco,
                                                    unit.run))
            return data_refs[key]

        uses = Counter((u.run, u.group.views) for u in todo)    # a chunk's data is dropped
        queue = list(todo)                                       # after its last unit
        pending: dict[Any, tuple[Any, Unit]] = {}

        def submit(handle) -> None:
            if queue:
                unit = queue.pop(0)
                pending[handle.run.remote(unit, data_of(unit))] = (handle, unit)

        for h in handles:
            submit(h)
        while pending:
            (ref,), _ = ray.wait(list(pending), num_returns=1)
            handle, unit = pending.pop(ref)
            files = _get(ray, ref, unit)
            key = (unit.run, unit.group.views)
            uses[key] -= 1
            if not uses[key]:
                data_refs.pop(key, None)
            submit(handle)
            _write(workers.of(unit.run), files)
            done(unit)
    finally:
        bar.close()
        for h in handles:
            ray.kill(h, no_restart=True)
        if started:
            ray.shutdown()


def _render_task(fn, *args):
    """One chunk of views rendered in a Ray worker that holds one CPU: Dr.Jit is held to one
    thread, so the scheduler's one-task-per-CPU is what runs (renders with a fixed seed are the
    same bits for any thread count, tests/bench/test_suite.py)."""
    import drjit as dr

    dr.set_thread_count(1)
    return fn(*args)


def ray_render_map(address: str | None, actors: int | None = None):
    """A ``render_map`` for ``glowsim.scene.render.render_scene``: each chunk of missing views is a
    Ray task on any node of the cluster (one CPU each, retried when its worker dies), and the
    chunks' files come back to the driver, which puts them into its render cache. The nodes need
    the scene and its assets at the same path (the same checkout), as for the units."""

    def render_map(fn, calls):
        ray = import_ray()
        started = connect(address, num_cpus=actors)
        try:
            task = ray.remote(num_cpus=1, max_retries=MAX_TASK_RETRIES)(_render_task)
            refs = [task.remote(fn, *call) for call in calls]
            while refs:
                (ref,), refs = ray.wait(refs, num_returns=1)
                try:
                    yield _result(ray, ref)
                except ray.exceptions.WorkerCrashedError:
                    raise UserError(f"a Ray worker died {MAX_TASK_RETRIES + 1} times rendering "
                                    "views", "see the Ray logs (/tmp/ray/session_latest/logs); "
                                    "views already rendered are cached, rerun to resume") from None
        finally:
            if started:
                ray.shutdown()

    return render_map


def _result(ray, ref):
    """A task's result; its own error (a UserError, a bug) raised as it would be here."""
    try:
        return ray.get(ref)
    except ray.exceptions.RayTaskError as exc:
        cause = exc.as_instanceof_cause()
        if isinstance(cause, UserError):
            raise UserError(cause.message, cause.hint) from None
        raise


def _get(ray, ref, unit: Unit):
    """A unit's files; an error of the unit itself (a UserError, a bug) is raised as it would be
    by the local executor, a lost actor as one line."""
    try:
        return _result(ray, ref)
    except ray.exceptions.RayActorError:
        g = unit.group
        raise UserError(f"a Ray worker died {MAX_TASK_RETRIES + 1} times running {g.strategy} "
                        f"on views {g.views[0]}-{g.views[-1]}", "see the Ray logs "
                        "(/tmp/ray/session_latest/logs); finished items are kept, rerun to "
                        "resume") from None


def _write(worker: Worker, files: list[tuple[str, Any, Any]]) -> None:
    """Write a unit's files here, in the order the actor produced them (images, then items)."""
    for kind, key, payload in files:
        if kind == "image":
            worker.write_image(key, payload)
        else:
            worker.write_item(payload)


def actor_process_title() -> str:
    """The process title of an actor while it runs a unit (Ray's ``ray::Class.method``)."""
    return f"ray::{_Actor.__name__}.run"

