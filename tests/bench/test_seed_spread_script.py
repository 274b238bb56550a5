"""benchmarks/experiments/seed_spread.py: Table III over root seeds, checked to differ only there."""
from __future__ import annotations

import json

import pytest


def _results(seed: int, totals: dict[str, int], **change) -> dict:
    r = {"protocol": {"name": "paper", "root_seed": seed, "views": {"count": 83, "seed": seed * 7},
                      "render": {"spp": 32}},
         "scene_hash": "abc", "components": {"sensor": "d435", "detector_sha256": "d"},
         "strategies": {s: {"correct_total": t, "objects_total": 589} for s, t in totals.items()}}
    for key, value in change.items():
        r[key] = value
    return r


def _folder(tmp_path, name, results):
    d = tmp_path / name
    d.mkdir()
    (d / "results.json").write_text(json.dumps(results))
    return d


def test_mean_range_and_per_seed_differences(tmp_path, capsys, repo_script):
    mod = repo_script("benchmarks/experiments/seed_spread.py")
    folders = [_folder(tmp_path, f"s{s}", _results(s, {"default": d, "nf_grad": g}))
               for s, d, g in [(2024, 214, 128), (1, 200, 150), (2, 230, 125)]]
    out = tmp_path / "spread.json"
    assert mod.main([*map(str, folders), "--json", str(out)]) == 0
    table = json.loads(out.read_text())
    row = table["strategies"]["default"]
    assert row["totals"] == [214, 200, 230] and row["min"] == 200 and row["max"] == 230
    assert row["mean"] == pytest.approx(644 / 3)
    diff = row["minus_nf_grad"]
    assert diff["per_seed"] == [86, 50, 105] and diff["min"] == 50 and diff["max"] == 105
    assert "minus_nf_grad" not in table["strategies"]["nf_grad"]
    text = capsys.readouterr().out
    assert "| default | 214 | 200 | 230 | 214.7 | 200–230 | +80.3 (+50 to +105) |" in text


@pytest.mark.parametrize("change, expected", [
    ({"scene_hash": "other"}, "the runs differ in scene_hash, not only in their root seed"),
    ({"components": {"sensor": "d435", "detector_sha256": "e"}}, "the runs differ in components"),
    ({"protocol": {"name": "paper", "root_seed": 1, "views": {"count": 40, "seed": 7},
                   "render": {"spp": 32}}}, "the runs differ in protocol"),
])
def test_runs_that_differ_in_more_than_the_seed_are_refused(tmp_path, capsys, repo_script,
                                                            change, expected):
    mod = repo_script("benchmarks/experiments/seed_spread.py")
    a = _folder(tmp_path, "a", _results(2024, {"default": 1}))
    b = _folder(tmp_path, "b", _results(1, {"default": 2}, **change))
    with pytest.raises(SystemExit) as exc:
        mod.main([str(a), str(b)])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and err.count("\n") == 1 and expected in err, err


def test_a_repeated_seed_a_missing_strategy_and_a_missing_folder(tmp_path, capsys, repo_script):
    mod = repo_script("benchmarks/experiments/seed_spread.py")
    a = _folder(tmp_path, "a", _results(2024, {"default": 1, "nf": 3}))
    b = _folder(tmp_path, "b", _results(2024, {"default": 2, "nf": 3}))
    c = _folder(tmp_path, "c", _results(5, {"default": 2}))
    for args, expected in [([a, b], "root seeds repeat"),
                           ([a, c, "--strategies", "default,nf"],
                            "strategy nf is missing from the run of root seed 5"),
                           ([a, tmp_path / "nowhere"], "does not exist")]:
        with pytest.raises(SystemExit):
            mod.main(list(map(str, args)))
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and expected in err, err
