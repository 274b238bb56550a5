from __future__ import annotations

import os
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
