"""Lockstep evaluation (glowsim.bench.lockstep): every slot gets its own part of the shared
batches; with a batch-independent objective a group gives each optimiser exactly the candidates
it gets alone; views of different object counts share a batch; a failing slot stops its group."""
from __future__ import annotations

import threading

import numpy as np
import pytest
import torch

import bench_fakes
from glowsim.bench import context as context_module
from glowsim.bench.config import make_config
from glowsim.bench.lockstep import Lockstep
from glowsim.bench.protocol import load_protocol
from glowsim.bench.results import without_timings
from glowsim.bench.runner import run_benchmark
from glowsim.bench.worker import view_groups
from glowsim.errors import UserError

STRATEGIES = ["default", "auto", "nf", "nf_grad", "nf_grad_cma", "shim_gradient",
              "nf_grad_per_object"]


class Recording:
    """A perception whose values name the frames they came from: frame value v → v * 10, one
    entry per call in ``calls``."""

    batch = 4

    def __init__(self) -> None:
        self.calls: list[tuple[str, list[float]]] = []

    def log_prob(self, images):
        self.calls.append(("log_prob", images.flatten().tolist()))
        return images.flatten().double().numpy() * 10

    def detect_for_scoring(self, images):
        self.calls.append(("detect_for_scoring", images.flatten().tolist()))
        return [f"det {float(v)}" for v in images.flatten()]


def test_each_slot_gets_its_own_part_of_one_batch_per_kind_and_round():
    perception = Recording()
    lockstep = Lockstep(perception)

    def task(slot: int):
        def run(p):
            out = [p.log_prob(torch.arange(slot + 1.0) + 100 * slot)]   # slot s asks s + 1 frames
            if slot != 1:           # slot 1 ends after one request, the others ask again
                out.append(p.detect_for_scoring(torch.tensor([100.0 * slot + 50])))
            return out
        return run

    out = lockstep.run([task(s) for s in range(3)])
    np.testing.assert_array_equal(out[0][0], [0.0])
    np.testing.assert_array_equal(out[1][0], [1000.0, 1010.0])
    np.testing.assert_array_equal(out[2][0], [2000.0, 2010.0, 2020.0])
    assert out[0][1] == ["det 50.0"] and out[2][1] == ["det 250.0"] and len(out[1]) == 1
    # round 1: the six frames in slot order, in chunks of batch = 4; round 2: slots 0 and 2
    assert perception.calls == [("log_prob", [0.0, 100.0, 101.0, 200.0]),
                                ("log_prob", [201.0, 202.0]),
                                ("detect_for_scoring", [50.0, 250.0])]
    assert lockstep.batches == [("log_prob", 6, 3), ("detect_for_scoring", 2, 2)]


@pytest.mark.parametrize("error", [ValueError, KeyboardInterrupt])
def test_a_failing_slot_stops_its_group_and_its_error_is_raised(error):
    before = threading.active_count()
    reached = []

    def task(slot: int):
        def run(p):
            p.log_prob(torch.zeros(1))
            if slot == 1:
                raise error("slot 1 failed")
            reached.append((slot, "asks again"))
            p.log_prob(torch.zeros(1))
            reached.append((slot, "answered"))
        return run

    with pytest.raises(error, match="slot 1 failed"):
        Lockstep(Recording()).run([task(s) for s in range(4)])
    # slot 0 had its second turn before slot 1 failed in its own, and was stopped waiting
    assert reached == [(0, "asks again")]
    assert threading.active_count() == before  # every slot's thread has ended


def test_groups_are_the_protocols_never_the_jobs():
    assert view_groups([5, 1, 3, 2, 4], 2) == [(1, 2), (3, 4), (5,)]
    assert view_groups(range(3), 16) == [(0, 1, 2)]
    assert view_groups(range(3), 1) == [(0,), (1,), (2,)]


def test_the_costliest_groups_are_handed_out_first(tmp_path):
    """Longest-processing-time-first: nf_grad's costlier evaluations before nf's, a 16-view GA
    group before a 3-view one, all before the groups of strategies that evaluate few frames."""
    from glowsim.bench.worker import Group, SceneRun, Unit, costliest_first

    protocol = load_protocol("paper")
    cfg = make_config(protocol, ["default", "nf", "nf_grad"], out=tmp_path / "o")
    runs = [SceneRun(cfg, tmp_path, "id")]
    chunks = view_groups(range(19), 16)
    plan = [Unit(0, Group(s, c, c)) for c in chunks for s in ("default", "nf", "nf_grad",
                                                              "shim_gradient")]
    order = [(u.group.strategy, len(u.group.views)) for u in costliest_first(plan, runs)]
    assert order == [("nf_grad", 16), ("nf", 16), ("nf_grad", 3), ("nf", 3),
                     ("shim_gradient", 16), ("default", 16), ("shim_gradient", 3), ("default", 3)]
    assert sorted(costliest_first(plan, runs)) == sorted(plan)       # the same units, reordered


