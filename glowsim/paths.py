"""Where glowsim's shipped files and caches live."""
from __future__ import annotations

import os
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
ASSETS_DIR = REPO_ROOT / "assets"
MESHES_DIR = ASSETS_DIR / "meshes"
TEXTURES_DIR = ASSETS_DIR / "textures"
MODELS_DIR = ASSETS_DIR / "models"
SCENES_DIR = REPO_ROOT / "scenes"
PROTOCOLS_DIR = REPO_ROOT / "benchmarks" / "protocols"


def cache_dir() -> Path:
    """Render cache root: $GLOWSIM_CACHE, else $XDG_CACHE_HOME/glowsim, else ~/.cache/glowsim."""
    env = os.environ.get("GLOWSIM_CACHE")
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg) if xdg else Path.home() / ".cache"
    return base / "glowsim"
