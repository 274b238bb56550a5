"""Shipped protocols load; mistakes are one-line UserErrors naming the file, key and fix."""
from __future__ import annotations

import tomllib

import pytest
import tomli_w

from glowsim.bench.protocol import (OPTIMIZER_SCHEMAS, OptimizerSpec, Protocol, load_protocol,
                                    protocol_names)
from glowsim.errors import UserError
from glowsim.paths import PROTOCOLS_DIR
from glowsim.rng import derive_seed, generator
from glowsim.strategies.registry import OPTIMIZER_MODULES, OPTIMIZERS, make_optimizer


def test_shipped_protocols():
    assert {"paper", "paper7", "paper40", "ci"} <= set(protocol_names())
    assert "paper9" not in protocol_names()     # paper is the code's 9 options now
    paper, paper7, paper40, ci = (load_protocol(n) for n in ("paper", "paper7", "paper40", "ci"))
    assert paper.views.count == 83 and paper.render.resolution == (640, 480)
    o = paper.optimizer
    assert (o.name, o.population, o.iterations, o.mutation_prob, o.budget) == \
        ("ga", 50, 150, 0.2, 200)
    assert paper.scoring.iou == 0.5
    assert ci.views.count <= 5 and ci.optimizer.budget <= 30
    assert ci.render.resolution == (320, 240)
    assert paper.views.seed == derive_seed(paper.root_seed, "views")
    assert paper.seed("view", 3) == derive_seed(paper.root_seed, "view", 3)
    assert paper.scene_paths()[0].name == "tabletop_backlit.xml"


def test_paper_searches_the_codes_nine_options():
    """`paper` optimises what the experiment's code (realsense_skills.py, CustomParamRange)
    optimised: 9 options over its lo/hi, auto modes off, 150 GA iterations."""
    from glowsim.sensor.params import CameraParams

    paper = load_protocol("paper")
    space = paper.search_space.build()
    assert space.names == ("backlight_compensation", "brightness", "contrast", "exposure", "gain",
                           "gamma", "saturation", "sharpness", "white_balance")
    assert space.lo.tolist() == [0, -64, 0, 1, 0, 100, 0, 0, 2800]
    assert space.hi.tolist() == [1, 64, 100, 666, 128, 500, 100, 100, 6500]
    assert paper.optimizer.iterations == 150
    base = CameraParams.default()
    assert not (base.auto_exposure or base.auto_white_balance)


def test_paper7_and_paper40_are_paper_with_one_change_each():
    """paper7: the 7 options of the paper's text, everything else paper's (the same views and
    seeds); paper40: paper's first 40 views, its search space and budget."""
    paper, paper7, paper40 = (load_protocol(n) for n in ("paper", "paper7", "paper40"))
    assert paper7.search_space.build().names == ("backlight_compensation", "brightness", "contrast",
                                                 "exposure", "gain", "saturation", "sharpness")
    d, d7, d40 = paper.to_dict(), paper7.to_dict(), paper40.to_dict()
    assert {k for k in d if d[k] != d7[k]} == {"name", "description", "search_space"}
    assert {k for k in d if d[k] != d40[k]} == {"name", "description", "views"}
    assert {k for k in d["views"] if d["views"][k] != d40["views"][k]} == {"count"}
    assert (paper7.views, paper7.root_seed) == (paper.views, paper.root_seed)
    assert d40["views"]["count"] == 40


def test_load_by_path_and_round_trip(tmp_path):
    paper = load_protocol("paper")
    path = tmp_path / "mine.toml"
    path.write_text(tomli_w.dumps(paper.to_dict()))
    again = load_protocol(path)
    assert again == paper and again.fingerprint() == paper.fingerprint()
    assert Protocol.from_dict(paper.to_dict()) == paper
    assert again.source == path
    assert load_protocol(str(PROTOCOLS_DIR / "ci.toml")) == load_protocol("ci")


def _write(tmp_path, edit):
    data = tomllib.loads((PROTOCOLS_DIR / "ci.toml").read_text())
    edit(data)
    path = tmp_path / "bad.toml"
    path.write_text(tomli_w.dumps(data))
    return path


def _error(path):
    with pytest.raises(UserError) as err:
        load_protocol(path)
    text = err.value.one_line()
    assert "\n" not in text
    return text


def _set(table, key, value):
    def edit(d):
        (d[table] if table else d)[key] = value
    return edit


def _delete(table, key):
    def edit(d):
        del (d[table] if table else d)[key]
    return edit


