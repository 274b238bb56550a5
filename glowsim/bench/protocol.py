"""Benchmark protocols: what a run renders, how strategies search, how they are scored.

A protocol is a TOML file (``benchmarks/protocols/NAME.toml``) read into a frozen
:class:`Protocol`. Every seed of a run derives from its ``root_seed`` (see ``glowsim.rng``), so a
protocol fixes a run completely. ``Protocol.to_dict()`` is written into ``results.json``;
``Protocol.from_dict`` reads it back, and two runs are comparable when their dicts are equal.

Schema (every key is required unless marked optional)::

    name = "paper"                 # optional, defaults to the file name
    description = "..."            # optional
    root_seed = 2024               # int >= 0; every other seed derives from it
    scenes = ["scenes/tabletop_backlit.xml"]   # relative to the repository root

    [views]
    count = 83
    seed = 7                       # optional; default derive_seed(root_seed, "views")
    target_jitter_m = 0.03         # optional, default 0.03: half-width of the square (m) around
                                   # the table centre that each view's look-at target is drawn from
    radius_m = [0.35, 0.6]         # camera distance to the look-at target
    elevation_deg = [40.0, 85.0]   # above the table plane; below 90 (glowsim.scene.views)
    azimuth_deg = [0.0, 360.0]

    [render]
    resolution = [640, 480]        # capture width, height in pixels
    spp = 64
    max_depth = 8
    denoise = true                 # optional, default false: Open Image Denoise on each render

    [search_space]
    name = "paper7"                # a named space, or instead a custom one:
    # names = ["exposure", "gain"]; lo = [1.0, 0.0]; hi = [666.0, 128.0]

    [optimizer]
    name = "ga"                    # a registered optimiser (glowsim.strategies.registry)
    population = 50                # then the settings of that optimiser (OPTIMIZER_SCHEMAS):
    iterations = 200               # ga: budget = population + iterations evaluations
    mutation_prob = 0.2            # cma: budget, and optionally sigma0 and popsize

    [scoring]
    iou = 0.5
    confidence = 0.5

    [sensor]
    preset = "d435"

    [runner]                       # optional table
    lockstep = 16                  # optional, default 1: views whose items of one strategy run
                                   # together, their frames evaluated in shared batches

A mistake (malformed TOML, an unknown or missing key, a wrong type, an unknown search space or
optimiser, a setting the optimiser does not take) is a one-line ``UserError`` naming the file and
the key (and the optimiser) and saying how to fix it. This module holds the protocol's data model
and its schema; the checks of each key are the generic ones of ``glowsim.bench.toml_check``.
"""
from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

from glowsim.bench.toml_check import (Where, as_bool, as_float, as_int, as_list, as_str, band,
                                      check_keys, raw_table, read_toml, table, type_name)
from glowsim.errors import UserError, did_you_mean
from glowsim.paths import PROTOCOLS_DIR, REPO_ROOT
from glowsim.rng import derive_seed

#: Search spaces known by name when glowsim.sensor.params cannot be imported (it defines them:
#: ``SearchSpace.named``, ``SEARCH_SPACES``).
_FALLBACK_SEARCH_SPACES: tuple[str, ...] = ("paper7", "paper9")


def search_space_names() -> tuple[str, ...]:
    """Names a protocol's ``[search_space] name`` may take."""
    try:
        from glowsim.sensor.params import SEARCH_SPACES
    except ImportError:
        return _FALLBACK_SEARCH_SPACES
    return tuple(SEARCH_SPACES)

PROTOCOL_SCHEMA_VERSION = 1


# ------------------------------------------------------------------------------------ the types
@dataclass(frozen=True)
class ViewsSpec:
    count: int
    seed: int
    radius_m: tuple[float, float]
    elevation_deg: tuple[float, float]
    azimuth_deg: tuple[float, float]
    #: half-width (m) of the square around the table centre the look-at target is drawn from
    target_jitter_m: float = 0.03


