"""The HDR denoiser (glowsim.scene.denoise) and the render setting that uses it."""
from __future__ import annotations

import json
import sys

import numpy as np
import pytest

from glowsim.errors import UserError

pytest.importorskip("pyoidn")

from glowsim.scene.denoise import denoise_hdr  # noqa: E402

H, W = 96, 128


def _clean() -> np.ndarray:
    """A smooth HDR image: a horizontal ramp of grey light, tinted, 0.1 to 1.0."""
    ramp = np.linspace(0.1, 1.0, W, dtype=np.float32)[None, :, None]
    return np.broadcast_to(ramp * np.array([1.0, 0.8, 0.6], np.float32), (H, W, 3)).copy()


def _noisy(clean: np.ndarray, seed: int = 0, fireflies: float = 0.01,
           firefly_gain: float = 10.0) -> np.ndarray:
    """An unbiased Monte Carlo-like estimate of `clean` (its expectation is `clean`): each pixel
    the mean of 16 exponential samples (25 % relative deviation), except a fraction `fireflies`
    of the pixels, which are `firefly_gain` times their value (the others scaled down so that
    the fireflies carry their share of the light, as in a path tracer)."""
    rng = np.random.default_rng(seed)
    m = rng.exponential(1.0, (16,) + clean.shape[:2] + (1,)).mean(axis=0)
    hot = rng.random(clean.shape[:2] + (1,)) < fireflies
    m = np.where(hot, firefly_gain, m * (1 - fireflies * firefly_gain) / (1 - fireflies))
    return (clean * m).astype(np.float32)


def test_deterministic_bytes_and_thread_count():
    x = _noisy(_clean())
    a = denoise_hdr(x)
    b = denoise_hdr(x.copy())
    assert a.dtype == np.float32 and a.shape == x.shape
    assert a.tobytes() == b.tobytes()
    # One and two threads give the same bytes (glowsim.scene.denoise's docstring).
    assert denoise_hdr(x, threads=1).tobytes() == a.tobytes()
    # With auxiliary images too, and the input is left as it was.
    before = x.copy()
    alb = np.full_like(x, 0.5)
    nrm = np.zeros_like(x)
    nrm[..., 2] = 1.0
    assert denoise_hdr(x, alb, nrm).tobytes() == denoise_hdr(x, alb, nrm).tobytes()
    assert x.tobytes() == before.tobytes()


# A fresh interpreter; torch, which pyoidn imports when it can (seconds), is kept out.
_FRESH = """
import sys; sys.modules["torch"] = None
import hashlib, numpy as np
from glowsim.scene.denoise import denoise_hdr
x = np.random.default_rng(7).gamma(1.0, 1.0, (64, 80, 3)).astype(np.float32)
print(hashlib.sha256(denoise_hdr(x).tobytes()).hexdigest())
"""


def test_same_bytes_in_a_fresh_process():
    import hashlib
    import subprocess

    x = np.random.default_rng(7).gamma(1.0, 1.0, (64, 80, 3)).astype(np.float32)
    here = hashlib.sha256(denoise_hdr(x).tobytes()).hexdigest()
    out = subprocess.run([sys.executable, "-c", _FRESH], capture_output=True, text=True,
                         check=True, timeout=120)
    assert out.stdout.strip() == here


def test_reduces_noise_and_fireflies_keeps_mean():
    clean = _clean()
    x = _noisy(clean, seed=1)
    y = denoise_hdr(x)
    err_in = np.median(np.abs(x - clean) / clean)
    err_out = np.median(np.abs(y - clean) / clean)
    assert err_out < 0.25 * err_in, (err_in, err_out)     # measured: 0.18 -> 0.02
    assert (x > 3 * clean).mean() > 0.005                  # the fireflies are there before
    assert (y > 3 * clean).mean() < 0.0005                 # and gone after
    assert y.mean() == pytest.approx(clean.mean(), rel=0.04)
    assert y.mean() == pytest.approx(x.mean(), rel=0.04)


