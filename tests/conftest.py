from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest


@pytest.fixture(autouse=True)
def _isolated_cache(tmp_path_factory, monkeypatch):
    """Every test gets its own render cache, so tests never see each other's entries."""
    monkeypatch.setenv("GLOWSIM_CACHE", str(tmp_path_factory.mktemp("cache")))


def pytest_configure(config):
    # Deterministic, modest thread use on the 2-core CI machine.
    os.environ.setdefault("OMP_NUM_THREADS", "2")


REPO = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="session")
def repo_script():
    """Import a script of the repository that is not part of the package (benchmarks/...) as a
    module, by its path relative to the repository: ``repo_script("benchmarks/x/y.py")``."""
    import importlib.util

    def load(relative: str):
        path = REPO / relative
        spec = importlib.util.spec_from_file_location(path.stem, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = module     # as an import would (dataclasses look their module up)
        spec.loader.exec_module(module)
        return module

    return load


@pytest.fixture
def calibration_script(repo_script):
    """Import a script of benchmarks/calibration/ by name (``calibration_script("psf_scan")``),
    with that folder on ``sys.path`` for the test: the scripts import ``calibrate`` as a sibling."""
    folder = str(REPO / "benchmarks" / "calibration")
    sys.path.insert(0, folder)
    try:
        yield lambda name: repo_script(f"benchmarks/calibration/{name}.py")
    finally:
        sys.path.remove(folder)
