"""Training code paths: the tiny CI runs through the CLI, and a detector that can overfit."""
from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from glowsim.cli import main
from glowsim.perception.dataset import load_images, load_split
from glowsim.perception.detector import STRIDE, CenterNetDetector, DetectorConfig
from glowsim.perception.metrics import coco_evaluate
from glowsim.perception.synthetic import write_synthetic_dataset
from glowsim.perception.targets import build_targets, centernet_loss, collate, gaussian_radius
from glowsim.perception.weights import load_detector, load_flow


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    out = tmp_path_factory.mktemp("syn")
    write_synthetic_dataset(out, images=20, seed=0)
    return out


def test_tiny_training_through_the_cli(synthetic, tmp_path, capsys):
    models = tmp_path / "models"
    assert main(["train", "detector", "--data", str(synthetic), "--tiny", "--out", str(models)]) == 0
    assert main(["train", "flow", "--data", str(synthetic), "--tiny", "--out", str(models)]) == 0
    manifest = json.loads((models / "manifest.json").read_text())
    det, flow = manifest["files"]["detector.pt"], manifest["files"]["flow.pt"]
    assert "--tiny" in det["command"] and det["data"]["hash"].startswith("sha256:")
    assert set(det["metrics"]["per_class_ap50"]) == {"apple", "banana", "book", "cup", "fork",
                                                     "mouse", "scissors", "spoon"}
    assert flow["detector_sha256"] == det["sha256"]
    assert np.isfinite(flow["metrics"]["val_mean_log_prob"])
    load_flow(models / "flow.pt", models / "detector.pt")
    assert "mAP@0.5" in capsys.readouterr().out


def test_tiny_refuses_to_overwrite_shipped_weights(synthetic, capsys):
    assert main(["train", "detector", "--data", str(synthetic), "--tiny"]) == 2
    assert "--tiny needs an explicit --out" in capsys.readouterr().err


def test_missing_data_is_a_user_error(tmp_path, capsys):
    assert main(["train", "flow", "--data", str(tmp_path / "nope"), "--out", str(tmp_path)]) == 2
    assert "glowsim data make" in capsys.readouterr().err


def test_gaussian_radius_and_targets():
    # CenterNet's rule, as in its code (r = (b + sqrt(b² - 4ac)) / 2): 1.093 for a 4×4 box
    assert gaussian_radius(4.0, 4.0) == pytest.approx(1.0933, abs=1e-3)
    t = build_targets(np.array([[16.0, 8.0, 48.0, 40.0], [0, 0, 30, 30]], np.float32),
                      np.array([2, 1]), np.array([False, True]), 8, (30, 40))
    iy, ix = 3, 4          # centre (32, 24) px -> cell (4, 3) at stride 8
    assert t["heat"][2, iy, ix] == 1.0 and t["mask"].sum() == 1
    # centre on a cell corner: offset -0.5 from the centre of cell (4, 3)
    assert np.allclose(t["reg"][:, iy, ix], [np.log(4.0), np.log(4.0), -0.5, -0.5])
    assert t["weight"][1, :4, :4].max() == 0.0          # ignored box: its class is not penalised
    assert t["heat"][1].max() == 0.0


