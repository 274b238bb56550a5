"""The benchmark runner on tiny synthetic views with a fake camera and detector (bench_fakes):
outputs, budget and box, resume after a kill, refusal of a foreign folder, --jobs 1 vs 2, and bad
input through the CLI."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import bench_fakes
from glowsim.bench.protocol import load_protocol
from glowsim.bench import worker as worker_module
from glowsim.bench.config import make_config
from glowsim.bench.results import load_results, without_timings
from glowsim.bench.run_folder import _ITEM_SOURCES
from glowsim.bench.runner import run_benchmark
from glowsim.cli import main
from glowsim.errors import UserError
from glowsim.paths import REPO_ROOT

PROTOCOL = bench_fakes.TINY_PROTOCOL


@pytest.fixture(scope="module")
def renders(tmp_path_factory) -> Path:
    return bench_fakes.write_renders(tmp_path_factory.mktemp("renders"), n_views=3)


def protocol(tmp_path: Path, seed: int = 7, **subs: str):
    text = PROTOCOL.format(seed=seed)
    for old, new in subs.items():
        text = text.replace(old, new)
    path = tmp_path / f"tiny_{seed}.toml"
    path.write_text(text)
    return load_protocol(path)


def run(tmp_path, renders, out="out", seed=7, strategies=None, **kw):
    cfg = make_config(protocol(tmp_path, seed), strategies, out=tmp_path / out, renders=renders,
                      progress=False, **kw)
    return run_benchmark(cfg, bench_fakes.components)


def test_outputs_budget_and_box(tmp_path, renders):
    r = run(tmp_path, renders)
    out = r.out
    assert r.computed == 12 and r.reused == 0
    res = load_results(out)
    assert res["strategy_order"] == ["default", "auto", "nf", "nf_grad"]
    assert res["protocol"]["name"] == "tiny" and res["scene_hash"] == "fake-scene"
    space = load_protocol(tmp_path / "tiny_7.toml").search_space.build()
    for name, rec in res["strategies"].items():
        assert set(rec["correct_per_class"]) == set(res["classes"])
        assert rec["correct_total"] == sum(rec["correct_per_class"].values())
        budget = 9 if name in ("nf", "nf_grad") else 0
        assert rec["evaluations"] == 3 * budget
        for v in rec["views"]:
            assert v["evaluations"] == budget and v["frames"] == budget + 1
            assert len(v["trace"]) == budget
            vals = np.array([v["options"][n] for n in space.names], float)
            if name != "auto":   # auto's exposure is the camera's, not the search box's
                assert np.all(vals >= space.lo) and np.all(vals <= space.hi)
            assert all(0.0 <= x <= 1.0 for x in v["x"])
            assert (out / v["image"]).is_file() and (out / v["gradient_image"]).is_file()
            assert all(d["status"] in ("correct", "false", "ignored", "unscored")
                       for d in v["detections"])
            assert v["correct"] == sum(d["status"] == "correct" for d in v["detections"])
        assert rec["camera_s"] > 0
    assert res["strategies"]["default"]["views"][0]["options"]["exposure"] == 166
    assert res["strategies"]["auto"]["views"][0]["options"]["auto_exposure"] is True
    table = (out / "table.md").read_text()
    assert "| **total** |" in table and "paper, real robot (83 views) | 45 | 42 | 71 | 114" in table
    assert list((out / "figures").glob("fig4_view_*.png"))
    assert list((out / "figures").glob("gradients_view_*.png"))


def test_same_run_twice_is_identical_and_reuses_everything(tmp_path, renders):
    a = run(tmp_path, renders, out="a")
    b = run(tmp_path, renders, out="b")
    assert without_timings(a.results) == without_timings(b.results)
    again = run(tmp_path, renders, out="a")
    assert again.computed == 0 and again.reused == 12
    assert without_timings(again.results) == without_timings(a.results)


def test_resume_after_kill(tmp_path, renders, monkeypatch):
    """Killed while writing the items of the default group of views {0, 1} (the costliest groups
    run first: nf_grad and nf on {0, 1}, nf_grad on {2}; then default's view 0 is not written):
    the resumed run recomputes that group whole, writes only what is missing, and gives the bits
    of an uninterrupted run."""
    log = tmp_path / "items.log"
    monkeypatch.setenv("BENCH_FAKES_LOG", str(log))
    monkeypatch.setenv("BENCH_FAKES_FAIL_AT", "6")
    write_item = worker_module.Worker.write_item

    def logged(self, item):
        bench_fakes.log_and_fail(item)
        return write_item(self, item)

    monkeypatch.setattr(worker_module.Worker, "write_item", logged)
    with pytest.raises(KeyboardInterrupt):
        run(tmp_path, renders, out="killed")
    first = log.read_text().splitlines()
    assert first == ["0 nf_grad", "1 nf_grad", "0 nf", "1 nf", "2 nf_grad", "0 default"]
    items = sorted((tmp_path / "killed" / "items").rglob("view_*.json"))
    assert len(items) == 5
    stamps = {p: p.stat().st_mtime_ns for p in items}
    monkeypatch.delenv("BENCH_FAKES_FAIL_AT")
    log.unlink()
    resumed = run(tmp_path, renders, out="killed")
    second = log.read_text().splitlines()
    assert resumed.computed == 7 and resumed.reused == 5
    assert set(second).isdisjoint(first[:5]) and first[5] in second
    assert all(p.stat().st_mtime_ns == t for p, t in stamps.items())   # not rewritten
    whole = run(tmp_path, renders, out="whole")
    assert without_timings(resumed.results) == without_timings(whole.results)
    for rel in ("images/nf/view_001.png", "images/nf_grad/view_002.png"):
        assert (resumed.out / rel).read_bytes() == (whole.out / rel).read_bytes()


def test_refuses_a_folder_of_another_protocol_or_code(tmp_path, renders):
    run(tmp_path, renders, out="x", strategies=["default"])
    with pytest.raises(UserError, match="protocol 'tiny' .*differs in root_seed.*never mixed"):
        run(tmp_path, renders, out="x", seed=8, strategies=["default"])
    run_file = tmp_path / "x" / "run.json"
    ident = json.loads(run_file.read_text())
    ident["code"]["source_sha256"] = "0" * 64
    run_file.write_text(json.dumps(ident))
    with pytest.raises(UserError, match="another code version"):
        run(tmp_path, renders, out="x", strategies=["default"])
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    with pytest.raises(UserError, match="holds no glowsim run"):
        run(tmp_path, renders, out="foreign", strategies=["default"])


def test_other_thread_count_is_another_run(tmp_path, renders):
    run(tmp_path, renders, out="t", strategies=["default"])
    with pytest.raises(UserError, match="torch threads"):
        run(tmp_path, renders, out="t", strategies=["default"], threads=2)


def test_jobs_1_and_2_give_identical_results(tmp_path, renders):
    one = run(tmp_path, renders, out="j1", strategies=["nf", "nf_grad"], jobs=1)
    two = run(tmp_path, renders, out="j2", strategies=["nf", "nf_grad"], jobs=2)
    assert two.computed == 6
    assert without_timings(one.results) == without_timings(two.results)
    for s in ("nf", "nf_grad"):
        for v in range(3):
            rel = f"images/{s}/view_{v:03d}.png"
            assert (one.out / rel).read_bytes() == (two.out / rel).read_bytes()


def test_real_camera_model_runs(tmp_path, renders):
    cfg = make_config(protocol(tmp_path), ["default", "auto", "nf_grad"], out=tmp_path / "real",
                      renders=renders, progress=False)
    res = run_benchmark(cfg, bench_fakes.real_camera_components).results
    assert res["strategies"]["nf_grad"]["evaluations"] == 27
    auto = res["strategies"]["auto"]["views"][0]["options"]
    assert auto["auto_exposure"] and auto["auto_white_balance"]


def test_a_cma_protocol_runs_at_its_own_budget(tmp_path, renders):
    cma = protocol(tmp_path, **{"population = 5\niterations = 4\nmutation_prob = 0.2\n":
                                "budget = 6\n", 'name = "ga"': 'name = "cma"'})
    assert cma.optimizer.settings() == {"budget": 6}
    cfg = make_config(cma, ["nf", "nf_grad_cma"], out=tmp_path / "cma", renders=renders,
                      progress=False)
    res = run_benchmark(cfg, bench_fakes.components).results
    for name in ("nf", "nf_grad_cma"):
        assert [v["evaluations"] for v in res["strategies"][name]["views"]] == [6, 6, 6]
    assert "optimiser `cma` (6 evaluations)" in (tmp_path / "cma" / "table.md").read_text()


def test_every_item_source_exists():
    """A renamed module would silently drop out of the run identity's source hash."""
    missing = [rel for rel in _ITEM_SOURCES if not (REPO_ROOT / rel).exists()]
    assert not missing
    bench = {rel for rel in _ITEM_SOURCES if rel.startswith("glowsim/bench/")}
    assert {f"glowsim/bench/{m}.py" for m in ("config", "renders", "context", "worker",
                                              "executor", "runner")} <= bench


# ------------------------------------------------------------------------------- bad input
def _cli(capsys, *args: str) -> tuple[int, str]:
    rc = main(list(args))
    err = capsys.readouterr().err.strip()
    return rc, err


@pytest.mark.parametrize("args, message", [
    (("bench", "--strategy", "nf_grd"), "unknown strategy 'nf_grd'; known: .*did you mean 'nf_grad'"),
    (("bench", "--strategy", "nf,"), "empty strategy name"),
    (("bench", "--protocol", "papr"), "unknown protocol 'papr'.*did you mean 'paper'"),
    (("bench", "--protocol", "ci", "--jobs", "0"), "--jobs must be >= 1, got 0"),
])
def test_bad_names_are_one_line_errors(capsys, args, message):
    rc, err = _cli(capsys, *args)
    assert rc == 2 and len(err.splitlines()) == 1
    import re
    assert re.search(message, err), err


def test_jobs_zero_names_only_what_the_user_passed(capsys):
    rc, err = _cli(capsys, "bench", "--protocol", "ci", "--jobs", "0")
    assert rc == 2 and "--threads" not in err and "--jobs 1" in err


def test_a_device_torch_cannot_use_is_a_one_line_error(capsys, monkeypatch):
    import torch

    rc, err = _cli(capsys, "bench", "--protocol", "ci", "--device", "mps")
    assert rc == 2 and len(err.splitlines()) == 1 and "only cpu and cuda" in err
    rc, err = _cli(capsys, "bench", "--protocol", "ci", "--device", "gpu0")
    assert rc == 2 and len(err.splitlines()) == 1 and "is not a torch device" in err
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    rc, err = _cli(capsys, "bench", "--protocol", "ci", "--device", "cuda")
    assert rc == 2 and len(err.splitlines()) == 1 and "torch sees no GPU" in err
    assert make_config(load_protocol("ci"), device="cpu").device == "cpu"


def test_bad_protocol_files_are_one_line_errors(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[views\ncount = 3\n")
    rc, err = _cli(capsys, "bench", "--protocol", str(bad))
    assert rc == 2 and "malformed TOML" in err and len(err.splitlines()) == 1
    text = PROTOCOL.format(seed=1).replace('name = "paper7"',
                                           'names = ["exposure"]\nlo = [1.0]\nhi = [20000.0]')
    wide = tmp_path / "wide.toml"
    wide.write_text(text)
    rc, err = _cli(capsys, "bench", "--protocol", str(wide))
    assert rc == 2 and "exposure" in err and "10000" in err and len(err.splitlines()) == 1
    text = PROTOCOL.format(seed=1).replace('name = "paper7"', 'names = ["exposur"]\nlo = [1.0]\n'
                                                              'hi = [200.0]')
    typo = tmp_path / "typo.toml"
    typo.write_text(text)
    rc, err = _cli(capsys, "bench", "--protocol", str(typo))
    assert rc == 2 and "did you mean 'exposure'" in err


def test_a_view_band_the_sampler_refuses_is_a_one_line_error(tmp_path, capsys):
    """The protocol reader allows elevations up to 90; the view sampler's own rule
    (glowsim.scene.views.validate_band) refuses them before anything is rendered."""
    text = PROTOCOL.format(seed=1).replace("elevation_deg = [40.0, 85.0]",
                                           "elevation_deg = [40.0, 90.0]")
    steep = tmp_path / "steep.toml"
    steep.write_text(text)
    rc, err = _cli(capsys, "bench", "--protocol", str(steep), "--out", str(tmp_path / "o"))
    assert rc == 2 and len(err.splitlines()) == 1
    assert "steep.toml: [views] elevation band (40.0, 90.0) must satisfy 0 < min <= max < 90" in err
    assert not (tmp_path / "o").exists()


def test_bad_scene_is_a_one_line_error(tmp_path, capsys):
    scene = tmp_path / "broken.xml"
    scene.write_text("<scene version='3.0.0'><shape type='ply' id='cup'>"
                     "<string name='filename' value='missing.ply'/></shape></scene>")
    rc, err = _cli(capsys, "bench", "--protocol", "ci", "--scene", str(scene), "--out",
                   str(tmp_path / "o"))
    assert rc == 2 and "missing.ply" in err and len(err.splitlines()) == 1
    rc, err = _cli(capsys, "bench", "--protocol", "ci", "--scene", str(tmp_path / "nope.xml"),
                   "--out", str(tmp_path / "o"))
    assert rc == 2 and "nope.xml" in err


def test_strategies_command_lists_the_paper_four(capsys):
    assert main(["strategies"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    names = [line.split()[0] for line in lines]
    assert names[:4] == ["default", "auto", "nf", "nf_grad"]
    assert all(len(line.split(None, 1)) == 2 for line in lines)


def test_the_bench_command_ends_by_saying_ci_is_a_smoke_run(monkeypatch, capsys, tmp_path):
    from glowsim.bench import runner

    def fake_run(config):
        results = {"views": [0, 1, 2], "strategies": {"nf_grad": {"correct_total": 0}}}
        return runner.BenchRun(config.out, results, 3, 0, 1.0)

    monkeypatch.setattr(runner, "run_benchmark", fake_run)
    for protocol, smoke in (("ci", True), ("paper", False)):
        runner.bench_command("nf_grad", protocol, None, tmp_path / protocol, progress=False)
        last = capsys.readouterr().out.strip().splitlines()[-1]
        assert ("`ci` is a smoke run" in last and "say nothing about the methods" in last) == smoke


def test_the_default_components_name_the_camera_preset_by_its_constants(tmp_path):
    # results.json says which camera made its frames: the preset's name and the digest of its
    # constants (a refit of the preset keeps the name and changes every frame)
    from glowsim.bench.config import default_components
    from glowsim.sensor.presets import preset_digest

    cfg = make_config(protocol(tmp_path), ["default"], out=tmp_path / "o", progress=False)
    ident = default_components(cfg).identity
    assert ident["sensor"] == cfg.protocol.sensor.preset
    assert ident["sensor_config"] == preset_digest(cfg.protocol.sensor.preset)
    assert preset_digest("d435") != preset_digest("ideal")