@dataclass(frozen=True)
class RenderSpec:
    resolution: tuple[int, int]
    spp: int
    max_depth: int
    #: denoise each render (Open Image Denoise with albedo and normal; docs/rendering.md)
    denoise: bool = False

    @property
    def width(self) -> int:
        return self.resolution[0]

    @property
    def height(self) -> int:
        return self.resolution[1]


@dataclass(frozen=True)
class SearchSpaceSpec:
    """A named space (``name``), or a custom one (``names``, ``lo``, ``hi``; ``name`` None)."""

    name: str | None = None
    names: tuple[str, ...] | None = None
    lo: tuple[float, ...] | None = None
    hi: tuple[float, ...] | None = None

    def build(self):
        """The ``glowsim.sensor.params.SearchSpace`` this names."""
        from glowsim.sensor.params import SearchSpace

        if self.name is not None:
            return SearchSpace.named(self.name)
        return SearchSpace.custom(self.names, self.lo, self.hi)

    def to_dict(self) -> dict[str, Any]:
        if self.name is not None:
            return {"name": self.name}
        return {"names": list(self.names), "lo": list(self.lo), "hi": list(self.hi)}


@dataclass(frozen=True)
class Setting:
    """One key of an optimiser's ``[optimizer]`` table: an int ``>= lo``, or a number in
    ``[lo, hi]`` (``(lo, hi]`` when ``lo_open``); ``example`` is shown when it is wrong."""

    kind: type
    lo: float
    hi: float = float("inf")
    example: Any = None
    required: bool = True
    lo_open: bool = False


@dataclass(frozen=True)
class OptimizerSchema:
    """The ``[optimizer]`` settings of one registered optimiser (passed to its factory as keyword
    arguments, in this order) and the evaluations per view they give."""

    settings: Mapping[str, Setting]
    budget: Callable[[Mapping[str, Any]], int]
    #: The budget in words, for table.md ("8 + 12 evaluations").
    budget_text: Callable[[Mapping[str, Any]], str]


#: One schema per registered optimiser (glowsim.strategies.registry.OPTIMIZERS), by name; the
#: ranges are the factories' own (glowsim.strategies.ga, glowsim.strategies.cmaes).
OPTIMIZER_SCHEMAS: dict[str, OptimizerSchema] = {
    "ga": OptimizerSchema(
        {"population": Setting(int, 2, example=50), "iterations": Setting(int, 0, example=200),
         "mutation_prob": Setting(float, 0.0, 1.0, example=0.2)},
        budget=lambda s: s["population"] + s["iterations"],
        budget_text=lambda s: f"{s['population']} + {s['iterations']} evaluations"),
    "cma": OptimizerSchema(
        {"budget": Setting(int, 1, example=250),
         "sigma0": Setting(float, 0.0, 1.0, example=0.3, required=False, lo_open=True),
         "popsize": Setting(int, 2, example=10, required=False)},
        budget=lambda s: s["budget"],
        budget_text=lambda s: f"{s['budget']} evaluations"),
}


@dataclass(frozen=True)
class OptimizerSpec:
    """The protocol's optimiser: its registered name and its settings, validated against
    ``OPTIMIZER_SCHEMAS[name]`` and kept in the schema's order. A setting also reads as an
    attribute (``spec.population`` of a GA spec)."""

    name: str
    values: tuple[tuple[str, Any], ...] = ()

    @classmethod
    def of(cls, name: str, **settings: Any) -> "OptimizerSpec":
        """A spec checked as an ``[optimizer]`` table holding ``name`` and ``settings`` would be."""
        return _optimizer(_where("optimizer settings"), {"name": name, **settings})

    @property
    def schema(self) -> OptimizerSchema:
        return OPTIMIZER_SCHEMAS[self.name]

    @property
    def budget(self) -> int:
        """Evaluations per view."""
        return int(self.schema.budget(self.settings()))

    def settings(self) -> dict[str, Any]:
        """Keyword settings for ``make_optimizer``."""
        return dict(self.values)

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, **self.settings()}

    def __getattr__(self, key: str) -> Any:
        # Only reached when normal lookup fails; reads __dict__ so that unpickling (no fields
        # yet) gets an AttributeError rather than a recursion.
        for k, v in self.__dict__.get("values", ()):
            if k == key:
                return v
        raise AttributeError(f"optimizer {self.__dict__.get('name')!r} has no setting {key!r}")


