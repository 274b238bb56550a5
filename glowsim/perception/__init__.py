"""Perception: the detector, the normalizing flow on its features, and the gradient image.

    from glowsim.perception.weights import load_detector, load_flow
    from glowsim.perception.gradient import analyse, gradient_image

    det, flow = load_detector(), load_flow()          # shipped weights, verified by sha256
    out = analyse(det, flow, images)                  # images: uint8 (B, 3, H, W) captures
    out.detections, out.gradient.image, out.roi       # boxes, |∂ log p / ∂ I| (B, H, W), ROI mean

See docs/perception.md. Nothing here imports Mitsuba; `data.py` calls glowsim.scene to render.
"""
