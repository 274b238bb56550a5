"""pyproject.toml declares exactly what glowsim imports, and the test extra what only tests need."""
from __future__ import annotations

import ast
import sys
import tomllib
from pathlib import Path

from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

REPO = Path(__file__).resolve().parent.parent

# Import names that differ from their distribution's name (after PEP 503 normalisation).
DIST_OF_IMPORT = {"PIL": "pillow", "colour": "colour-science"}


def _dists(requirements: list[str]) -> set[str]:
    return {canonicalize_name(Requirement(r).name) for r in requirements}


def third_party_imports(root: Path, local: set[str] = frozenset()) -> dict[str, set[str]]:
    """{distribution: files importing it} for every absolute import under root, anywhere in a
    file (function bodies too), that is neither the standard library, glowsim nor a local module."""
    found: dict[str, set[str]] = {}
    for path in sorted(root.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                tops = [alias.name.split(".")[0] for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                tops = [node.module.split(".")[0]]
            else:
                continue
            for top in tops:
                if top in sys.stdlib_module_names or top == "glowsim" or top in local:
                    continue
                dist = canonicalize_name(DIST_OF_IMPORT.get(top, top))
                found.setdefault(dist, set()).add(path.relative_to(root.parent).as_posix())
    return found


def _project() -> dict:
    return tomllib.loads((REPO / "pyproject.toml").read_text())["project"]


def test_the_scan_sees_imports_inside_functions_and_maps_names(tmp_path):
    (tmp_path / "m.py").write_text("import os\nfrom . import x\ndef f():\n    from PIL import Image\n"
                                   "    import tomli_w, helper\n")
    where = {f"{tmp_path.name}/m.py"}
    assert third_party_imports(tmp_path, {"helper"}) == {"pillow": where, "tomli-w": where}


#: Optional extras of glowsim itself (imported only by the feature that needs them, which says
#: how to install them when they are missing); the test extra is the tests'.
RUNTIME_EXTRAS = ("ray",)


def test_runtime_dependencies_are_what_glowsim_imports():
    project = _project()
    declared = _dists(project["dependencies"])
    extras = _dists([r for e in RUNTIME_EXTRAS for r in project["optional-dependencies"][e]])
    used = third_party_imports(REPO / "glowsim")
    undeclared = {d: sorted(files) for d, files in used.items() if d not in declared | extras}
    assert not undeclared, f"imported by glowsim but not in [project] dependencies: {undeclared}"
    unused = (declared | extras) - set(used)
    assert not unused, f"declared runtime dependencies that glowsim never imports: {sorted(unused)}"


def test_tests_and_benchmarks_need_only_declared_packages():
    project = _project()
    runtime = _dists(project["dependencies"]) | _dists(
        [r for e in RUNTIME_EXTRAS for r in project["optional-dependencies"][e]])
    test_extra = _dists(project["optional-dependencies"]["test"])
    local = {p.stem for p in (REPO / "tests").rglob("*.py")}   # helpers such as bench_fakes
    scripts = {p.stem for p in (REPO / "benchmarks").rglob("*.py")}  # a script's sibling import
    used = third_party_imports(REPO / "benchmarks", scripts)
    for dist, files in third_party_imports(REPO / "tests", local).items():
        used.setdefault(dist, set()).update(files)
    undeclared = {d: sorted(files) for d, files in used.items() if d not in runtime | test_extra}
    assert not undeclared, f"imported by tests or benchmarks but declared nowhere: {undeclared}"
    unused = test_extra - set(used)
    assert not unused, f"test extra entries no test imports: {sorted(unused)}"
    assert not test_extra & runtime, "a test-only package is also a runtime dependency"


def test_the_torch_range_admits_the_pinned_cpu_wheel():
    """`make setup` installs torch==2.13.0 first; the declared range must not make pip replace it."""
    (torch,) = [Requirement(r) for r in _project()["dependencies"] if Requirement(r).name == "torch"]
    assert torch.specifier.contains("2.13.0"), f"torch 2.13.0 is outside {torch}"
    assert '"torch==2.13.0"' in (REPO / "Makefile").read_text()