def optimizer_budget_text(optimizer: Mapping[str, Any]) -> str:
    """The budget of a protocol's ``to_dict()["optimizer"]`` in words ("8 + 12 evaluations")."""
    return optimizer_schema(str(optimizer.get("name"))).budget_text(optimizer)


def optimizer_schema(name: str) -> OptimizerSchema:
    """The settings schema of the registered optimiser ``name``; a UserError when it has none."""
    if name not in OPTIMIZER_SCHEMAS:
        raise UserError(f"optimizer {name!r} has no protocol settings schema",
                        "add one to glowsim.bench.protocol.OPTIMIZER_SCHEMAS")
    return OPTIMIZER_SCHEMAS[name]


@dataclass(frozen=True)
class ScoringSpec:
    iou: float
    confidence: float


@dataclass(frozen=True)
class SensorSpec:
    preset: str


@dataclass(frozen=True)
class RunnerSpec:
    """How the runner groups items: ``lockstep`` consecutive views (in view order) of one strategy
    run together, their optimisers' candidates captured and evaluated in shared batches
    (``glowsim.bench.lockstep``). Part of the protocol, not of the machine: the batches fix the
    float order of the batched kernels, so the same grouping gives the same bits for any
    ``--jobs``. 1: every (view, strategy) alone."""

    lockstep: int = 1


@dataclass(frozen=True)
class Protocol:
    name: str
    description: str
    root_seed: int
    scenes: tuple[str, ...]
    views: ViewsSpec
    render: RenderSpec
    search_space: SearchSpaceSpec
    optimizer: OptimizerSpec
    scoring: ScoringSpec
    sensor: SensorSpec
    runner: RunnerSpec = RunnerSpec()
    #: The file it was read from (not part of its identity: left out of to_dict and ==).
    source: Path | None = field(default=None, compare=False)

    def seed(self, *path: str | int) -> int:
        """``derive_seed(root_seed, *path)``: the seed of anything in a run."""
        return derive_seed(self.root_seed, *path)

    def scene_paths(self) -> list[Path]:
        """The scenes as paths; relative ones are relative to the repository root."""
        return [p if p.is_absolute() else REPO_ROOT / p for p in map(Path, self.scenes)]

    def to_dict(self) -> dict[str, Any]:
        """The full protocol as plain JSON/TOML-ready data (lists, not tuples)."""
        v, r = self.views, self.render
        return {
            "schema": PROTOCOL_SCHEMA_VERSION,
            "name": self.name,
            "description": self.description,
            "root_seed": self.root_seed,
            "scenes": list(self.scenes),
            "views": {"count": v.count, "seed": v.seed, "radius_m": list(v.radius_m),
                      "elevation_deg": list(v.elevation_deg),
                      "azimuth_deg": list(v.azimuth_deg), "target_jitter_m": v.target_jitter_m},
            "render": {"resolution": list(r.resolution), "spp": r.spp,
                       "max_depth": r.max_depth, "denoise": r.denoise},
            "search_space": self.search_space.to_dict(),
            "optimizer": self.optimizer.to_dict(),
            "scoring": {"iou": self.scoring.iou, "confidence": self.scoring.confidence},
            "sensor": {"preset": self.sensor.preset},
            "runner": {"lockstep": self.runner.lockstep},
        }

    def fingerprint(self) -> str:
        """SHA-256 of the canonical JSON of ``to_dict()``."""
        text = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode("utf-8")).hexdigest()

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], source: str | Path = "<dict>") -> "Protocol":
        """Validate and build a protocol from parsed TOML or from ``to_dict()`` output."""
        return _parse(dict(data), _where(str(source)), Path(str(source)).stem)


