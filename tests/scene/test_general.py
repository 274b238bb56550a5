"""The ``general`` family (the shipped weights' training distribution) and its rule for the
benchmark's condition (docs/perception.md, "The training distribution")."""
from __future__ import annotations

import math
import re
from collections import Counter
from pathlib import Path

import pytest

from glowsim.perception.data import DataConfig, lighting_counts, scene_seeds
from glowsim.scene.family import family_scene, family_scene_xml
from glowsim.scene.family_desc import Bitmap, Blend, Diffuse, FamilyScene, Room, RoughPlastic
from glowsim.scene.family_draw import (GENERAL_KINDS, SEVERE_CONTRAST, SEVERE_MAX_FRACTION,
                                       emitter_contrast, is_severe, luminance, table_irradiance)

N = 240

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def members() -> list[FamilyScene]:
    return [family_scene(s, "general") for s in range(N)]


def _textures(m) -> set[str]:
    if isinstance(m, Bitmap):
        return {m.texture}
    if isinstance(m, Blend):
        return _textures(m.first) | _textures(m.second)
    refl = getattr(m, "reflectance", None)
    return _textures(refl) if refl is not None else set()


def test_kinds_follow_their_probabilities(members):
    counts = Counter(m.lighting for m in members)
    assert set(counts) == {k for k, _ in GENERAL_KINDS}
    for kind, p in GENERAL_KINDS:   # 4 binomial standard deviations
        assert abs(counts[kind] - p * N) <= 4 * math.sqrt(N * p * (1 - p)) + 1, (kind, counts)


def test_severe_is_exactly_the_dark_room_with_a_lamp(members):
    for m in members:
        assert is_severe(m) == (m.lighting == "lamp_dark"), (m.seed, m.lighting, emitter_contrast(m))
        if m.lighting in ("room", "dim"):
            assert emitter_contrast(m) == 0.0 and m.lamp is None
        if m.lighting in ("lamp_lit", "window"):
            assert 0.0 < emitter_contrast(m) < SEVERE_CONTRAST


def test_never_the_benchmark_lamp_or_table(members):
    for m in members:
        xml = family_scene_xml(m.seed, "general")
        assert "lamp_housing" not in xml and "lamp_diffuser" not in xml
        if m.lamp is not None:    # a lamp never lies on the benchmark's kind of table: neither wood
            # (its earlier top) nor a near-black one (its top now, diffuse 0.05)
            assert "table_wood" not in _textures(m.table.material)
            assert luminance(m.table.material.reflectance) >= 0.1   # the benchmark's: 0.05
            assert m.lamp.mesh == "lamp_tube"
    windows = [m for m in members if m.lighting == "window"]
    assert windows and all(len(m.lights) == 1 and m.lights[0].shape_id == "window" for m in windows)
    assert all('id="window"' in family_scene_xml(m.seed, "general") for m in windows[:5])


def test_the_benchmark_scene_is_severe_by_the_rule():
    """The rule's number applied to the benchmark scene's own light (its lamp radiance, and its
    room light: the ceiling patch's radiance and geometry, read from the file): over the threshold
    (~140 as calibrated with the camera's haze) and several times a lamp in a lit room (at most
    ~30; docs/perception.md)."""
    import xml.etree.ElementTree as ET

    from glowsim.scene.family_desc import CeilingLight

    path = REPO / "scenes" / "tabletop_backlit.xml"
    root = ET.parse(path).getroot()
    defaults = {d.get("name"): d.get("value") for d in root.iter("default")}
    lamp = tuple(float(v) for v in defaults["lamp_radiance"].split(","))
    room = tuple(float(v) for v in defaults["ambient"].split(","))
    (ceiling,) = [s for s in root.iter("shape") if s.get("id") == "ceiling_light"]
    assert ceiling.find("emitter/rgb").get("value") == "$ambient"
    assert not [e for e in root.iter("emitter") if e.get("type") == "constant"]
    scale, move = ceiling.find("transform/scale"), ceiling.find("transform/translate")
    light = CeilingLight("ceiling_light", "ambient", 2 * float(scale.get("x")), 2 * float(scale.get("y")),
                         (0.0, 0.0, float(move.get("z"))), room)
    bench = FamilyScene(seed=0, variant="x", layout="x", room=Room(0.0, ()), lights=(light,),
                        table=None, objects=(), distractors=(), lamp=None)
    e = table_irradiance(bench)
    assert e == pytest.approx(luminance(room) * light.width * light.depth / light.origin[2] ** 2)
    assert math.pi * luminance(lamp) / e > SEVERE_CONTRAST
    assert math.pi * luminance(lamp) / e > 4 * 30.0          # a lamp in a lit room reaches ~30


@pytest.mark.parametrize("images,seed", [(4000, 4), (160, 7)])
def test_every_data_set_keeps_the_rule(images, seed):
    """A data set's scenes never hold more than SEVERE_MAX_FRACTION severe members, for any seed
    and size (redraws beyond the cap), and the cap changes nothing when it is not reached."""
    cfg = DataConfig(images=images, seed=seed, family_variant="general")
    seeds = scene_seeds(cfg)
    assert len(seeds) == cfg.scenes and len(set(seeds)) == len(seeds)
    severe = sum(is_severe(family_scene(s, "general")) for s in seeds)
    assert severe <= math.floor(SEVERE_MAX_FRACTION * cfg.scenes)
    train = scene_seeds(DataConfig(images=images, seed=seed, family_variant="train"))
    unchanged = sum(a == b for a, b in zip(seeds, train))
    assert unchanged >= cfg.scenes - severe - 3 * math.sqrt(cfg.scenes)


def test_a_cap_of_zero_redraws_every_severe_member():
    cfg = DataConfig(images=8 * 19, seed=1, views_per_scene=8, family_variant="general")
    assert math.floor(SEVERE_MAX_FRACTION * cfg.scenes) == 0
    assert not any(is_severe(family_scene(s, "general")) for s in scene_seeds(cfg))


def test_lighting_counts():
    recs = [{"lighting": "room", "emitter_contrast": 0.0}] * 3 + \
           [{"lighting": "lamp_dark", "emitter_contrast": 900.0}]
    c = lighting_counts(recs)
    assert c["images"] == {"lamp_dark": 1, "room": 3}
    assert c["severe_images"] == 1 and c["severe_fraction"] == 0.25


def test_other_variants_have_no_window_and_keep_their_lighting():
    for variant in ("train", "dim", "lamp", "ood"):
        m = family_scene(3, variant)
        assert m.lighting == variant
        assert all(light.shape_id != "window" for light in m.lights)
