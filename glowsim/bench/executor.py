"""Where groups of items run: in the runner's process (``--jobs 1``) or in a pool of spawned
worker processes (``--jobs N``), under the same torch settings; on a Ray cluster
(``--executor ray``): ``glowsim.bench.ray_executor``, with the same settings.

``--jobs N`` gives the same bits as ``--jobs 1`` because the groups are the protocol's
(``glowsim.bench.worker.view_groups``), a group always runs whole in one process, and every
process that computes groups uses the same fixed number of torch threads (``--threads``, default
1; torch's CPU kernels give other bits for other thread counts, so the count is part of the run's
identity) and deterministic algorithms: :func:`fix_torch`, the one place that sets them.
"""
from __future__ import annotations

import os
import signal
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator, Sequence

from glowsim.bench.config import Components, ComponentsFactory
from glowsim.bench.worker import SceneRun, Unit, Worker


# ------------------------------------------------------------------------- torch determinism
def fix_torch(threads: int) -> None:
    """``threads`` torch threads and deterministic algorithms (and cuBLAS) in this process."""
    os.environ.setdefault("CUBLAS_WORKSPACE_CONFIG", ":4096:8")   # deterministic cuBLAS
    import torch

    torch.set_num_threads(int(threads))
    torch.use_deterministic_algorithms(True, warn_only=True)


@contextmanager
def torch_settings(threads: int) -> Iterator[None]:
    """:func:`fix_torch` for the duration of a block; the caller's settings restored after."""
    import torch

    old_threads = torch.get_num_threads()
    old_det = torch.are_deterministic_algorithms_enabled()
    old_warn = torch.is_deterministic_algorithms_warn_only_enabled()
    fix_torch(threads)
    try:
        yield
    finally:
        torch.set_num_threads(old_threads)
        torch.use_deterministic_algorithms(old_det, warn_only=old_warn)


# -------------------------------------------------------------------------- worker processes
class Workers:
    """The :class:`Worker` of each scene run in one process, all sharing one set of components
    (a suite's scenes share the camera and the perception; built once per process)."""

    def __init__(self, runs: Sequence[SceneRun], components: Components,
                 worker_class: type[Worker] = Worker) -> None:
        self.runs = list(runs)
        self.components = components
        self.worker_class = worker_class
        self._workers: dict[int, Worker] = {}

    def of(self, index: int) -> Worker:
        if index not in self._workers:
            config, render_dir, run_id = self.runs[index]
            self._workers[index] = self.worker_class(config, Path(render_dir), run_id,
                                                     self.components)
        return self._workers[index]

    def run(self, unit: Unit) -> list[dict]:
        return self.of(unit.run).run_group(*unit.group)


_WORKERS: Workers | None = None


def prepare_process(threads: int) -> None:
    """A process that computes groups: ``threads`` OpenMP and torch threads, deterministic
    algorithms (the same in a pool worker and a Ray actor, so the bits are the same)."""
    os.environ.setdefault("OMP_NUM_THREADS", str(threads))
    fix_torch(threads)


def _init_worker(runs: Sequence[SceneRun], components: ComponentsFactory) -> None:
    global _WORKERS
    signal.signal(signal.SIGINT, signal.SIG_IGN)   # the parent handles Ctrl-C and stops us
    config = runs[0].config
    prepare_process(config.threads)
    _watch_parent(os.getppid())
    _WORKERS = Workers(runs, components(config))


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


def _run_in_worker(unit: Unit) -> Unit:
    assert _WORKERS is not None
    _WORKERS.run(unit)
    return unit


# ----------------------------------------------------------------------------------- the run
def progress_bar(runs: Sequence[SceneRun], todo: Sequence[Unit], total: int):
    """One bar over the ``total`` items of all the runs (those done before start it), and the
    function that advances it by a finished unit."""
    from tqdm import tqdm

    left = sum(len(u.group.write) for u in todo)
    config = runs[0].config
    bar = tqdm(total=total, initial=total - left, desc="bench", unit="item",
               disable=not config.progress, dynamic_ncols=True)
    several = len(runs) > 1

    def done(unit: Unit) -> None:
        g = unit.group
        where = f"{runs[unit.run].config.scene.stem} " if several else ""
        bar.set_postfix_str(f"{where}{g.strategy} views {g.views[0]}-{g.views[-1]}")
        bar.update(len(g.write))

    return bar, done


def run_units(runs: Sequence[SceneRun], components: Components, factory: ComponentsFactory,
              todo: list[Unit], total: int) -> None:
    """Compute the ``todo`` units in this process or a pool of spawned processes, with one
    progress bar over the ``total`` items. One job (or one unit) runs here with ``components``;
    more start ``config.jobs`` spawned workers, each building its own with ``factory``. Ctrl-C or
    an error stops the workers; finished groups stay on disk for the next run to reuse."""
    if not todo:
        return
    config = runs[0].config
    bar, done = progress_bar(runs, todo, total)
    try:
        if config.jobs == 1 or len(todo) == 1:
            with torch_settings(config.threads):
                workers = Workers(runs, components)
                for unit in todo:
                    workers.run(unit)
                    done(unit)
            return
        from multiprocessing import get_context

        pool = get_context("spawn").Pool(min(config.jobs, len(todo)), initializer=_init_worker,
                                         initargs=(list(runs), factory))
        try:
            for unit in pool.imap_unordered(_run_in_worker, todo):
                done(unit)
            pool.close()
        except BaseException:
            pool.terminate()     # Ctrl-C or an error: stop the workers; finished groups stay
            raise
        finally:
            pool.join()
    finally:
        bar.close()