# ----------------------------------------------------------------------------------- loading
def protocol_names() -> list[str]:
    """Names of the shipped protocols (benchmarks/protocols/*.toml)."""
    return sorted(p.stem for p in PROTOCOLS_DIR.glob("*.toml"))


def protocol_path(name_or_path: str | Path) -> Path:
    """The file for a protocol name (``paper``) or path (anything with a / or a .toml suffix)."""
    text = str(name_or_path)
    if isinstance(name_or_path, Path) or "/" in text or "\\" in text or text.endswith(".toml"):
        path = Path(text)
        if not path.is_file():
            raise UserError(f"protocol file {text} does not exist",
                            hint=f"give a path to a .toml file or one of: "
                                 f"{', '.join(protocol_names())}")
        return path
    path = PROTOCOLS_DIR / f"{text}.toml"
    if not path.is_file():
        names = protocol_names()
        hint = did_you_mean(text, names, otherwise="or give a path to a .toml file")
        raise UserError(f"unknown protocol {text!r}; known: {', '.join(names) or 'none'}",
                        hint=hint)
    return path


def load_protocol(name_or_path: str | Path, root_seed: int | None = None) -> Protocol:
    """Read and validate a protocol by name (benchmarks/protocols/NAME.toml) or by path.

    ``root_seed`` replaces the file's before anything derives from it: another draw of the same
    experiment (views, sensor noise, optimiser), for error bars over seeds. A ``[views] seed``
    written in the file stays as written."""
    path = protocol_path(name_or_path)
    shown = _shown(path)
    data = read_toml(path, shown, "the protocol", "see docs/strategies.md for the protocol format")
    if root_seed is not None:
        if isinstance(root_seed, bool) or not isinstance(root_seed, int) or root_seed < 0:
            raise UserError(f"--root-seed must be an integer >= 0, got {root_seed!r}",
                            f"pass e.g. --root-seed 1 (the protocol's own is "
                            f"{data.get('root_seed', 'unset')})")
        data = {**data, "root_seed": root_seed}
    protocol = _parse(data, _where(shown), path.stem)
    return _with_source(protocol, path)


def _with_source(protocol: Protocol, path: Path) -> Protocol:
    object.__setattr__(protocol, "source", path)
    return protocol


def _shown(path: Path) -> str:
    try:
        return str(path.resolve().relative_to(REPO_ROOT))
    except ValueError:
        return str(path)


# ---------------------------------------------------------------------------------- validation
_TOP = {"name", "description", "root_seed", "scenes", "views", "render", "search_space",
        "optimizer", "scoring", "sensor", "runner", "schema"}
_TABLES = {
    "views": ({"count", "radius_m", "elevation_deg", "azimuth_deg"}, {"seed", "target_jitter_m"}),
    "render": ({"resolution", "spp", "max_depth"}, {"denoise"}),
    "search_space": (set(), {"name", "names", "lo", "hi"}),
    "scoring": ({"iou", "confidence"}, set()),
    "sensor": ({"preset"}, set()),
    "runner": (set(), {"lockstep"}),
}
_EXAMPLES = {
    "root_seed": "root_seed = 2024", "scenes": 'scenes = ["scenes/tabletop_backlit.xml"]',
    "name": 'name = "mine"', "description": 'description = "..."',
    "views.count": "count = 83", "views.seed": "seed = 7",
    "views.radius_m": "radius_m = [0.35, 0.6]",
    "views.elevation_deg": "elevation_deg = [40.0, 85.0]",
    "views.azimuth_deg": "azimuth_deg = [0.0, 360.0]",
    "views.target_jitter_m": "target_jitter_m = 0.03",
    "render.resolution": "resolution = [640, 480]", "render.spp": "spp = 64",
    "render.max_depth": "max_depth = 8", "render.denoise": "denoise = true",
    "search_space.name": 'name = "paper7"',
    "optimizer.name": 'name = "ga"',
    "scoring.iou": "iou = 0.5", "scoring.confidence": "confidence = 0.5",
    "sensor.preset": 'preset = "d435"', "runner.lockstep": "lockstep = 16",
}