def test_detector_overfits_a_few_synthetic_images(tmp_path):
    """Loss, targets and decoding agree: a small detector learns 8 drawn images (at 160x120)."""
    write_synthetic_dataset(tmp_path, images=8, seed=3, size=(160, 120), val_fraction=0.01,
                            max_objects=3)
    samples, coco = load_split(tmp_path, "train")
    torch.manual_seed(0)
    cfg = DetectorConfig(input_size=(160, 120))
    model = CenterNetDetector(cfg)
    x = load_images(samples).float() / 255
    tgt = collate([build_targets(s.boxes, s.labels, s.ignore, 8, (120 // STRIDE, 160 // STRIDE))
                   for s in samples])
    opt = torch.optim.AdamW(model.parameters(), lr=3e-3)
    model.train()
    for _ in range(120):
        loss, _ = centernet_loss(model(x)[0], tgt)
        opt.zero_grad()
        loss.backward()
        opt.step()
    model.eval()
    dets = model.detect(load_images(samples), score_threshold=0.01)
    m = coco_evaluate(coco, {s.image_id: d for s, d in zip(samples, dets)})
    assert m["map50"] > 0.8, m


def test_zoom_crop_moves_boxes_with_the_pixels():
    from glowsim.perception.train import zoom_crop

    img = torch.zeros((3, 40, 60), dtype=torch.uint8)
    img[:, 10:20, 30:50] = 255                      # an object at x 30..50, y 10..20
    box = np.array([[30, 10, 50, 20]], np.float32)
    ign = np.zeros(1, bool)
    for zoom, off in ((0.5, (1.0, 1.0)), (0.5, (0.0, 0.3)), (1.25, (0.7, 0.2)), (1.0, (0.5, 0.5))):
        out, b, ig = zoom_crop(img, box, ign, zoom, off)
        assert out.shape == img.shape and out.dtype == torch.uint8
        x0, y0, x1, y1 = b[0]
        assert not ig[0]
        assert np.isclose(x1 - x0, 20 * zoom, atol=1) and np.isclose(y1 - y0, 10 * zoom, atol=1)
        ys, xs = np.nonzero(out[0].numpy() > 127)   # the white pixels sit inside the moved box
        assert xs.min() >= x0 - 1 and xs.max() <= x1 + 1 and ys.min() >= y0 - 1 and ys.max() <= y1 + 1
    # a crop that leaves less than half of the object marks it ignore
    out, b, ig = zoom_crop(img, box, ign, 1.25, (0.0, 0.0))     # window at the top-left: kept
    assert not ig[0]
    edge = np.array([[50, 10, 60, 20]], np.float32)             # at the right edge
    _, b, ig = zoom_crop(img, edge, ign, 1.25, (0.0, 0.0))      # pushed out of the frame
    assert ig[0] and b[0, 2] <= 60


def test_fine_tune_from_weights_with_another_training_set(synthetic, tmp_path):
    first, second = tmp_path / "first", tmp_path / "second"
    other = tmp_path / "other"
    write_synthetic_dataset(other, images=12, seed=5)
    assert main(["train", "detector", "--data", str(synthetic), "--tiny", "--out", str(first)]) == 0
    assert main(["train", "detector", "--data", str(synthetic), "--tiny", "--out", str(second),
                 "--init", str(first / "detector.pt"), "--also-train", str(other)]) == 0
    man = json.loads((second / "manifest.json").read_text())["files"]["detector.pt"]
    assert f"--init {first / 'detector.pt'}" in man["command"]
    assert f"--also-train {other}" in man["command"]
    base = json.loads((first / "manifest.json").read_text())["files"]["detector.pt"]
    init = man["training"]["init"]         # the chain of trainings stays on record
    assert init["path"] == str(first / "detector.pt") and init["sha256"] == base["sha256"]
    assert init["command"] == base["command"] and init["init"] is None
    assert man["also_train"][0]["hash"].startswith("sha256:")
    assert man["training"]["train_images"] > base["training"]["train_images"]
    # a missing init file is a one-line error
    assert main(["train", "detector", "--data", str(synthetic), "--tiny", "--out", str(second),
                 "--init", str(tmp_path / "nope.pt")]) == 2


def test_flow_with_another_training_set(synthetic, tmp_path):
    """`train flow --also-train`: the other set's training features are added; the held-out
    log-likelihood stays --data's validation split."""
    models, other = tmp_path / "models", tmp_path / "other"
    write_synthetic_dataset(other, images=12, seed=5)
    assert main(["train", "detector", "--data", str(synthetic), "--tiny", "--out", str(models)]) == 0
    assert main(["train", "flow", "--data", str(synthetic), "--tiny", "--out", str(models)]) == 0
    one = json.loads((models / "manifest.json").read_text())["files"]["flow.pt"]
    assert main(["train", "flow", "--data", str(synthetic), "--tiny", "--out", str(models),
                 "--also-train", str(other)]) == 0
    two = json.loads((models / "manifest.json").read_text())["files"]["flow.pt"]
    assert f"--also-train {other}" in two["command"] and two["also_train"][0]["hash"].startswith("sha256:")
    assert two["training"]["train_images"] > one["training"]["train_images"]
    assert two["training"]["val_images"] == one["training"]["val_images"]
    assert one["also_train"] == []
    load_flow(models / "flow.pt", models / "detector.pt")
    assert main(["train", "flow", "--data", str(synthetic), "--tiny", "--out", str(models),
                 "--also-train", str(tmp_path / "missing")]) == 2


def test_input_size_is_stored_with_the_weights(tmp_path, capsys):
    """--input-size: the manifest's configuration and the command carry it, the loaded detector
    works at it; 320x240 weights are a valid start for it (fully convolutional), and a size the
    data set's images cannot feed is a one-line error."""
    big = tmp_path / "big"
    write_synthetic_dataset(big, images=12, seed=1, size=(128, 96))
    small, wide = tmp_path / "small", tmp_path / "wide"
    assert main(["train", "detector", "--data", str(big), "--tiny", "--out", str(small),
                 "--input-size", "64x48"]) == 0
    assert main(["train", "detector", "--data", str(big), "--tiny", "--out", str(wide),
                 "--input-size", "128x96", "--init", str(small / "detector.pt")]) == 0
    man = json.loads((wide / "manifest.json").read_text())["files"]["detector.pt"]
    assert man["config"]["input_size"] == [128, 96] and "--input-size 128x96" in man["command"]
    det = load_detector(wide / "detector.pt")
    assert det.config.input_size == (128, 96)
    capsys.readouterr()
    assert main(["train", "detector", "--data", str(big), "--tiny", "--out", str(tmp_path / "x"),
                 "--input-size", "256x192"]) == 2
    err = capsys.readouterr().err
    assert "does not fit" in err and "--render-resolution 256x192" in err and "Traceback" not in err
    assert main(["train", "detector", "--data", str(big), "--tiny", "--out", str(tmp_path / "x"),
                 "--input-size", "65x48"]) == 2
    assert "multiple of" in capsys.readouterr().err
