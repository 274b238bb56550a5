"""benchmarks/experiments/real_detections.py: classes reported per frame on real and simulated frames."""
from __future__ import annotations

import numpy as np
import pytest
import torch

from glowsim.perception.detector import Detections

NAMES = ("apple", "banana", "cup")


class FakeDetector:
    """Reports, for each image, the classes whose channel-0 marker pixel is set."""

    def detect(self, x):
        out = []
        for img in x:
            labels = [k for k in range(len(NAMES)) if int(img[0, 0, k]) > 0]
            n = len(labels)
            out.append(Detections(torch.tensor([[0.0, 0.0, 4.0, 4.0]] * n).reshape(n, 4),
                                  torch.full((n,), 0.5), torch.tensor(labels, dtype=torch.int64)))
        return out


def _img(*labels):
    im = np.zeros((8, 8, 3), np.uint8)
    for k in labels:
        im[0, k, 0] = 1
    return im


def test_classes_reported_and_summary(repo_script):
    mod = repo_script("benchmarks/experiments/real_detections.py")
    images = [_img(0, 2), _img(), _img(2), _img(1, 2)]
    dets = mod.detect_all(FakeDetector(), images, batch=3)      # batches of 3 and 1
    found = mod.classes_reported(dets, NAMES)
    assert found == [{"apple", "cup"}, set(), {"cup"}, {"banana", "cup"}]
    s = mod.summarise(found, NAMES)
    assert s["frames"] == 4 and s["total"] == 5
    assert s["classes_per_frame"] == pytest.approx(1.25)
    assert s["per_class"] == {"apple": 1, "banana": 1, "cup": 3}
    im = mod.draw_boxes(np.zeros((8, 8, 3), np.uint8), dets[0], NAMES)
    assert np.asarray(im).max() == 255                           # the boxes are drawn


def test_missing_captures_are_one_line(repo_script, tmp_path):
    mod = repo_script("benchmarks/experiments/real_detections.py")
    with pytest.raises(SystemExit, match=r"^real_detections: no captures in .*pass --reference"):
        mod.main(["--bench", str(tmp_path), "--reference", str(tmp_path / "nowhere")])
