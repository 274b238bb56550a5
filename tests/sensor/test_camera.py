from __future__ import annotations

import numpy as np
import pytest
import torch

from glowsim.sensor import pipeline
from glowsim.sensor.camera import (Camera, Capture, focal_px_from_meta, option_tensors,
                                   option_tensors_float)
from glowsim.sensor.errors import SensorInputError
from glowsim.sensor.params import OPTION_NAMES, CameraParams, SearchSpace, option
from glowsim.sensor.presets import preset
from glowsim.sensor.synthetic import flat_field

D = CameraParams.default()


def test_shapes_and_layouts(d435, scene_hdr):
    cap = d435.capture(scene_hdr, [D, D.replace(gain=10)], seed=[0, 1])
    assert isinstance(cap, Capture)
    assert cap.images.shape == (2, 3, *scene_hdr.shape[:2]) and cap.images.dtype == torch.uint8
    assert cap.effective == [D, D.replace(gain=10)] and cap.seeds == (0, 1)
    chw = torch.from_numpy(scene_hdr).permute(2, 0, 1)
    assert torch.equal(d435.capture(chw, D, 0).images, d435.capture(scene_hdr, D, 0).images)
    view = d435.prepare(scene_hdr)
    assert torch.equal(d435.capture(view, D, 0).images, d435.capture(scene_hdr, D, 0).images)


@pytest.mark.parametrize("bad,msg", [
    (np.zeros((8, 8), np.float32), r"\(H, W, 3\)"),
    (np.zeros((3, 8, 8), np.float32), r"\(H, W, 3\)"),
    (torch.zeros(8, 8, 3), r"\(3, H, W\)"),
    (np.zeros((8, 8, 3), np.uint8), "floating-point"),
    (np.full((8, 8, 3), np.nan, np.float32), "NaN"),
    (np.zeros((9, 8, 3), np.float32), "even width and height"),
    ([[0.0]], "numpy array or torch tensor"),
])
def test_bad_hdr_is_a_clear_error(d435, bad, msg):
    with pytest.raises(SensorInputError, match=msg):
        d435.prepare(bad)


def test_bad_batches_are_clear_errors(d435, scene_hdr):
    view = d435.prepare(scene_hdr)
    with pytest.raises(SensorInputError, match="2 settings but 3 seeds"):
        d435.capture(view, [D, D], seed=[1, 2, 3])
    with pytest.raises(SensorInputError, match="seed must be an integer"):
        d435.capture(view, D, seed=-1)
    with pytest.raises(SensorInputError, match="CameraParams"):
        d435.capture(view, {"exposure": 3}, seed=0)
    with pytest.raises(SensorInputError, match=r"shape \(B, 7\)"):
        d435.capture_float(view, torch.zeros(2, 3), 0, names=SearchSpace.named("paper7").names)
    with pytest.raises(SensorInputError, match="another sensor configuration"):
        Camera("ideal").capture(view, D, 0)


def test_same_seed_same_bytes_different_seed_different_noise(d435, scene_hdr):
    view = d435.prepare(scene_hdr)
    p = [D, D.replace(exposure=300, backlight_compensation=1)]
    a = d435.capture(view, p, seed=[5, 6]).images
    assert torch.equal(a, d435.capture(view, p, seed=[5, 6]).images)
    assert torch.equal(a[1:], d435.capture(view, p[1], seed=6).images)       # batch-independent
    b = d435.capture(view, p, seed=[7, 8]).images
    assert not torch.equal(a[0], b[0]) and not torch.equal(a[1], b[1])
    threads = torch.get_num_threads()
    try:
        torch.set_num_threads(1)
        one = d435.capture(view, p, seed=[5, 6]).images
    finally:
        torch.set_num_threads(threads)
    assert torch.equal(a, one)                                               # thread-independent
    assert torch.equal(a, Camera("d435").capture(scene_hdr, p, seed=[5, 6]).images)


def test_ideal_has_no_noise_and_presets_switch_stages(ideal, d435, scene_hdr):
    assert torch.equal(ideal.capture(scene_hdr, D, 1).images, ideal.capture(scene_hdr, D, 2).images)
    cfg = preset("ideal")
    assert not (cfg.optics.glare or cfg.optics.vignetting or cfg.pixel.shot_noise or cfg.pixel.read_noise)
    custom = Camera(preset("d435").replace(**{"pixel.read_noise": False, "pixel.shot_noise": False}))
    assert torch.equal(custom.capture(scene_hdr, D, 1).images, custom.capture(scene_hdr, D, 2).images)
    with pytest.raises(SensorInputError, match="unknown sensor constant"):
        preset("d435").replace(**{"pixel.iso": 3})


@pytest.mark.parametrize("text, expected", [
    ("optics.glare=false", ("optics.glare", False)), ("pixel.shot_noise=ON", ("pixel.shot_noise", True)),
    (" optics.halo_exponent = 8 ", ("optics.halo_exponent", 8.0)),
])
def test_a_command_line_sensor_change_parses_to_a_replace_key(text, expected):
    from glowsim.sensor.presets import parse_change

    assert parse_change(text) == expected
    key, value = parse_change(text)
    assert getattr(getattr(preset("d435").replace(**{key: value}), key.split(".")[0]), key.split(".")[1]) == value