@pytest.mark.parametrize("edit, expected", [
    (_set("optimizer", "population", "fifty"),
     r"bad.toml: \[optimizer\] population: expected an integer, got a string .*population = 50"),
    (_set("optimizer", "population", 1), r"\[optimizer\] population: must be >= 2"),
    (_set("optimizer", "mutation_prob", True), r"mutation_prob: expected a number, got a boolean"),
    (_set("optimizer", "mutation_prob", 2.0), r"mutation_prob: must be in \[0.0, 1.0\]"),
    (_set("optimizer", "popsize", 8), r"\[optimizer\] popsize: unknown key for optimizer 'ga'"),
    (_delete("optimizer", "population"),
     r"\[optimizer\] population: missing for optimizer 'ga' \(write e.g. population = 50\)$"),
    (_delete("optimizer", "name"), r"\[optimizer\] name: missing \(write e.g. name = \"ga\"\)"),
    (_set("optimizer", "name", "gaa"), r"unknown optimizer 'gaa'; known: .*did you mean 'ga'"),
    (_set("views", "cuont", 3), r"\[views\] cuont: unknown key \(did you mean 'count'\?\)"),
    (_delete("views", "count"), r"\[views\] count: missing \(write e.g. count = 83\)"),
    (_set("views", "radius_m", [0.75, 0.5]), r"radius_m: the band .* is reversed"),
    (_set("views", "elevation_deg", [45.0]), r"elevation_deg: expected 2 values, got 1"),
    (_set("render", "resolution", [640, "480"]), r"\[render\] resolution\[1\]: expected an integer"),
    (_set(None, "root_seed", -1), r"root_seed: must be >= 0"),
    (_set(None, "strategies", ["nf"]), r"strategies: unknown key"),
    (_delete(None, "root_seed"), r"root_seed: missing"),
    (_set(None, "views", 3), r"views: expected a table \[views\]"),
    (_delete(None, "scoring"), r"\[scoring\]: missing table"),
    (_set("search_space", "name", "paper8"),
     r"\[search_space\] name: unknown search space 'paper8'; known: paper7, paper9"),
    (_set("search_space", "lo", [0.0]), r"give either name or names/lo/hi"),
    (_set("scoring", "iou", 0.0), r"\[scoring\] iou: must be in \(0.0, 1.0\]"),
    (_set("sensor", "preset", ""), r"\[sensor\] preset: expected a non-empty string"),
    (_set("runner", "lockstep", 0), r"\[runner\] lockstep: must be >= 1, got 0 .*lockstep = 16"),
    (_set("runner", "lockstep", 2.5), r"\[runner\] lockstep: expected an integer"),
    (_set("runner", "jobs", 2), r"\[runner\] jobs: unknown key"),
    (_set(None, "runner", 16), r"runner: expected a table \[runner\]"),
    (_set("views", "target_jitter_m", -0.1), r"\[views\] target_jitter_m: must be in \[0.0, 1.0\]"),
    (_set("views", "target_jitter_m", "far"), r"target_jitter_m: expected a number"),
    (_set("render", "denoise", "yes"), r"\[render\] denoise: expected true or false, got a string"),
])
def test_bad_values_are_one_line_errors(tmp_path, edit, expected):
    text = _error(_write(tmp_path, edit))
    import re

    assert re.search(expected, text), text


def test_target_jitter_defaults_and_moves_the_views(tmp_path):
    from glowsim.bench.renders import protocol_poses

    p = load_protocol(_write(tmp_path, lambda d: d["views"].pop("target_jitter_m", None)))
    assert p.views.target_jitter_m == 0.03
    wide = load_protocol(_write(tmp_path, _set("views", "target_jitter_m", 0.2)))
    assert Protocol.from_dict(wide.to_dict()).views.target_jitter_m == 0.2
    near = [max(abs(c) for c in v.target[:2]) for v in protocol_poses(p)]
    far = [max(abs(c) for c in v.target[:2]) for v in protocol_poses(wide)]
    assert max(near) <= 0.03 < max(far) <= 0.2


def test_runner_lockstep_is_shipped_and_defaults_to_one(tmp_path):
    assert {load_protocol(n).runner.lockstep for n in protocol_names()} == {16}
    p = load_protocol(_write(tmp_path, _delete(None, "runner")))
    assert p.runner.lockstep == 1 and p.to_dict()["runner"] == {"lockstep": 1}
    assert Protocol.from_dict(load_protocol("paper").to_dict()).runner.lockstep == 16