# ------------------------------------------------------------------------------- on the runner
_CAPTURE = context_module.RunContext.capture


def _protocol(tmp_path, lockstep: int):
    path = tmp_path / f"tiny_l{lockstep}.toml"
    path.write_text(bench_fakes.TINY_PROTOCOL.format(seed=7).replace(
        "lockstep = 2", f"lockstep = {lockstep}"))
    return load_protocol(path)


def _run(tmp_path, renders, lockstep: int, monkeypatch, components):
    """A run of STRATEGIES at ``lockstep``, and every unit point each (view, strategy) captured,
    in order."""
    seen: dict[tuple[int, str], list[list[float]]] = {}

    def recorded(self, x):
        seen.setdefault((self._view, self._strategy), []).extend(np.asarray(x).tolist())
        return _CAPTURE(self, x)

    monkeypatch.setattr(context_module.RunContext, "capture", recorded)
    cfg = make_config(_protocol(tmp_path, lockstep), STRATEGIES, out=tmp_path / f"l{lockstep}",
                      renders=renders, progress=False, report=False)
    return run_benchmark(cfg, components), seen


@pytest.mark.parametrize("objects", [None, (3, 1, 0)], ids=["same objects", "3, 1, 0 objects"])
def test_lockstep_gives_each_optimiser_the_candidates_it_gets_alone(tmp_path, monkeypatch,
                                                                    objects):
    """With an objective computed frame by frame (so batch-independent), a group of all three
    views and every item alone capture the same candidates and give the same items, also when
    the views show different numbers of objects (so different detections share a batch)."""
    renders = bench_fakes.write_renders(tmp_path / "renders", n_views=3, objects=objects)
    calls = []

    def components(config):
        built = bench_fakes.per_frame_components(config)
        calls.append(built.perception.calls)
        return built

    alone, seen_alone = _run(tmp_path, renders, 1, monkeypatch, components)
    together, seen_together = _run(tmp_path, renders, 3, monkeypatch, components)
    assert seen_alone == seen_together and len(seen_alone) == 3 * (len(STRATEGIES) - 2)
    assert without_timings(alone.results)["strategies"] == \
        without_timings(together.results)["strategies"]
    # alone, a GA step evaluates 1 frame; together, the three views' frames in one call
    assert max(calls[0]) == 4 and 1 in calls[0] and 3 in calls[1] and 1 not in calls[1]
    found = {v["view"]: len(v["detections"])
             for v in together.results["strategies"]["default"]["views"]}
    if objects is not None:
        assert len(set(found.values())) > 1, found      # the batches did mix detection counts


def test_lockstep_with_batched_perception_runs_every_strategy(tmp_path, monkeypatch):
    """The fakes' own (batched) perception on views of 3, 1 and 0 objects: every strategy runs in
    one group, spends its budget, and the same run twice gives the same bits."""
    renders = bench_fakes.write_renders(tmp_path / "renders", n_views=3, objects=(3, 1, 0))
    a, _ = _run(tmp_path, renders, 3, monkeypatch, bench_fakes.components)
    res = a.results["strategies"]
    assert [v["evaluations"] for v in res["nf_grad"]["views"]] == [9, 9, 9]
    assert [v["evaluations"] for v in res["nf_grad_cma"]["views"]] == [9, 9, 9]
    cfg = make_config(_protocol(tmp_path, 3), STRATEGIES, out=tmp_path / "again",
                      renders=renders, progress=False, report=False)
    b = run_benchmark(cfg, bench_fakes.components)
    assert without_timings(a.results) == without_timings(b.results)


def test_a_strategy_error_in_a_group_is_raised_as_it_would_be_alone(tmp_path):
    """A UserError raised in one slot's thread reaches the caller unchanged (one line on the
    command line)."""
    renders = bench_fakes.write_renders(tmp_path / "renders", n_views=3)
    path = tmp_path / "gain_only.toml"
    path.write_text(bench_fakes.TINY_PROTOCOL.format(seed=1).replace(
        'name = "paper7"', 'names = ["gain"]\nlo = [0.0]\nhi = [128.0]'))
    cfg = make_config(load_protocol(path), ["shim_gradient"], out=tmp_path / "o",
                      renders=renders, progress=False)
    with pytest.raises(UserError, match="controls the exposure"):
        run_benchmark(cfg, bench_fakes.components)