@pytest.mark.parametrize("text, message", [
    ("optics.glare", "is not a sensor change"), ("glare=1", "is not a sensor change"),
    ("optics.halo_px=wide", "'wide' is not a number or true/false"), ("optics.halo_px=", "is not a sensor change"),
])
def test_a_malformed_sensor_change_says_how_to_write_it(text, message):
    from glowsim.sensor.presets import parse_change

    with pytest.raises(SensorInputError, match=message):
        parse_change(text)


def test_glare_spreads_the_lamp_into_the_dark(sat_radiance):
    hdr = np.zeros((64, 64, 3), np.float32)
    d = Camera("d435")
    hdr[28:36, 28:36] = 500 * sat_radiance(d)
    glare = d.capture(hdr, D, 0).images.double()
    no_glare = Camera(preset("d435").replace(**{"optics.glare": False})).capture(hdr, D, 0).images.double()
    ring = (0, slice(None), slice(2, 12), slice(2, 62))                    # far from the lamp
    assert glare[ring].median() > no_glare[ring].median() + 8


def test_float_path_equals_uint8_path(d435, scene_hdr):
    view = d435.prepare(scene_hdr)
    space = SearchSpace.named("paper9")
    params = space.from_unit(np.random.default_rng(1).random((4, space.dim)))
    x = torch.tensor(np.stack([p.vector() for p in params]))
    f = d435.capture_float(view, x, [1, 2, 3, 4])
    u = d435.capture(view, params, [1, 2, 3, 4]).images
    assert torch.equal((f * 255).round().to(torch.uint8), u)
    # off-grid values are rounded as CameraParams rounds them
    xs = torch.tensor(np.stack([p.vector(space.names) for p in params])) + 0.3
    fs = d435.capture_float(view, xs, [1, 2, 3, 4], names=space.names)
    snapped = [space.from_vector(r.numpy()) for r in xs]
    assert torch.equal((fs * 255).round().to(torch.uint8), d435.capture(view, snapped, [1, 2, 3, 4]).images)