def test_custom_search_space(tmp_path):
    def custom(d):
        d["search_space"] = {"names": ["exposure", "gain"], "lo": [1.0, 0], "hi": [666, 128]}
    p = load_protocol(_write(tmp_path, custom))
    assert p.search_space.names == ("exposure", "gain") and p.search_space.hi == (666.0, 128.0)
    assert p.to_dict()["search_space"] == {"names": ["exposure", "gain"], "lo": [1.0, 0.0],
                                           "hi": [666.0, 128.0]}

    def reversed_(d):
        d["search_space"] = {"names": ["gain"], "lo": [5], "hi": [5]}
    assert "hi (5.0) must be greater than lo (5.0)" in _error(_write(tmp_path, reversed_))

    def short(d):
        d["search_space"] = {"names": ["gain", "gamma"], "lo": [0, 0], "hi": [1]}
    assert "[search_space] hi: expected 2 values, got 1" in _error(_write(tmp_path, short))

    def half(d):
        d["search_space"] = {"names": ["gain"], "lo": [0]}
    assert "[search_space] hi: missing" in _error(_write(tmp_path, half))


def test_custom_search_space_checked_against_camera_table(tmp_path):
    def typo(d):
        d["search_space"] = {"names": ["exposure", "gian"], "lo": [1, 0], "hi": [666, 128]}
    text = _error(_write(tmp_path, typo))
    assert text.startswith(str(tmp_path / "bad.toml") + ": [search_space]: ") and "gain" in text

    def too_wide(d):
        d["search_space"] = {"names": ["gain"], "lo": [0], "hi": [500]}
    assert "[search_space]" in _error(_write(tmp_path, too_wide))
    assert load_protocol("paper").search_space.build().dim == 9
    assert load_protocol("paper7").search_space.build().dim == 7


