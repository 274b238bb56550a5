"""`glowsim data make` with the renderer and camera replaced by fakes (the real ones are slow)."""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from glowsim.errors import UserError
from glowsim.perception import data as D
from glowsim.perception.dataset import load_split, read_info
from glowsim.scene.classes import DEFAULT_CLASSES


@dataclass(frozen=True)
class _View:
    index: int
    hdr: np.ndarray
    meta: dict
    annotations: list
    categories: tuple
    instances: np.ndarray = None


class _Fakes:
    def __init__(self):
        self.renders: list[tuple[str, int, int]] = []

    def write_family_scene(self, seed, out_path, variant="train"):
        Path(out_path).parent.mkdir(parents=True, exist_ok=True)
        Path(out_path).write_text(f"<scene seed='{seed}'/>")
        return Path(out_path)

    def render_scene(self, xml, out_dir, views, seed, **kw):
        self.renders.append((Path(xml).read_text(), views, seed))
        self.last = (views, seed, kw["resolution"])
        return out_dir

    def load_render(self, out_dir):
        n, seed, (w, h) = self.last
        rng = np.random.default_rng(seed % 2**32)
        out = []
        for i in range(n):
            ann = {"category_id": 4, "bbox": [100, 60, 80, 40], "area": 2500, "iscrowd": 0,
                   "ignore": 0, "visible_fraction": 1.0, "instance_id": 1, "shape_id": "cup"}
            inst = np.zeros((h, w), np.uint16)
            inst[h // 4:h // 2, w // 4:w // 2] = 1
            out.append(_View(i, rng.uniform(0, 1, (h, w, 3)).astype(np.float32),
                             {"pose": {"radius": 0.4, "elevation_deg": 60.0, "azimuth_deg": 0.0}},
                             [ann], DEFAULT_CLASSES, inst))
        return out


class _FakeCapturer:
    def __init__(self, cfg):
        self.k = cfg.render_resolution[0] // cfg.resolution[0]

    def __call__(self, hdr, seed, objects=None):
        small = hdr.reshape(hdr.shape[0] // self.k, self.k, hdr.shape[1] // self.k, self.k, 3).mean((1, 3))
        noise = np.random.default_rng(seed % 2**32).normal(0, 0.01, small.shape)
        return (np.clip(small + noise, 0, 1) * 255).astype(np.uint8), {"params": {"exposure": 166}}


@pytest.fixture()
def fakes(monkeypatch):
    import glowsim.scene.dataset as sd
    import glowsim.scene.family as sf
    import glowsim.scene.render as sr

    f = _Fakes()
    monkeypatch.setattr(sf, "write_family_scene", f.write_family_scene)
    monkeypatch.setattr(sr, "render_scene", f.render_scene)
    monkeypatch.setattr(sd, "load_render", f.load_render)
    monkeypatch.setattr(D, "Capturer", _FakeCapturer)
    return f


def _make(out, **kw):
    args = dict(images=10, seed=5, views_per_scene=3, resolution=(32, 24), val_fraction=0.3,
                progress=False)
    args.update(kw)
    return D.make_dataset(out, **args)


def test_writes_splits_by_scene_with_scaled_boxes(fakes, tmp_path):
    info = _make(tmp_path)
    assert info["counts"]["train"]["images"] + info["counts"]["val"]["images"] == 10
    assert [n for _, n, _ in fakes.renders] == [3, 3, 3, 1]       # ceil(10 / 3) scenes
    train, _ = load_split(tmp_path, "train")
    val, val_coco = load_split(tmp_path, "val")
    scenes = lambda coco: {img["scene"] for img in coco["images"]}
    assert not scenes(json.loads((tmp_path / "train.json").read_text())) & scenes(val_coco)
    s = train[0]
    assert (s.width, s.height) == (32, 24)
    assert np.allclose(s.boxes[0], [50, 30, 90, 50]) and s.labels.tolist() == [3]   # halved
    assert s.path.exists() and read_info(tmp_path)["hash"] == info["hash"]
    assert not (tmp_path / ".work").exists()


def test_deterministic_per_seed(fakes, tmp_path):
    a = _make(tmp_path / "a")
    b = _make(tmp_path / "b")
    c = _make(tmp_path / "c", seed=6)
    assert a["hash"] == b["hash"] != c["hash"]


def test_resumes_finished_scenes(fakes, tmp_path):
    first = _make(tmp_path)
    n = len(fakes.renders)
    (tmp_path / "parts" / "scene_00003.json").unlink()
    again = _make(tmp_path)
    assert len(fakes.renders) == n + 1 and again["hash"] == first["hash"]


def test_refuses_a_folder_made_with_other_settings(fakes, tmp_path):
    _make(tmp_path)
    with pytest.raises(UserError, match="other settings"):
        _make(tmp_path, spp=4)


def test_records_the_white_balance_error_distribution(fakes, tmp_path):
    """config.json and dataset.json name the white-balance errors and their parameters; a folder
    made before them (the ±250 K perturbation, no such record) is refused, not resumed."""
    from glowsim.perception import wb_error

    info = _make(tmp_path)
    cfg_path = tmp_path / "config.json"
    for rec in (info["white_balance_error"], info["config"]["white_balance_error"],
                json.loads(cfg_path.read_text())["white_balance_error"]):
        assert rec["name"] == wb_error.NAME and rec["presets_k"]["tungsten"] == 2850.0
        assert rec["illuminant_cct_k"] == [2500.0, 10000.0] and rec["duv"] == [-0.02, 0.02]
    assert "white_balance" not in {p[0] for p in info["perturbations"]}
    old = json.loads(cfg_path.read_text())
    del old["white_balance_error"]
    cfg_path.write_text(json.dumps(old))
    with pytest.raises(UserError, match="other settings"):
        _make(tmp_path)


def test_bad_settings():
    with pytest.raises(UserError, match="--images"):
        D.DataConfig(images=1, seed=0).validate()
    with pytest.raises(UserError, match="integer multiple"):
        D.DataConfig(images=4, seed=0, resolution=(300, 240)).validate()


def test_metering_setting():
    assert "metering" not in D.DataConfig(images=4, seed=0).to_dict()   # old data sets still match
    assert D.DataConfig(images=4, seed=0, metering="objects").to_dict()["metering"] == "objects"
    with pytest.raises(UserError, match="--metering"):
        D.DataConfig(images=4, seed=0, metering="spot").validate()


def test_lamp_variant_defaults_to_object_metering(fakes, tmp_path):
    info = _make(tmp_path / "lamp", family_variant="lamp")
    assert info["config"]["metering"] == "objects" and info["config"]["family_variant"] == "lamp"
    info = _make(tmp_path / "train")
    assert "metering" not in info["config"]


def test_object_metering_exposes_for_the_objects():
    """A dark table with objects in one corner and a lamp-bright stripe: the frame's auto-exposure
    is pulled down by the stripe and leaves the objects dark; object metering brings their median
    luma near its target range."""
    import torch

    hdr = np.full((480, 640, 3), 0.01, np.float32)
    hdr[:, 440:640] = 100.0                                    # the lamp, far enough from the
                                                               # objects that its veil is weak
    objects = np.zeros((480, 640), bool)
    objects[40:200, 40:200] = True
    hdr[objects] = 0.004
    medians = {}
    for metering in D.METERING:
        cap = D.Capturer(D.DataConfig(images=2, seed=0, metering=metering))
        arr, cam = cap(hdr, 7, objects=objects)
        prep = cap.cam.prepare(hdr)
        from glowsim.sensor.params import CameraParams

        full = cap.cam.capture(prep, CameraParams.from_dict(cam["params"]), 0).images[0].float()
        luma = 0.299 * full[0] + 0.587 * full[1] + 0.114 * full[2]
        medians[metering] = float(luma[torch.from_numpy(objects)].median())
        assert cam["params"]["auto_exposure"] is False
    lo, hi = D.OBJECT_TARGET_RANGE
    assert medians["frame"] < 0.7 * lo                       # the lamp pulls the frame's AE down
    assert lo / 1.6 < medians["objects"] < hi * 1.6        # the perturbation moves it ±0.3 EV
    assert medians["objects"] > 1.8 * medians["frame"]


def test_perturbation_is_modest_and_switches_auto_off():
    from glowsim.sensor.params import CameraParams

    base = CameraParams.default().replace(auto_exposure=True, auto_white_balance=True)
    rng = np.random.default_rng(0)
    ps = [D.perturb(base, rng) for _ in range(200)]
    assert not any(p.auto_exposure or p.auto_white_balance for p in ps)
    exp = np.array([p.exposure for p in ps], float)
    assert 0.6 < np.exp(np.log(exp / 166).std()) < 1.5             # about ±0.3 EV
    assert np.abs(np.array([p.gain for p in ps]) - 64).max() < 25


def test_real_camera_capture_path():
    cap = D.Capturer(D.DataConfig(images=2, seed=0))
    hdr = np.full((480, 640, 3), 0.2, np.float32)
    arr, cam = cap(hdr, 123)
    assert arr.shape == (240, 320, 3) and arr.dtype == np.uint8
    assert cam["params"]["auto_exposure"] is False and "converged" in cam
    dark, c_dark = cap(hdr, 123, mode=1 / 16)
    assert c_dark["params"]["exposure"] < cam["converged"]["exposure"] and dark.mean() < arr.mean()
    _, c_def = cap(hdr, 123, mode="default")
    assert c_def["params"]["exposure"] == 166
    with pytest.raises(ValueError, match="capture mode"):
        cap(hdr, 1, mode="auto")


def test_parallel_workers_give_the_same_data_set(fakes, tmp_path, monkeypatch):
    monkeypatch.setattr(D, "MP_CONTEXT", "fork")   # the fakes live in this process
    one = D.make_dataset(tmp_path / "one", 12, seed=3, views_per_scene=2, spp=1,
                         resolution=(32, 24), progress=False)
    two = D.make_dataset(tmp_path / "two", 12, seed=3, views_per_scene=2, spp=1,
                         resolution=(32, 24), progress=False, jobs=3)
    assert two["hash"] == one["hash"]
    assert two["counts"] == one["counts"]
    with pytest.raises(UserError, match="--jobs"):
        D.make_dataset(tmp_path / "three", 12, seed=3, jobs=0, progress=False)


def test_image_writer_is_atomic_with_a_unique_temporary_name(tmp_path):
    """The data set's PNG writer is glowsim.imageio's: it returns the sha256 of the bytes on disk,
    leaves no temporary file, and never touches another writer's temporary file (the old writer
    used the fixed name `.NAME.tmp`, so two writers of one image collided)."""
    import hashlib

    from glowsim import imageio
    from glowsim.perception import dataset

    assert dataset.write_png is imageio.write_png
    arr = np.random.default_rng(0).integers(0, 256, (6, 8, 3), dtype=np.uint8)
    dest = tmp_path / "images" / "a.png"
    other = dest.with_name(".a.png.tmp")
    other.parent.mkdir(parents=True)
    other.write_bytes(b"another writer's half-written file")
    digest = dataset.write_png(dest, arr)
    assert digest == hashlib.sha256(dest.read_bytes()).hexdigest()
    assert other.read_bytes() == b"another writer's half-written file"
    assert sorted(p.name for p in dest.parent.iterdir()) == [".a.png.tmp", "a.png"]
    assert np.array_equal(imageio.read_png(dest), arr)
    with pytest.raises(ValueError, match="uint8 or uint16"):
        dataset.write_png(dest, arr.astype(np.float32))


def test_render_resolution_equal_to_the_stored_one_keeps_the_captures(fakes, tmp_path):
    """--render-resolution: the scenes are rendered at it and the boxes scaled to the stored size;
    equal to the stored size, nothing is reduced (a 640x480 set for a detector of either size)."""
    info = _make(tmp_path, resolution=(64, 48), render_resolution=(64, 48))
    assert fakes.last[2] == (64, 48)
    assert info["config"]["render_resolution"] == [64, 48]
    assert "--render-resolution 64x48" in info["command"]
    train, _ = load_split(tmp_path, "train")
    assert (train[0].width, train[0].height) == (64, 48)
    assert np.allclose(train[0].boxes[0], [100, 60, 180, 100])     # not halved
    default = _make(tmp_path / "default", resolution=(64, 48))
    assert fakes.last[2] == (128, 96) and "--render-resolution" not in default["command"]
    with pytest.raises(UserError, match="integer multiple"):
        _make(tmp_path / "bad", resolution=(64, 48), render_resolution=(100, 48))


def test_renders_are_denoised_unless_asked_not_to(fakes, monkeypatch, tmp_path):
    """The training renders are denoised as the benchmark's are (the render call carries it, the
    config and the command record it); --no-denoise is a data set of its own, and a folder made
    before the option (no such key) still resumes as one made without it."""
    import glowsim.scene.render as sr

    seen = []
    real = fakes.render_scene
    monkeypatch.setattr(sr, "render_scene", lambda *a, **kw: (seen.append(kw["denoise"]), real(*a, **kw))[1])
    on = _make(tmp_path / "on")
    assert seen and all(seen) and on["config"]["denoise"] is True
    assert "--no-denoise" not in on["command"]
    seen.clear()
    off = _make(tmp_path / "off", denoise=False)
    assert seen and not any(seen) and "--no-denoise" in off["command"]
    assert "denoise" not in off["config"]           # as the folders made before the option
    with pytest.raises(UserError, match="other settings"):
        _make(tmp_path / "off")               # the default (denoised) is another data set


def test_a_worker_whose_parent_is_gone_stops_before_its_next_scene(fakes, tmp_path):
    """A worker of `--jobs N` is told its parent's pid: once the parent is gone (a SIGTERM skips
    the pool's shutdown) it makes no further scene, where it used to render on as an orphan."""
    import os

    cfg = D.DataConfig(images=6, seed=5, views_per_scene=3, resolution=(32, 24))
    (tmp_path / "parts").mkdir()
    D._scene_jobs(tmp_path, cfg, set(), [0, 1], None, None, parent=os.getpid() + 10 ** 6)
    assert fakes.renders == [] and not list((tmp_path / "parts").iterdir())
    D._scene_jobs(tmp_path, cfg, set(), [0], None, None, parent=os.getppid())
    assert len(fakes.renders) == 1 and (tmp_path / "parts" / "scene_00000.json").exists()


def test_a_folder_made_through_another_camera_is_refused(fakes, monkeypatch, tmp_path):
    """The config records a digest of the camera preset's constants: after a refit of the preset
    the same command refuses to resume (it would mix two cameras in one data set)."""
    import glowsim.sensor.presets as P

    info = _make(tmp_path)
    assert info["config"]["camera_config"] == D.camera_digest("d435")
    real = P.preset
    monkeypatch.setattr(P, "preset", lambda name: real(name).replace(**{"optics.glare_fraction": 0.2}))
    assert D.camera_digest("d435") != info["config"]["camera_config"]
    with pytest.raises(UserError, match="other settings"):
        _make(tmp_path)


def test_a_capture_size_above_the_render_upsamples_the_render_first():
    """--capture-resolution: a 160x120 render captured at 320x240 is the 320x240 capture of the
    render with each pixel repeated into a 2x2 block (same bytes, same options), area-reduced to
    the stored size; objects metering sees the mask upsampled the same way."""
    rng = np.random.default_rng(3)
    hdr = rng.uniform(0.05, 0.4, (120, 160, 3)).astype(np.float32)
    hdr[40:60, 100:140] = 80.0                                   # a lamp
    objects = np.zeros((120, 160), bool)
    objects[10:50, 10:60] = True
    up = D.Capturer(D.DataConfig(images=2, seed=0, render_resolution=(160, 120),
                                 capture_resolution=(320, 240), resolution=(160, 120),
                                 metering="objects"))
    ref = D.Capturer(D.DataConfig(images=2, seed=0, render_resolution=(320, 240),
                                  resolution=(160, 120), metering="objects"))
    assert (up.up, up.k, ref.up, ref.k) == (2, 2, 1, 2)
    a, rec_a = up(hdr, 5, objects=objects)
    b, rec_b = ref(D.upsample_nearest(hdr, 2), 5, objects=D.upsample_nearest(objects, 2))
    assert a.shape == (120, 160, 3) and np.array_equal(a, b) and rec_a == rec_b
    assert D.upsample_nearest(objects, 2).shape == (240, 320)


def test_capture_resolution_is_checked_and_recorded_only_when_set():
    from glowsim.errors import UserError

    base = D.DataConfig(images=2, seed=0)
    assert "capture_resolution" not in base.to_dict() and base.capture_size == (640, 480)
    cfg = D.DataConfig(images=2, seed=0, render_resolution=(320, 240), capture_resolution=(640, 480))
    assert cfg.to_dict()["capture_resolution"] == [640, 480]
    cfg.validate()
    with pytest.raises(UserError, match=r"capture resolution 500x480 must be an integer multiple "
                                        r"of the render resolution 320x240"):
        D.DataConfig(images=2, seed=0, render_resolution=(320, 240),
                     capture_resolution=(500, 480)).validate()


def test_capture_resolution_renders_small_and_keeps_the_boxes_at_the_render_scale(fakes, tmp_path):
    """--render-resolution 64x48 --capture-resolution 128x96: the scenes are rendered at 64x48
    (the capturer upsamples them), the boxes stay the render's, the command records the option."""
    info = _make(tmp_path, resolution=(64, 48), render_resolution=(64, 48),
                 capture_resolution=(128, 96))
    assert fakes.last[2] == (64, 48)
    assert info["config"]["capture_resolution"] == [128, 96]
    assert "--render-resolution 64x48" in info["command"] and "--capture-resolution 128x96" in info["command"]
    train, _ = load_split(tmp_path, "train")
    assert np.allclose(train[0].boxes[0], [100, 60, 180, 100])
    same = _make(tmp_path / "same", resolution=(64, 48), render_resolution=(64, 48),
                 capture_resolution=(64, 48))          # the render's own size: the option is moot
    assert "capture_resolution" not in same["config"] and "--capture-resolution" not in same["command"]