def test_float_path_options_are_camera_params_over_the_whole_range():
    """Each option of the widest space over its whole range, at every half step (where rounding
    decides) and just beside it: the options the differentiable capture uses
    (``option_tensors_float`` of ``SearchSpace.unit_to_options``) are those ``from_unit`` gives
    (CameraParams' clamping and rounding), in float32 as in float64."""
    space = SearchSpace.named("paper9")
    base = D.replace(hue=7)
    for i, name in enumerate(space.names):
        o = option(name)
        half = o.lo + (np.arange((o.hi - o.lo) // o.step) + 0.5) * o.step
        x = np.concatenate([np.linspace(o.lo - 5.0, o.hi + 5.0, 2001), half,
                            np.nextafter(half, np.inf), np.nextafter(half, -np.inf)])
        u = np.tile(space.to_unit(base), (len(x), 1))
        u[:, i] = (x - space.lo[i]) / (space.hi[i] - space.lo[i])
        want = [[float(getattr(p, n)) for p in space.from_unit(u, base)] for n in OPTION_NAMES]
        for dtype in (torch.float32, torch.float64):
            got = option_tensors_float(space.unit_to_options(torch.tensor(u)), space.names, base,
                                       dtype)
            for n, values in zip(OPTION_NAMES, want):
                assert got[n].dtype == dtype and got[n].tolist() == values, (name, n, dtype)


@pytest.mark.parametrize("width,height", [(640, 480), (320, 240)])
def test_focal_length_rule_at_two_resolutions(width, height):
    """A render's meta gives fx for its own width: an HDR of that width takes fx as it is, one
    of another width (half, double) fx scaled by the widths' ratio; no fx, no focal length."""
    from glowsim.scene.views import D435_FOV_X_DEG, Intrinsics

    meta = {"intrinsics": Intrinsics(width, height, D435_FOV_X_DEG).to_dict()}
    fx = meta["intrinsics"]["fx"]
    assert focal_px_from_meta(meta, width) == fx                      # bit for bit
    assert focal_px_from_meta(meta, width // 2) == pytest.approx(fx / 2, rel=1e-15)
    assert focal_px_from_meta(meta, 2 * width) == pytest.approx(
        Intrinsics(2 * width, 2 * height, D435_FOV_X_DEG).fx, rel=1e-15)
    assert focal_px_from_meta({"intrinsics": {"width": width}}, width) is None
    assert focal_px_from_meta({}, width) is None and focal_px_from_meta(None, width) is None


def test_pipeline_stages_compose_to_run(d435, scene_hdr):
    view = d435.prepare(scene_hdr)
    params = [D.replace(backlight_compensation=1, sharpness=80), D]
    coef = pipeline.coefficients(option_tensors(params, view.phi), d435.config)
    z = d435.noise(view.phi, [3, 4], view.height)
    with torch.no_grad():
        x, _ = pipeline.front(view.phi, coef, z, d435.config)
        staged = pipeline.back(pipeline.backlight(x, coef, d435.config), coef, d435.config)
        assert torch.equal(staged, pipeline.run(view.phi, coef, z.clone(), d435.config, ip=True))


def test_auto_exposure_converges_exposure_first_then_gain(d435, sat_radiance):
    auto = D.replace(auto_exposure=True, gain=0)
    dim = d435.prepare(flat_field(32, 32, 0.002 * sat_radiance(d435)))
    p = d435.auto_converge(dim, auto, seed=0)
    assert p.exposure == d435.config.auto.max_exposure and p.gain > 0 and p.auto_exposure
    bright = d435.prepare(flat_field(32, 32, 4.0 * sat_radiance(d435)))
    q = d435.auto_converge(bright, D.replace(auto_exposure=True), seed=0)
    assert q.gain == 0 and q.exposure < D.exposure               # gain spent first going down
    mid = d435.prepare(flat_field(32, 32, 0.6 * sat_radiance(d435)))   # target at exposure ≈ 250
    r = d435.auto_converge(mid, auto, seed=0)
    assert r.gain == 0 and D.exposure < r.exposure < d435.config.auto.max_exposure
    assert d435.auto_converge(mid, r, seed=1, frames=1) == r     # a fixed point: converged
    cap = d435.capture(mid, auto, seed=0)
    assert cap.effective[0] == r
    assert d435.auto_converge(mid, auto, seed=0) == r                         # deterministic


def test_backlight_metering_ignores_the_lamp(d435, scene_hdr):
    view = d435.prepare(scene_hdr)
    plain = d435.auto_converge(view, D.replace(auto_exposure=True), seed=0)
    blc = d435.auto_converge(view, D.replace(auto_exposure=True, backlight_compensation=1), seed=0)
    assert blc.exposure * (1 + blc.gain / 16) > 1.5 * plain.exposure * (1 + plain.gain / 16)


def test_auto_white_balance_finds_the_illuminant(ideal, sat_radiance):
    # a grey scene under a 3200 K Planckian illuminant (its linear sRGB colour, green 1)
    tint = np.array([1.677, 0.867, 0.326], np.float32) / 0.867
    warm = np.ascontiguousarray(flat_field(16, 16, 0.1 * sat_radiance(ideal)) * tint)
    p = ideal.auto_converge(ideal.prepare(warm), D.replace(auto_white_balance=True), 0)
    assert abs(p.white_balance - 3200) <= 60
    img = ideal.capture(np.ascontiguousarray(warm), p, 0).images.double().mean((0, 2, 3))
    assert img.max() - img.min() < 12                       # rendered nearly neutral


def test_capture_float_gradients_are_finite_for_every_option(d435, scene_hdr):
    view = d435.prepare(scene_hdr)
    x = torch.tensor(D.replace(backlight_compensation=1).vector()[None], requires_grad=True)
    out = d435.capture_float(view, x, 3)
    (out ** 2).mean().backward()
    assert torch.isfinite(x.grad).all()
    nonzero = {n for n, g in zip(OPTION_NAMES, x.grad[0]) if g != 0}
    assert nonzero == set(OPTION_NAMES), set(OPTION_NAMES) - nonzero


def test_explicit_white_balance_gains_go_through_the_white_balance_stage(d435, scene_hdr):
    """`wb_gains` replace the white-balance option's gains as the auto white balance's do: the
    option's own gains give the option's image bit for bit, a larger red gain a redder one; a
    mistake is a one-line error."""
    from glowsim.sensor.isp import wb_gains

    view = d435.prepare(scene_hdr)
    p = D.replace(white_balance=5000)
    own = tuple(float(g) for g in wb_gains(torch.tensor([5000.0], dtype=torch.float64),
                                           d435.config.isp)[0])
    plain = d435.capture(view, p, 3).images
    assert torch.equal(d435.capture(view, p, 3, wb_gains=[own]).images, plain)
    assert torch.equal(d435.capture(view, p, 3, wb_gains=[None]).images, plain)
    red = d435.capture(view, p, 3, wb_gains=[(own[0] * 1.5, 1.0, own[2])]).images.double()
    rg = lambda im: float(im[0, 0].mean() / im[0, 1].mean())
    assert rg(red) > 1.1 * rg(plain.double())
    with pytest.raises(SensorInputError, match="2 settings but 1 white-balance gains"):
        d435.capture(view, [p, p], 3, wb_gains=[own])
    with pytest.raises(SensorInputError, match="auto white balance on"):
        d435.capture(view, p.replace(auto_white_balance=True), 3, wb_gains=[own])
    with pytest.raises(SensorInputError, match="three positive numbers"):
        d435.capture(view, p, 3, wb_gains=[(1.0, 0.0, 1.0)])
