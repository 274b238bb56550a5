"""The gradient image and the ROI objective."""
from __future__ import annotations

import pytest
import torch

from glowsim.perception.detector import CenterNetDetector, Detections
from glowsim.perception.flow import FeatureFlow
from glowsim.perception.gradient import analyse, box_union_mask, gradient_image, roi_mean
from glowsim.scene.classes import DEFAULT_CLASSES


@pytest.fixture(scope="module")
def models():
    torch.manual_seed(0)
    det = CenterNetDetector().frozen()
    flow = FeatureFlow()
    with torch.no_grad():
        for c in flow.couplings:            # non-identity flow
            c.alpha.weight.normal_(0, 0.05)
            c.beta.weight.normal_(0, 0.05)
        imgs = torch.rand(6, 3, 240, 320)
        flow.set_standardisation(det.features(imgs))
        flow.ref_log_prob.fill_(float(flow.log_prob(det.features(imgs)).mean()))
    return det, flow.frozen()


@pytest.mark.parametrize("hw", [(240, 320), (480, 640)])
def test_shape_and_finiteness(models, hw):
    det, flow = models
    imgs = torch.randint(0, 256, (2, 3, *hw), dtype=torch.uint8)
    g = gradient_image(det, flow, imgs)
    assert g.image.shape == (2, *hw)
    assert torch.isfinite(g.image).all() and (g.image >= 0).all() and g.image.sum() > 0
    assert g.log_prob.shape == (2,) and g.features.shape == (2, 256)


def test_batched_equals_one_by_one(models):
    det, flow = models
    imgs = torch.randint(0, 256, (3, 3, 240, 320), dtype=torch.uint8)
    batch = gradient_image(det, flow, imgs).image
    one = gradient_image(det, flow, imgs[2:3]).image
    # float32 convolution kernels differ with the batch size: equal to ~1e-4 of the map's scale
    assert torch.allclose(batch[2:3], one, rtol=1e-3, atol=1e-4 * float(one.max()))


@pytest.mark.parametrize("hw", [(240, 320), (480, 640), (300, 400)])
def test_matches_autograd_by_hand(models, hw):
    """Also for 640×480, where the gradient is taken at the working size and expanded."""
    det, flow = models
    x = torch.rand(1, 3, *hw, requires_grad=True)
    flow.log_prob(det.features(x)).sum().backward()
    ref = x.grad.abs().mean(1)
    assert torch.allclose(gradient_image(det, flow, x.detach()).image, ref, rtol=1e-4,
                          atol=1e-5 * float(ref.max()))


def test_mode_p_is_scaled_log_p(models):
    det, flow = models
    imgs = torch.randint(0, 256, (2, 3, 240, 320), dtype=torch.uint8)
    g_log = gradient_image(det, flow, imgs, mode="log_p")
    g_p = gradient_image(det, flow, imgs, mode="p")
    rel = torch.exp(g_log.log_prob - flow.ref_log_prob)
    assert torch.allclose(g_p.image, g_log.image * rel[:, None, None], rtol=1e-4)
    with pytest.raises(ValueError, match="mode"):
        gradient_image(det, flow, imgs, mode="logp")


def test_box_union_mask():
    m = box_union_mask(torch.tensor([[0.0, 0.0, 2.0, 2.0], [1.0, 1.0, 3.0, 4.0]]), 5, 5)
    expected = torch.zeros(5, 5, dtype=torch.bool)
    expected[0:2, 0:2] = True
    expected[1:4, 1:3] = True
    assert torch.equal(m, expected)


def test_roi_mean_over_union_and_whole_image_fallback():
    g = torch.zeros(2, 4, 4)
    g[0, :2, :2] = 1.0                        # inside the box: mean 1
    g[1] = torch.arange(16.0).view(4, 4)
    dets = [Detections(torch.tensor([[0.0, 0.0, 2.0, 2.0]]), torch.tensor([0.9]), torch.tensor([3])),
            Detections.empty()]
    out = roi_mean(g, dets, DEFAULT_CLASSES)
    assert torch.allclose(out, torch.tensor([1.0, 7.5]))


def test_roi_ignores_classes_outside_the_eight():
    g = torch.arange(16.0).view(1, 4, 4)
    dets = [Detections(torch.tensor([[0.0, 0.0, 1.0, 1.0]]), torch.tensor([0.9]), torch.tensor([1]))]
    out = roi_mean(g, dets, classes=("apple", "person"))     # label 1 = person: not of interest
    assert torch.allclose(out, torch.tensor([7.5]))


def test_analyse_is_one_pass_of_detect_and_gradient(models):
    det, flow = models
    imgs = torch.randint(0, 256, (2, 3, 480, 640), dtype=torch.uint8)
    a = analyse(det, flow, imgs, score_threshold=0.0)
    ref = gradient_image(det, flow, imgs)
    assert torch.allclose(a.gradient.image, ref.image, rtol=1e-4, atol=1e-10)
    d = det.detect(imgs, score_threshold=0.0)
    assert torch.allclose(a.detections[0].boxes, d[0].boxes, atol=1e-4)
    assert torch.allclose(a.roi, roi_mean(ref.image, d, det.classes), rtol=1e-4)
