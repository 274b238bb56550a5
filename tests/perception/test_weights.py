"""Weights are verified against the manifest before they are loaded."""
from __future__ import annotations

import json

import pytest
import torch

from glowsim.errors import UserError
from glowsim.perception import weights as W
from glowsim.perception.detector import CenterNetDetector, DetectorConfig
from glowsim.perception.flow import FeatureFlow, FlowConfig


@pytest.fixture()
def folder(tmp_path):
    det = CenterNetDetector()
    W.save_weights(tmp_path / "detector.pt", "detector", det.config.to_dict(), det.state_dict(),
                   {"command": "glowsim train detector --data D --out X"})
    det_sha = W.read_manifest(tmp_path)["files"]["detector.pt"]["sha256"]
    flow = FeatureFlow(FlowConfig(dim=256, hidden=16, layers=2))
    W.save_weights(tmp_path / "flow.pt", "flow", flow.config.to_dict(), flow.state_dict(),
                   {"command": "glowsim train flow --data D --out X", "detector_sha256": det_sha})
    return tmp_path


def test_roundtrip(folder):
    det = W.load_detector(folder / "detector.pt")
    assert isinstance(det, CenterNetDetector) and not det.training
    assert not any(p.requires_grad for p in det.parameters())
    flow = W.load_flow(folder / "flow.pt")
    assert flow.config.layers == 2
    entry = W.read_manifest(folder)["files"]["detector.pt"]
    assert len(entry["sha256"]) == 64 and entry["bytes"] == (folder / "detector.pt").stat().st_size


def test_missing_file_names_file_and_command(folder):
    (folder / "detector.pt").unlink()
    with pytest.raises(UserError) as exc:
        W.load_detector(folder / "detector.pt")
    msg = str(exc.value)
    assert "detector.pt" in msg and "missing" in msg and "glowsim train detector" in msg


def test_missing_default_weights_name_the_regenerating_command(tmp_path, monkeypatch):
    monkeypatch.setattr(W, "MODELS_DIR", tmp_path)
    with pytest.raises(UserError, match="glowsim data make .* glowsim train detector"):
        W.load_detector()


def test_tampered_file_is_refused_before_unpickling(folder, monkeypatch):
    path = folder / "detector.pt"
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    path.write_bytes(bytes(data))

    def _no_load(*a, **k):
        raise AssertionError("torch.load must not run on an unverified file")
    monkeypatch.setattr(torch, "load", _no_load)
    with pytest.raises(UserError, match="do not match the sha256"):
        W.load_detector(path)


def test_truncated_file_is_refused(folder):
    path = folder / "flow.pt"
    path.write_bytes(path.read_bytes()[:1000])
    with pytest.raises(UserError, match="flow.pt.*sha256"):
        W.load_flow(path)


def test_file_not_in_manifest_is_refused(folder):
    manifest = json.loads((folder / "manifest.json").read_text())
    del manifest["files"]["detector.pt"]
    (folder / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(UserError, match="not listed"):
        W.load_detector(folder / "detector.pt")


def test_damaged_manifest_is_a_user_error(folder):
    (folder / "manifest.json").write_text("{not json")
    with pytest.raises(UserError, match="manifest"):
        W.load_detector(folder / "detector.pt")


def test_flow_of_another_detector_is_refused(folder):
    other = CenterNetDetector(DetectorConfig(score_threshold=0.5))
    W.save_weights(folder / "detector.pt", "detector", other.config.to_dict(), other.state_dict(), {})
    with pytest.raises(UserError, match="another detector"):
        W.load_flow(folder / "flow.pt")


def test_wrong_kind_is_refused(folder):
    (folder / "flow.pt").replace(folder / "detector.pt")
    manifest = json.loads((folder / "manifest.json").read_text())
    manifest["files"]["detector.pt"] = manifest["files"].pop("flow.pt")
    (folder / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(UserError, match="holds flow weights, not detector weights"):
        W.load_detector(folder / "detector.pt")


def test_a_copy_under_another_name_or_folder_is_verified_by_its_hash(folder, tmp_path_factory):
    elsewhere = tmp_path_factory.mktemp("elsewhere")
    (elsewhere / "mine.pt").write_bytes((folder / "detector.pt").read_bytes())
    with pytest.raises(UserError, match="have no manifest beside them"):   # not the shipped file
        W.load_detector(elsewhere / "mine.pt")
    (folder / "renamed.pt").write_bytes((folder / "detector.pt").read_bytes())
    assert isinstance(W.load_detector(folder / "renamed.pt"), CenterNetDetector)
    shipped = W.default_path("detector")
    (elsewhere / "shipped_copy.pt").write_bytes(shipped.read_bytes())
    _, _, entry = W.load_weights(elsewhere / "shipped_copy.pt", "detector")
    assert entry["sha256"] == W.read_manifest(shipped.parent)["files"][shipped.name]["sha256"]


def test_saved_file_loads_with_weights_only(folder):
    payload = torch.load(folder / "detector.pt", weights_only=True)
    assert payload["format"] == W.FORMAT and payload["kind"] == "detector"


def test_the_shipped_networks_were_trained_through_the_shipped_camera():
    # a refit of the d435 preset changes every frame the benchmark shows the detector; weights
    # trained on a data set captured through another preset are stale (as the policy's reward
    # detector is checked in tests/gym/test_learned.py), and the flow must be of the shipped detector
    from glowsim.perception.data import camera_digest

    files = W.read_manifest(W.default_path("detector").parent)["files"]
    det, flow = files["detector.pt"], files["flow.pt"]
    for name, entry in (("detector", det), ("flow", flow)):
        assert entry["data"].get("camera_config") == camera_digest("d435"), \
            f"the shipped {name} was trained through another d435 preset: retrain it (docs/results.md, 'Shipped weights')"
    assert det["data"]["hash"] == flow["data"]["hash"], "detector and flow were trained on different data sets"
    assert flow["detector_sha256"] == det["sha256"]
