"""`glowsim bench --suite`: the severe-lighting suite's scenes and protocols, its results, and the
Ray executor — the same results.json as the local executor, also when a Ray worker is killed
mid-unit and when the driver is killed and the command run again (docs/scaling.md)."""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from glowsim.bench.results import without_timings
from glowsim.bench.suite import (load_suite, rank, scene_names, scene_protocol, suite_names)
from glowsim.cli import main
from glowsim.paths import REPO_ROOT
from glowsim.scene.cache import ENTRY_FILES
from glowsim.scene.classes import DEFAULT_CLASSES, parse_shape_id

SUITE_ARGS = ["bench", "--suite", "severe", "--protocol", "ci", "--no-progress"]


# ------------------------------------------------------------------------- scenes, protocols
def test_the_severe_suite_and_its_ci_protocol():
    assert "severe" in suite_names()
    full, ci = load_suite("severe"), load_suite("severe", "ci")
    assert full.name == "severe" and ci.name == "severe-ci"
    assert full.scenes == ci.scenes and len(full.scenes) >= 6
    assert full.scenes[0] == "scenes/tabletop_backlit.xml"      # referenced, not copied
    assert 16 <= full.views.count <= 24 and full.render.resolution == (640, 480)
    assert ci.views.count * len(ci.scenes) <= 12


def test_each_scene_has_its_own_seeds_and_views():
    proto = load_suite("severe", "ci")
    scenes = [scene_protocol(proto, i) for i in range(len(proto.scenes))]
    assert len({s.root_seed for s in scenes}) == len({s.views.seed for s in scenes}) == len(scenes)
    assert all(s.scenes == (p,) for s, p in zip(scenes, proto.scenes))
    assert scenes[1].name == f"severe-ci/{scene_names(proto)[1]}"
    assert scene_protocol(proto, 1) == scenes[1]                 # a function of the protocol


def _footprints(scene):
    from glowsim.scene.layout import convex_hull_2d

    out = {}
    for shape in scene.shapes():
        if shape.id() in ("table", "floor") or not shape.is_mesh():
            continue
        v = np.array(shape.vertex_positions_buffer(), dtype=np.float64).reshape(-1, 3)
        if v[:, 2].min() > 0.01:       # not resting on the table (a window, a ceiling panel)
            continue
        out[shape.id()] = convex_hull_2d(v[:, :2])
    return out


@pytest.mark.parametrize("scene", load_suite("severe").scenes[1:])
def test_suite_scenes_hold_the_eight_classes_and_do_not_interpenetrate(scene):
    from glowsim.scene.layout import convex_overlap
    from glowsim.scene.load import load_scene

    loaded = load_scene(REPO_ROOT / scene)       # the checks of `glowsim scene check`
    assert not loaded.warnings
    ids = [s.id() for s in loaded.scene.shapes()]
    classes = sorted({c for c in (parse_shape_id(i).category for i in ids) if c})
    assert classes == sorted(DEFAULT_CLASSES)
    assert {"marker_card", "wooden_block"} <= set(loaded.scenery)    # distractors
    assert len(loaded.emitters) >= 2                                 # ambient and a severe light
    feet = _footprints(loaded.scene)
    touching = [(a, b) for i, a in enumerate(feet) for b in list(feet)[i + 1:]
                if convex_overlap(feet[a], feet[b], margin=0.002)]
    assert not touching
    off = [k for k, hull in feet.items() if np.abs(hull[:, 0]).max() > 0.6
           or np.abs(hull[:, 1]).max() > 0.4]                        # the table is 1.2 x 0.8 m
    assert not off


def test_rank_is_competition_ranking_without_upper_bounds():
    assert rank([0.5, 0.7, 0.5, 0.9, 0.1], [True, True, True, False, True]) == [2, 1, 2, None, 4]