def _where(file: str) -> Where:
    """The errors of one protocol file: its examples, and where the format is described."""
    return Where(file, _EXAMPLES, "see docs/strategies.md for the format")


def _table(where: Where, data: Mapping[str, Any], name: str) -> dict[str, Any]:
    required, optional = _TABLES[name]
    return table(where, data, name, required, optional)


def _parse(data: dict[str, Any], where: Where, default_name: str) -> Protocol:
    check_keys(where, None, data, _TOP, {"root_seed", "scenes"})
    if "schema" in data and data["schema"] != PROTOCOL_SCHEMA_VERSION:
        raise where.fail("schema", f"version {data['schema']!r} is not supported (this glowsim "
                                   f"reads version {PROTOCOL_SCHEMA_VERSION})")
    name = as_str(where, None, "name", data.get("name", default_name))
    description = data.get("description", "")
    if not isinstance(description, str):
        raise where.fail("description", f"expected a string, got {type_name(description)}")
    root = as_int(where, None, "root_seed", data["root_seed"], 0)
    scenes = tuple(as_str(where, None, f"scenes[{i}]", s)
                   for i, s in enumerate(as_list(where, None, "scenes", data["scenes"], None)))

    t = _table(where, data, "views")
    views = ViewsSpec(
        count=as_int(where, "views", "count", t["count"], 1),
        seed=(as_int(where, "views", "seed", t["seed"], 0) if "seed" in t
              else derive_seed(root, "views")),
        radius_m=band(where, "views", "radius_m", t["radius_m"], 0.0, 1e3, lo_open=True),
        elevation_deg=band(where, "views", "elevation_deg", t["elevation_deg"], -90.0, 90.0),
        azimuth_deg=band(where, "views", "azimuth_deg", t["azimuth_deg"], -360.0, 360.0),
        target_jitter_m=(as_float(where, "views", "target_jitter_m", t["target_jitter_m"], 0.0,
                                  1.0) if "target_jitter_m" in t else 0.03),
    )

    t = _table(where, data, "render")
    res = as_list(where, "render", "resolution", t["resolution"], 2)
    render = RenderSpec(
        resolution=(as_int(where, "render", "resolution[0]", res[0], 1),
                    as_int(where, "render", "resolution[1]", res[1], 1)),
        spp=as_int(where, "render", "spp", t["spp"], 1),
        max_depth=as_int(where, "render", "max_depth", t["max_depth"], 1),
        denoise=as_bool(where, "render", "denoise", t["denoise"]) if "denoise" in t else False,
    )

    search_space = _search_space(where, _table(where, data, "search_space"))

    optimizer = _optimizer(where, raw_table(where, data, "optimizer"))

    t = _table(where, data, "scoring")
    scoring = ScoringSpec(iou=as_float(where, "scoring", "iou", t["iou"], 0.0, 1.0, lo_open=True),
                          confidence=as_float(where, "scoring", "confidence", t["confidence"],
                                              0.0, 1.0))
    t = _table(where, data, "sensor")
    sensor = SensorSpec(preset=as_str(where, "sensor", "preset", t["preset"]))
    t = _table(where, data, "runner") if "runner" in data else {}
    runner = RunnerSpec(lockstep=as_int(where, "runner", "lockstep", t.get("lockstep", 1), 1))
    return Protocol(name, description, root, scenes, views, render, search_space, optimizer,
                    scoring, sensor, runner)


