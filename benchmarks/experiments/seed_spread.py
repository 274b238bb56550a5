"""Table III read against its spread: the same protocol run under several root seeds.

    glowsim bench --protocol paper --jobs 2 --root-seed 1     # -> out/bench/paper-seed1, etc.
    python benchmarks/experiments/seed_spread.py out/bench/paper out/bench/paper-seed1 \
        out/bench/paper-seed2 [--json FILE]

A root seed draws the whole experiment again (the views, the sensor's noise, the optimiser's
samples) from the same protocol, scene, camera and weights; the folders must differ in nothing
else, which is checked (protocol minus its seeds, scene hash, sensor preset and weights). Prints a
Markdown table: each strategy's correct detections per seed, their mean and range, and the
difference of each strategy from the first one named by `--against` (default nf_grad), per seed,
since the strategies of one seed share its views and a difference is read against its own spread.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def _fail(message: str, hint: str) -> None:
    print(f"seed_spread.py: error: {message}; {hint}", file=sys.stderr)
    raise SystemExit(2)


def read_run(folder: Path) -> dict:
    """A bench folder's results.json (one-line error when missing or unreadable)."""
    path = folder / "results.json"
    if not path.is_file():
        _fail(f"{path} does not exist", "give folders written by `glowsim bench`")
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        _fail(f"{path} is not readable JSON ({exc.__class__.__name__})",
              "rerun `glowsim bench` into that folder")
    raise AssertionError  # unreachable


def identity(results: dict) -> dict:
    """What must be equal across the seeds: the protocol without its seeds, scene, components."""
    proto = json.loads(json.dumps(results["protocol"]))
    proto.pop("root_seed", None)
    proto.get("views", {}).pop("seed", None)
    return {"protocol": proto, "scene_hash": results.get("scene_hash"),
            "components": results.get("components")}


def spread(runs: list[dict], strategies: list[str] | None = None,
           against: str = "nf_grad") -> dict:
    """Per strategy: the totals per seed, their mean, min and max; and the per-seed difference
    ``total(strategy) - total(against)`` with its mean, min and max (when `against` ran)."""
    if len(runs) < 2:
        _fail(f"{len(runs)} run given", "give two or more bench folders of different root seeds")
    first = identity(runs[0])
    seeds = [r["protocol"]["root_seed"] for r in runs]
    for r in runs[1:]:
        other = identity(r)
        for key in first:
            if other[key] != first[key]:
                _fail(f"the runs differ in {key}, not only in their root seed",
                      "compare runs of one protocol, scene, camera and weights")
    if len(set(seeds)) != len(seeds):
        _fail(f"root seeds repeat ({seeds})", "give one folder per root seed")
    names = strategies or [s for s in runs[0]["strategies"]
                           if all(s in r["strategies"] for r in runs)]
    for s in names:
        for r, seed in zip(runs, seeds):
            if s not in r["strategies"]:
                _fail(f"strategy {s} is missing from the run of root seed {seed}",
                      f"run it there too: glowsim bench --root-seed {seed} --strategy {s}")
    out: dict = {"root_seeds": seeds, "objects": [r["strategies"][names[0]]["objects_total"]
                                                  for r in runs], "strategies": {}}
    for s in names:
        totals = [int(r["strategies"][s]["correct_total"]) for r in runs]
        row = {"totals": totals, "mean": sum(totals) / len(totals), "min": min(totals),
               "max": max(totals)}
        if against in names and s != against:
            diff = [t - int(r["strategies"][against]["correct_total"])
                    for t, r in zip(totals, runs)]
            row["minus_" + against] = {"per_seed": diff, "mean": sum(diff) / len(diff),
                                       "min": min(diff), "max": max(diff)}
        out["strategies"][s] = row
    out["against"] = against
    return out


def markdown(table: dict) -> str:
    seeds, against = table["root_seeds"], table["against"]
    head = ["strategy", *[f"seed {s}" for s in seeds], "mean", "range", f"minus {against}"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for s, row in table["strategies"].items():
        d = row.get("minus_" + against)
        dtext = (f"{d['mean']:+.1f} ({d['min']:+d} to {d['max']:+d})" if d else "")
        lines.append("| " + " | ".join([s, *map(str, row["totals"]), f"{row['mean']:.1f}",
                                        f"{row['min']}–{row['max']}", dtext]) + " |")
    objects = sorted(set(table["objects"]))
    lines.append(f"\nobjects per seed: {', '.join(map(str, table['objects']))}"
                 if len(objects) > 1 else f"\nobjects per seed: {objects[0]}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folders", nargs="+", type=Path, help="bench folders, one per root seed")
    ap.add_argument("--strategies", default=None,
                    help="comma-separated (default: those every run has)")
    ap.add_argument("--against", default="nf_grad",
                    help="the strategy each is compared with per seed (default nf_grad)")
    ap.add_argument("--json", type=Path, default=None, help="also write the table as JSON")
    args = ap.parse_args(argv)
    runs = [read_run(f) for f in args.folders]
    names = args.strategies.split(",") if args.strategies else None
    table = spread(runs, names, args.against)
    print(markdown(table))
    if args.json:
        from glowsim.io import write_json_atomic
        write_json_atomic(args.json, table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
