"""Shipped protocols load; mistakes are one-line UserErrors naming the file, key and fix."""
from __future__ import annotations

import tomllib

import pytest
import tomli_w

from glowsim.bench.protocol import Protocol, load_protocol, protocol_names
from glowsim.errors import UserError
from glowsim.paths import PROTOCOLS_DIR
from glowsim.rng import derive_seed


def test_shipped_protocols():
    assert {"paper", "paper9", "ci"} <= set(protocol_names())
    paper, paper9, ci = (load_protocol(n) for n in ("paper", "paper9", "ci"))
    assert paper.views.count == 83 and paper.render.resolution == (640, 480)
    assert paper.search_space.name == "paper7" and paper9.search_space.name == "paper9"
    o = paper.optimizer
    assert (o.name, o.population, o.iterations, o.mutation_prob, o.budget) == \
        ("ga", 50, 200, 0.2, 250)
    assert paper.scoring.iou == 0.5
    assert ci.views.count <= 5 and ci.optimizer.budget <= 30
    assert ci.render.resolution == (320, 240)
    # paper and paper9 differ only in the search space (and their name and description).
    d, d9 = paper.to_dict(), paper9.to_dict()
    diff = {k for k in d if d[k] != d9[k]}
    assert diff == {"name", "description", "search_space"}
    assert paper.views.seed == derive_seed(paper.root_seed, "views")
    assert paper.seed("view", 3) == derive_seed(paper.root_seed, "view", 3)
    assert paper.scene_paths()[0].name == "tabletop_backlit.xml"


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
    (_set("optimizer", "popsize", 8), r"\[optimizer\] popsize: unknown key"),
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
])
def test_bad_values_are_one_line_errors(tmp_path, edit, expected):
    text = _error(_write(tmp_path, edit))
    import re

    assert re.search(expected, text), text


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
    pytest.importorskip("glowsim.sensor.params")

    def typo(d):
        d["search_space"] = {"names": ["exposure", "gian"], "lo": [1, 0], "hi": [666, 128]}
    text = _error(_write(tmp_path, typo))
    assert text.startswith(str(tmp_path / "bad.toml") + ": [search_space]: ") and "gain" in text

    def too_wide(d):
        d["search_space"] = {"names": ["gain"], "lo": [0], "hi": [500]}
    assert "[search_space]" in _error(_write(tmp_path, too_wide))
    assert load_protocol("paper").search_space.build().dim == 7
    assert load_protocol("paper9").search_space.build().dim == 9


def test_malformed_toml_and_unknown_names(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("root_seed = 1\n[views\ncount = 3\n")
    text = _error(path)
    assert "broken.toml: malformed TOML" in text and "line 2" in text
    assert "unknown protocol 'papr'" in _error("papr") and "did you mean 'paper'" in _error("papr")
    assert "does not exist" in _error(tmp_path / "missing.toml")