# --------------------------------------------------------------------------- one-line errors
@pytest.mark.parametrize("args, message", [
    (["--suite", "sever"], "unknown suite 'sever'; known: severe (did you mean 'severe'?)"),
    (["--suite", "severe", "--protocol", "cii"], "suite 'severe' has no protocol 'cii'"),
    (["--suite", "severe", "--scene", "scenes/tabletop_backlit.xml"], "--scene and --suite"),
    (["--suite", "severe", "--executor", "ray", "--address", "not an address"],
     "is not a Ray cluster address"),
    (["--suite", "severe", "--address", "127.0.0.1:6379"], "an address is for --executor ray"),
])
def test_suite_mistakes_are_one_line_errors(capsys, tmp_path, args, message):
    assert main(["bench", *args, "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err and "Traceback" not in err


def test_ray_missing_is_a_one_line_error(capsys, tmp_path, monkeypatch, shared_cache):
    import builtins

    real = builtins.__import__

    def no_ray(name, *a, **kw):
        if name == "ray" or name.startswith("ray."):
            raise ImportError("No module named 'ray'")
        return real(name, *a, **kw)

    monkeypatch.setattr(builtins, "__import__", no_ray)
    assert main([*SUITE_ARGS, "--executor", "ray", "--strategy", "default",
                 "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "pip install 'glowsim[ray]'" in err


# ------------------------------------------------------------------ the suite, local and Ray
@pytest.fixture(scope="module")
def suite_cache(tmp_path_factory) -> Path:
    """One render cache for this module's runs (the suite's views are rendered once)."""
    return tmp_path_factory.mktemp("suite-cache")


@pytest.fixture
def shared_cache(monkeypatch, suite_cache):
    monkeypatch.setenv("GLOWSIM_CACHE", str(suite_cache))
    return suite_cache


@pytest.fixture(scope="module")
def local_run(tmp_path_factory, suite_cache):
    """`glowsim bench --suite severe --protocol ci` with the local executor."""
    out = tmp_path_factory.mktemp("suite") / "local"
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("GLOWSIM_CACHE", str(suite_cache))
        assert main([*SUITE_ARGS, "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def ray_cluster():
    """A local Ray instance of 2 CPUs for this module (its address, for other processes)."""
    import ray

    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        yield ray.get_runtime_context().gcs_address
    finally:
        ray.shutdown()


def _same(a: Path, b: Path) -> None:
    """The suite results and every scene's results are equal but for their timings."""
    ra, rb = (json.loads((p / "results.json").read_text()) for p in (a, b))
    assert without_timings(ra) == without_timings(rb)
    for name in ra["scene_order"]:
        sa, sb = (json.loads((p / "scenes" / name / "results.json").read_text()) for p in (a, b))
        assert without_timings(sa) == without_timings(sb), name


def test_local_suite_writes_a_leaderboard_table_and_heat_map(local_run):
    res = json.loads((local_run / "results.json").read_text())
    assert res["format"] == "glowsim-suite-results/1" and len(res["scene_order"]) == 6
    board = res["leaderboard"]
    assert [e["strategy"] for e in board] and all(len(e["recall_per_scene"]) == 6 for e in board)
    assert all(e["rank"] >= 1 and e["camera_s"] > 0 for e in board)
    assert [e["rank"] for e in board] == sorted(e["rank"] for e in board)
    table = (local_run / "table.md").read_text()
    assert "## Leaderboard" in table and "## Recall per scene" in table
    assert (local_run / "figures" / "heatmap.png").stat().st_size > 0
    for name in res["scene_order"]:
        assert (local_run / "scenes" / name / "table.md").exists()


def test_ray_gives_the_bytes_of_the_local_executor(local_run, ray_cluster, shared_cache, tmp_path):
    out = tmp_path / "ray"
    assert main([*SUITE_ARGS, "--executor", "ray", "--out", str(out)]) == 0
    _same(local_run, out)
    timing = json.loads((out / "results.json").read_text())["timing"]
    assert timing["executor"] == "ray"


def _entries(cache: Path) -> dict[str, bytes]:
    """The render cache's entry files (not its bookkeeping), by path inside the cache."""
    return {str(p.relative_to(cache)): p.read_bytes() for p in (cache / "renders").rglob("*")
            if p.is_file() and p.name in ENTRY_FILES}


def test_ray_renders_the_views_on_the_cluster_with_the_bytes_of_a_local_render(
        local_run, ray_cluster, suite_cache, tmp_path, monkeypatch):
    """An empty render cache: the views are rendered by Ray tasks (the driver's own renderer is
    broken here, the workers' is not), and their files, the run's results included, are the bytes
    the local executor's renders gave."""
    import glowsim.scene.render as render

    def not_here(*a, **kw):
        raise AssertionError("the driver rendered a view itself")

    monkeypatch.setattr(render, "_render_items", not_here)
    fresh = tmp_path / "cache"
    monkeypatch.setenv("GLOWSIM_CACHE", str(fresh))
    out = tmp_path / "ray"
    assert main([*SUITE_ARGS, "--executor", "ray", "--out", str(out)]) == 0
    _same(local_run, out)
    got, local = _entries(fresh), _entries(suite_cache)
    assert len(got) == 3 * 12                       # 6 scenes x 2 views, three files each
    assert {k: local.get(k) for k in got} == got


def _unit_processes() -> list[int]:
    """Processes that are Ray actors running a unit now (Ray titles them ``ray::_Actor.run``)."""
    from glowsim.bench.ray_executor import actor_process_title

    found = []
    for pid in os.listdir("/proc"):
        if not pid.isdigit():
            continue
        try:
            cmd = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
        except OSError:
            continue
        if cmd.startswith(actor_process_title()):
            found.append(int(pid))
    return found


def test_a_ray_worker_killed_mid_unit_is_retried_with_the_same_result(
        local_run, ray_cluster, shared_cache, tmp_path):
    killed: list[int] = []
    stop = threading.Event()

    def killer() -> None:
        while not stop.is_set() and not killed:
            busy = _unit_processes()
            if busy:
                time.sleep(0.3)            # well inside the unit
                if busy[0] in _unit_processes():
                    os.kill(busy[0], signal.SIGKILL)
                    killed.append(busy[0])
            time.sleep(0.05)

    thread = threading.Thread(target=killer, daemon=True)
    thread.start()
    try:
        assert main([*SUITE_ARGS, "--executor", "ray", "--out", str(tmp_path / "ray")]) == 0
    finally:
        stop.set()
        thread.join()
    assert killed, "no Ray worker was seen running a unit"
    _same(local_run, tmp_path / "ray")


def test_a_killed_driver_resumes_with_the_same_result(local_run, ray_cluster, shared_cache,
                                                      tmp_path):
    out = tmp_path / "ray"
    cmd = [sys.executable, "-m", "glowsim", *SUITE_ARGS, "--executor", "ray",
           "--address", ray_cluster, "--out", str(out)]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(REPO_ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])}
    driver = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline and driver.poll() is None:
            if len(list(out.glob("scenes/*/items/*/*.json"))) >= 4:
                break
            time.sleep(0.1)
    finally:
        driver.send_signal(signal.SIGKILL)
        driver.wait()
    kept = len(list(out.glob("scenes/*/items/*/*.json")))
    assert 0 < kept < 48 and not (out / "results.json").exists()
    run = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    assert f"{kept} of 48 items reused" in run.stderr
    _same(local_run, out)
    shutil.rmtree(out)