def test_malformed_toml_and_unknown_names(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("root_seed = 1\n[views\ncount = 3\n")
    text = _error(path)
    assert "broken.toml: malformed TOML" in text and "line 2" in text
    assert "unknown protocol 'papr'" in _error("papr") and "did you mean 'paper'" in _error("papr")
    assert "does not exist" in _error(tmp_path / "missing.toml")


# ------------------------------------------------------------------------- optimiser settings
def _optimizer(**table):
    def edit(d):
        d["optimizer"] = table
    return edit


@pytest.mark.parametrize("table, expected", [
    ({"name": "cma", "population": 8, "iterations": 12, "mutation_prob": 0.2},
     r"bad.toml: \[optimizer\] population: unknown key for optimizer 'cma' "),
    ({"name": "cma"}, r"\[optimizer\] budget: missing for optimizer 'cma' "
                      r"\(write e.g. budget = 250\)$"),
    ({"name": "cma", "budget": 20, "sigma0": 0.0},
     r"\[optimizer\] sigma0: must be in \(0.0, 1.0\], got 0.0 \(write e.g. sigma0 = 0.3\)$"),
    ({"name": "cma", "budget": 20, "popsize": 1.5},
     r"\[optimizer\] popsize: expected an integer, got a number"),
    ({"name": "cma", "budget": 0}, r"\[optimizer\] budget: must be >= 1"),
])
def test_each_optimizer_takes_its_own_settings(tmp_path, table, expected):
    import re

    text = _error(_write(tmp_path, _optimizer(**table)))
    assert re.search(expected, text), text


def test_cma_protocol_loads_and_round_trips(tmp_path):
    p = load_protocol(_write(tmp_path, _optimizer(name="cma", budget=20, sigma0=0.25)))
    o = p.optimizer
    assert (o.name, o.budget, o.settings()) == ("cma", 20, {"budget": 20, "sigma0": 0.25})
    assert p.to_dict()["optimizer"] == {"name": "cma", "budget": 20, "sigma0": 0.25}
    assert Protocol.from_dict(p.to_dict()) == p
    with pytest.raises(AttributeError, match="optimizer 'cma' has no setting 'population'"):
        o.population  # noqa: B018


def test_ga_settings_keep_their_order_and_read_as_attributes():
    o = OptimizerSpec.of("ga", mutation_prob=0.1, iterations=3, population=4)
    assert list(o.settings()) == ["population", "iterations", "mutation_prob"]
    assert (o.population, o.iterations, o.mutation_prob, o.budget) == (4, 3, 0.1, 7)
    with pytest.raises(UserError, match=r"^optimizer settings: \[optimizer\] population: must be"):
        OptimizerSpec.of("ga", population=1, iterations=3, mutation_prob=0.1)


def test_every_builtin_optimizer_has_a_schema_its_factory_accepts():
    builtin = [e.name for e in OPTIMIZERS.entries() if e.obj.__module__ in OPTIMIZER_MODULES]
    assert set(builtin) == set(OPTIMIZER_SCHEMAS) and len(builtin) >= 2
    for name in builtin:
        settings = {k: s.example for k, s in OPTIMIZER_SCHEMAS[name].settings.items()}
        spec = OptimizerSpec.of(name, **settings)     # the examples themselves are valid
        opt = make_optimizer(name, 3, generator(0), **spec.settings())
        assert opt.budget == spec.budget


def test_a_registered_optimizer_without_a_schema_is_named(tmp_path):
    OPTIMIZERS.add("no_schema_opt", lambda dimension, rng, x0=None: None)
    try:
        text = _error(_write(tmp_path, _optimizer(name="no_schema_opt")))
    finally:
        OPTIMIZERS.remove("no_schema_opt")
    assert "[optimizer] name: optimizer 'no_schema_opt' has no protocol settings schema" in text


def test_the_docstring_example_is_a_valid_protocol():
    """The schema example in glowsim.bench.protocol's docstring loads and passes the view
    sampler's band check (it once used an elevation of 90 degrees, which views.py refuses)."""
    import glowsim.bench.protocol as module
    from glowsim.bench.renders import check_protocol_views

    doc = module.__doc__
    block = doc[doc.index("    name = "):doc.index("\n\nA mistake")]
    data = tomllib.loads("\n".join(line[4:] for line in block.splitlines()))
    protocol = Protocol.from_dict(data, source="docstring")
    check_protocol_views(protocol)
    assert protocol.optimizer.budget == 250


def test_root_seed_override_is_another_draw_of_the_same_experiment(tmp_path):
    from glowsim.bench.renders import protocol_poses

    base = load_protocol("paper40")
    other = load_protocol("paper40", root_seed=7)
    assert other.root_seed == 7 and base.root_seed == 2024
    assert other.views.seed == derive_seed(7, "views") != base.views.seed
    assert other.fingerprint() != base.fingerprint()
    # the same experiment: only the seeds differ
    a, b = base.to_dict(), other.to_dict()
    for d in (a, b):
        d.pop("root_seed"), d["views"].pop("seed")
    assert a == b
    assert [v.target for v in protocol_poses(base)] != [v.target for v in protocol_poses(other)]
    assert load_protocol("paper40", root_seed=2024) == base
    # a [views] seed written in the file stays as written
    pinned = load_protocol(_write(tmp_path, _set("views", "seed", 11)), root_seed=7)
    assert pinned.root_seed == 7 and pinned.views.seed == 11


@pytest.mark.parametrize("bad", [-1, 1.5, True])
def test_root_seed_override_must_be_a_non_negative_integer(bad):
    with pytest.raises(UserError, match=r"--root-seed must be an integer >= 0"):
        load_protocol("ci", root_seed=bad)


@pytest.mark.parametrize("args, expected", [
    (["--protocol", "ci", "--root-seed", "-1"], "--root-seed must be an integer >= 0, got -1"),
    (["--suite", "severe", "--protocol", "ci", "--root-seed", "1"],
     "--root-seed and --suite: a suite's scenes carry their own seeds"),
])
def test_bench_root_seed_mistakes_are_one_line(tmp_path, capsys, args, expected):
    from glowsim.cli import main

    out = tmp_path / "out"
    rc = main(["bench", "--no-progress", "--out", str(out), *args])
    err = capsys.readouterr().err
    assert rc == 2 and "Traceback" not in err and err.count("\n") == 1, err
    assert expected in err and not out.exists()


def test_a_given_root_seed_names_the_default_results_folder(tmp_path):
    from pathlib import Path

    from glowsim.bench.config import make_config

    plain = make_config(load_protocol("ci"), ["default"])
    seeded = make_config(load_protocol("ci", root_seed=7), ["default"], seeded=True)
    scene = make_config(load_protocol("ci", root_seed=7), ["default"], seeded=True,
                        scene="scenes/ablations/plain_objects.xml")
    assert Path(plain.out) == Path("out/bench/ci")
    assert Path(seeded.out) == Path("out/bench/ci-seed7")
    assert Path(scene.out) == Path("out/bench/ci-plain_objects-seed7")
