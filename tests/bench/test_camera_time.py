from __future__ import annotations

import numpy as np
import pytest

from glowsim.bench.camera_time import (camera_seconds, evaluation_seconds, frame_period_s,
                                       frames_seconds)


def test_frame_period_30fps_until_exposure_exceeds_it():
    assert frame_period_s(100) == pytest.approx(1 / 30)      # 10 ms
    assert frame_period_s(333) == pytest.approx(1 / 30)      # 33.3 ms fits in 33.33 ms
    assert frame_period_s(334) == pytest.approx(0.0334)      # lowers the frame rate
    assert frame_period_s(666) == pytest.approx(0.0666)      # the authors' upper bound: 15 fps
    np.testing.assert_allclose(frame_period_s(np.array([1, 1000])), [1 / 30, 0.1])


def test_evaluation_is_three_dropped_plus_one_grabbed():
    assert evaluation_seconds(166) == pytest.approx(4 / 30)
    assert evaluation_seconds(1000) == pytest.approx(0.4)
    assert evaluation_seconds(166, overhead_s=0.05) == pytest.approx(4 / 30 + 0.05)
    assert evaluation_seconds(166, dropped=0) == pytest.approx(1 / 30)


def test_paper_budget_at_short_exposure():
    # 250 evaluations at <= 33.3 ms: 1000 frames at 30 fps = 33.3 s.
    assert camera_seconds([100] * 250) == pytest.approx(1000 / 30)
    assert camera_seconds([]) == 0.0
    assert camera_seconds([100, 1000]) == pytest.approx(4 / 30 + 0.4)
    assert frames_seconds(30, 100) == pytest.approx(1.0)


def test_bad_inputs():
    with pytest.raises(ValueError):
        frame_period_s(-1)
    with pytest.raises(ValueError):
        frame_period_s(100, fps=0)
    with pytest.raises(ValueError):
        evaluation_seconds(100, grabbed=0)
    with pytest.raises(ValueError):
        frames_seconds(-1, 100)