def _search_space(where: Where, t: dict[str, Any]) -> SearchSpaceSpec:
    custom = [k for k in ("names", "lo", "hi") if k in t]
    if "name" in t:
        if custom:
            raise where.fail(f"[search_space] {custom[0]}", "give either name or names/lo/hi, "
                             "not both", 'remove it, or remove name = "..."')
        name = as_str(where, "search_space", "name", t["name"])
        known = search_space_names()
        if name not in known:
            fix = did_you_mean(name, known,
                               otherwise="or give a custom space with names, lo and hi")
            raise where.fail("[search_space] name", f"unknown search space {name!r}; known: "
                             f"{', '.join(known)}", fix)
        return SearchSpaceSpec(name=name)
    if len(custom) != 3:
        missing = [k for k in ("names", "lo", "hi") if k not in t]
        raise where.fail(f"[search_space] {missing[0]}", "missing",
                         'write name = "paper7", or all of names, lo and hi')
    names = tuple(as_str(where, "search_space", f"names[{i}]", v)
                  for i, v in enumerate(as_list(where, "search_space", "names", t["names"], None)))
    if len(set(names)) != len(names):
        raise where.fail("[search_space] names", "has duplicates", "name each option once")
    n = len(names)
    lo = tuple(as_float(where, "search_space", f"lo[{i}]", v, -1e12, 1e12)
               for i, v in enumerate(as_list(where, "search_space", "lo", t["lo"], n)))
    hi = tuple(as_float(where, "search_space", f"hi[{i}]", v, -1e12, 1e12)
               for i, v in enumerate(as_list(where, "search_space", "hi", t["hi"], n)))
    for i, (a, b) in enumerate(zip(lo, hi)):
        if not a < b:
            raise where.fail(f"[search_space] hi[{i}]", f"{names[i]}: hi ({b}) must be greater "
                             f"than lo ({a})", "write lo < hi for each option")
    spec = SearchSpaceSpec(names=names, lo=lo, hi=hi)
    _check_against_camera(where, spec)
    return spec


def _check_against_camera(where: Where, spec: SearchSpaceSpec) -> None:
    """Custom option names and ranges must be the camera's (glowsim.sensor.params' table)."""
    try:
        import glowsim.sensor.params  # noqa: F401
    except ImportError:
        return
    try:
        spec.build()
    except UserError as exc:
        raise where.fail("[search_space]", exc.message, exc.hint) from None


def _optimizer(where: Where, t: Mapping[str, Any]) -> OptimizerSpec:
    """The ``[optimizer]`` table: a registered name, then that optimiser's settings only."""
    if "name" not in t:
        raise where.fail("[optimizer] name", "missing", where.example("optimizer", "name"))
    name = _optimizer_name(where, t["name"])
    try:
        schema = optimizer_schema(name)
    except UserError as exc:
        raise where.fail("[optimizer] name", exc.message, exc.hint) from None
    owner = f" for optimizer {name!r}"
    examples = {k: f"write e.g. {k} = {s.example}" for k, s in schema.settings.items()}
    check_keys(where, "optimizer", t, {"name", *schema.settings},
               {k for k, s in schema.settings.items() if s.required}, owner, examples)
    values = []
    for key, s in schema.settings.items():
        if key in t:
            value = (as_int(where, "optimizer", key, t[key], int(s.lo), examples[key])
                     if s.kind is int else
                     as_float(where, "optimizer", key, t[key], s.lo, s.hi, s.lo_open,
                              examples[key]))
            values.append((key, value))
    return OptimizerSpec(name, tuple(values))


def _optimizer_name(where: Where, value: Any) -> str:
    from glowsim.strategies.registry import OPTIMIZERS

    name = as_str(where, "optimizer", "name", value)
    if name not in OPTIMIZERS:
        known = OPTIMIZERS.names()
        raise where.fail("[optimizer] name", f"unknown optimizer {name!r}; known: "
                         f"{', '.join(known)}", did_you_mean(name, known))
    return name