def test_keeps_a_step_edge():
    clean = np.full((H, W, 3), 0.1, np.float32)
    clean[:, W // 2:] = 1.0
    alb = np.where(clean > 0.5, 0.8, 0.08).astype(np.float32)
    nrm = np.zeros_like(clean)
    nrm[..., 2] = 1.0
    x = _noisy(clean, seed=2, fireflies=0.0)
    for y in (denoise_hdr(x), denoise_hdr(x, alb, nrm)):
        row = y[8:-8].mean(axis=0)[:, 1]             # mean over rows, green
        lo, hi = row[: W // 2 - 4].mean(), row[W // 2 + 4:].mean()
        assert lo == pytest.approx(0.1, rel=0.1) and hi == pytest.approx(1.0, rel=0.05)
        # the step stays a step: two pixels either side of it are already on their plateaus
        assert abs(row[W // 2 - 2] - 0.1) < 0.15 * 0.9
        assert abs(row[W // 2 + 1] - 1.0) < 0.15 * 0.9


def test_bad_inputs():
    x = _clean()
    with pytest.raises(ValueError, match="albedo"):
        denoise_hdr(x, normal=np.zeros_like(x))
    with pytest.raises(ValueError, match="shape"):
        denoise_hdr(x[..., :2])
    with pytest.raises(ValueError, match="shape"):
        denoise_hdr(x, np.zeros((H, W + 1, 3), np.float32))
    with pytest.raises(ValueError, match="quality"):
        denoise_hdr(x, quality="best")
    # non-finite and negative values count as 0, not as an OIDN failure
    bad = x.copy()
    bad[0, 0] = np.nan
    bad[1, 1] = np.inf
    bad[2, 2] = -1.0
    assert np.isfinite(denoise_hdr(bad)).all()


def test_missing_pyoidn_is_a_user_error(monkeypatch):
    import glowsim.scene.denoise as dn

    monkeypatch.setitem(sys.modules, "pyoidn", None)       # `import pyoidn` raises ImportError
    monkeypatch.setattr(dn, "_devices", {})
    with pytest.raises(UserError, match="pyoidn") as exc:
        dn.denoise_hdr(_clean())
    assert "pip install" in exc.value.one_line()


# ------------------------------------------------------------------------ the render setting
def test_render_setting_key_and_ground_truth(simple_scene, tmp_path, monkeypatch):
    from glowsim.imageio import read_exr
    import glowsim.scene.render as render_mod

    fields = []
    real_key = render_mod.render_key
    monkeypatch.setattr(render_mod, "render_key", lambda f: fields.append(f) or real_key(f))
    kw = dict(views=1, seed=3, spp=4, resolution=(48, 36), progress=False,
              cache_root=tmp_path / "cache")
    off = render_mod.render_scene(simple_scene, tmp_path / "off", **kw)
    on = render_mod.render_scene(simple_scene, tmp_path / "on", denoise=True, **kw)
    assert "denoise" not in fields[0] and fields[1]["denoise"]["denoiser"] == "oidn"
    assert {k: v for k, v in fields[1].items() if k != "denoise"} == fields[0]
    moff = json.loads((off / "view_000/meta.json").read_text())
    mon = json.loads((on / "view_000/meta.json").read_text())
    assert moff["cache_key"] == real_key(fields[0]) != mon["cache_key"]
    assert "denoise" not in moff and mon["denoise"]["oidn"]
    assert "denoise" not in json.loads((off / "render.json").read_text())["settings"]
    assert json.loads((on / "render.json").read_text())["settings"]["denoise"] is True
    # Ground truth unchanged: the same instance ids and annotations; only the HDR differs.
    assert (off / "view_000/instances.png").read_bytes() == \
        (on / "view_000/instances.png").read_bytes()
    assert json.loads((off / "annotations.json").read_text()) == \
        json.loads((on / "annotations.json").read_text())
    h_off, h_on = read_exr(off / "view_000/hdr.exr"), read_exr(on / "view_000/hdr.exr")
    assert h_on.shape == h_off.shape and not np.array_equal(h_on, h_off)
    assert h_on.mean() == pytest.approx(h_off.mean(), rel=0.1)
    # The denoised render is cached under its own key: a second run renders nothing.
    again = render_mod.render_scene(simple_scene, tmp_path / "again", denoise=True, **kw)
    assert json.loads((again / "render.json").read_text())["rendered_now"] == 0
    assert (again / "view_000/hdr.exr").read_bytes() == (on / "view_000/hdr.exr").read_bytes()
