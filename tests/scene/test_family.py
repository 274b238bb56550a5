"""The scene family generator (glowsim.scene.family, its description, layout and writer) and the
benchmark scene (scenes/tabletop_backlit.xml): determinism, the id convention, placement without
overlaps, and that the scenes load in Mitsuba and hold what they should."""
from __future__ import annotations

import copy
import dataclasses
import hashlib
import itertools
import pickle
import math
import subprocess
import sys

import numpy as np
import pytest

from glowsim.errors import UserError
from glowsim.paths import REPO_ROOT, SCENES_DIR
from glowsim.scene import family as fam
from glowsim.scene.classes import DEFAULT_CLASSES, parse_shape_id
from glowsim.scene import family_desc as fd
from glowsim.scene.family_draw import draw_family_scene
from glowsim.scene.family_xml import family_xml

BENCH = SCENES_DIR / "tabletop_backlit.xml"
VARIANTS = ("train", "ood", "dim", "lamp", "general")


# ------------------------------------------------------------------------------------ helpers
def _load(path):
    from glowsim.scene.load import load_scene

    return load_scene(path)


def _world_hulls(scene, skip=("table", "floor", "ceiling_light")):
    """Convex footprints (xy) of every mesh on the table of a loaded Mitsuba scene, by shape id
    (the table, the floor and the room's ceiling light left out)."""
    out = {}
    for shape in scene.shapes():
        if shape.id() in skip or not shape.is_mesh():
            continue
        v = np.array(shape.vertex_positions_buffer(), dtype=np.float64).reshape(-1, 3)
        out[shape.id()] = (fam.convex_hull_2d(v[:, :2]), v)
    return out


def _gap(a, b):
    """Largest separation of two convex polygons along their edge normals (< 0: they overlap)."""
    best = -math.inf
    for poly in (a, b):
        e = np.roll(poly, -1, axis=0) - poly
        n = np.stack([e[:, 1], -e[:, 0]], axis=1)
        n = n / np.linalg.norm(n, axis=1, keepdims=True)
        pa, pb = a @ n.T, b @ n.T
        best = max(best, float(np.max(np.maximum(pb.min(0) - pa.max(0), pa.min(0) - pb.max(0)))))
    return best


# -------------------------------------------------------------------------------- geometry
def test_convex_overlap_and_hull():
    sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
    hull = fam.convex_hull_2d(np.vstack([sq, [[0.5, 0.5], [0.2, 0.7]]]))
    assert len(hull) == 4 and math.isclose(fam.polygon_area(hull), 1.0)
    assert fam.convex_overlap(sq, sq + [0.5, 0.5])
    assert not fam.convex_overlap(sq, sq + [1.01, 0])
    assert fam.convex_overlap(sq, sq + [1.01, 0], margin=0.02)   # closer than the margin
    moved = fam.place_hull(sq, 2.0, 0.0, 90.0)
    assert np.allclose(moved.min(0), [1.0, 0.0]) and np.allclose(moved.max(0), [2.0, 1.0])


# ----------------------------------------------------------------------------- determinism
def _fresh_xml(seed, variant="train"):
    """The XML of a member computed anew (the per-seed cache emptied first)."""
    fam._build_cached.cache_clear()
    return fam.family_scene_xml(seed, variant)


#: sha256 of the XML of members 0-9 of each variant, joined. The draw order is the random stream,
#: so these change whenever a draw moves (or a shipped mesh's footprint does): that changes every
#: data set made from the family, so it must be meant.
PINNED = {"train": "9c342fa4c4885a7cfa4ff5a736057ef29792357e840bd7e74ccfa49ca9fc0a8e",
          "ood": "3777739e2a9beae3b9aba6f81a34341e40a45a94432146dccd65df63e446d254",
          "dim": "140182fe0dd8c8b83e820cd0226687d91d57436579511b34203da673b2ceccdd",
          "lamp": "bef0102d28c67140ea80db9b34fd2c321890e3acb8158369fa52b0c4816c9da7",
          "general": "1cdd1ea63a6dccd79edc5a58a5c7903e4173b565d5df47d45ab3705a9cd59a76"}


@pytest.mark.parametrize("variant", VARIANTS)
def test_pinned_members(variant):
    text = "".join(_fresh_xml(s, variant) for s in range(10))
    assert hashlib.sha256(text.encode()).hexdigest() == PINNED[variant]


def test_variants_have_their_own_seed_salt():
    from glowsim.rng import FAMILY_VARIANT_SALTS

    assert VARIANTS == fam.VARIANTS == tuple(FAMILY_VARIANT_SALTS)
    assert len(set(FAMILY_VARIANT_SALTS.values())) == len(VARIANTS)


@pytest.mark.parametrize("variant", VARIANTS)
def test_same_seed_same_bytes(tmp_path, variant):
    a = _fresh_xml(7, variant)
    b = _fresh_xml(7, variant)
    assert a == b and a is not b
    p1 = fam.write_family_scene(7, tmp_path / "a.xml", variant)
    p2 = fam.write_family_scene(7, tmp_path / "b.xml", variant)
    assert p1.read_bytes() == p2.read_bytes() == a.encode()


def test_same_bytes_in_a_fresh_process():
    code = ("import hashlib; from glowsim.scene.family import family_scene_xml as f; "
            "print(hashlib.sha256((f(11) + f(3, 'ood')).encode()).hexdigest())")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=REPO_ROOT, timeout=120, check=True).stdout.strip()
    here = hashlib.sha256((fam.family_scene_xml(11) + fam.family_scene_xml(3, "ood")).encode())
    assert out == here.hexdigest()


def test_no_global_random_state():
    np.random.seed(1)
    before = np.random.get_state()[1].copy()
    x1 = fam.family_scene_xml(5)
    after = np.random.get_state()[1]
    assert np.array_equal(before, after), "the generator must not touch numpy's global state"
    np.random.seed(999)
    assert fam.family_scene_xml(5) == x1


@pytest.mark.parametrize("variant", VARIANTS)
def test_different_seeds_differ(variant):
    xmls = [fam.family_scene_xml(s, variant) for s in range(12)]
    assert len(set(xmls)) == len(xmls)
    layouts = {tuple((p.shape_id, p.x, p.y) for p in fam.family_layout(s, variant)) for s in range(12)}
    assert len(layouts) == 12


def test_write_family(tmp_path):
    paths = fam.write_family(tmp_path / "fam", 3, seed0=4, variant="ood")
    assert [p.name for p in paths] == [fam.family_filename(s, "ood") for s in (4, 5, 6)]
    assert paths[1].read_text(encoding="utf-8") == fam.family_scene_xml(5, "ood")


def test_variants_differ():
    assert fam.family_scene_xml(0, "train") != fam.family_scene_xml(0, "ood")


def test_bad_arguments():
    with pytest.raises(UserError):
        fam.family_scene_xml(0, "nonsense")
    with pytest.raises(UserError):
        fam.family_scene_xml(-1)
    with pytest.raises(UserError):
        fam.list_family(-2)


# ------------------------------------------------------------------ description and writer
def _leaves(obj):
    """Every leaf value of a description (dataclasses and tuples walked)."""
    if dataclasses.is_dataclass(obj):
        for f in dataclasses.fields(obj):
            yield from _leaves(getattr(obj, f.name))
    elif isinstance(obj, tuple):
        for x in obj:
            yield from _leaves(x)
    else:
        yield obj


@pytest.mark.parametrize("variant", VARIANTS)
def test_description_is_plain_data(variant):
    for seed in range(6):
        scene = fam.family_scene(seed, variant)
        kinds = {type(v) for v in _leaves(scene)}
        assert kinds <= {str, int, float, type(None)}, kinds     # no arrays, no numpy scalars
        hash(scene)
        fam._build_cached.cache_clear()
        again, _ = draw_family_scene(seed, variant)               # an independent draw
        assert again == scene and again is not scene
        assert scene.member == fam.family_member(seed, variant)
        assert (scene.lamp is not None) == (variant == "lamp")
        assert bool(scene.room.walls) == (variant == "ood")


@pytest.mark.parametrize("variant", VARIANTS)
def test_writer_is_a_pure_function_of_the_description(variant):
    for seed in range(6):
        scene = fam.family_scene(seed, variant)
        xml = fam.family_scene_xml(seed, variant)
        for other in (copy.deepcopy(scene), pickle.loads(pickle.dumps(scene))):
            assert other == scene and other is not scene
            assert family_xml(other) == xml


def test_writer_follows_an_edited_description():
    scene = fam.family_scene(0, "train")
    obj = scene.objects[0]
    moved = dataclasses.replace(obj, pose=dataclasses.replace(obj.pose, x=0.0123, yaw_deg=45.0))
    edited = dataclasses.replace(scene, objects=(moved,) + scene.objects[1:])
    a, b = family_xml(scene).splitlines(), family_xml(edited).splitlines()
    changed = [(x, y) for x, y in zip(a, b) if x != y]
    assert len(a) == len(b) and len(changed) == 2
    assert changed[0][1].strip() == '<rotate z="1" angle="45.00"/>'
    assert changed[1][1].strip().startswith('<translate x="0.0123" ')
    assert family_xml(scene) == fam.family_scene_xml(0, "train")   # the original is untouched


def test_a_hand_written_description_loads(tmp_path):
    """The writer alone, on a description no generator drew: every kind of material, a wall, a
    lamp; Mitsuba places the meshes where the poses say."""
    cup_pose = fd.Pose(-0.12, 0.08, 20.0, 1.1)
    scene = fd.FamilyScene(
        seed=0, variant="train", layout="spread",
        room=fd.Room(0.2, (fd.Wall("wall_1", 0.75, 0.0, (0.5, 0.2, 0.2)),)),
        lights=(fd.CeilingLight("ceiling_light", "ceiling_radiance", 0.6, 0.4, (0.1, 0.0, 1.4),
                                (50.0, 45.0, 40.0)),),
        table=fd.Table((0.6, 0.4), fd.Diffuse(fd.Checkerboard((0.1,) * 3, (0.8,) * 3, 6))),
        objects=(fd.SceneObject("cup__1", "cup", "cup", cup_pose, fd.Plastic(fd.Bitmap("cup"))),
                 fd.SceneObject("scissors__1", "scissors", "scissors",
                                fd.Pose(0.08, -0.02, 30.0, 1.0),
                                fd.Blend(fd.Mask("scissors_material"), fd.Conductor("Al", 0.1),
                                         fd.RoughPlastic((0.6, 0.1, 0.1), 0.3)))),
        distractors=(fd.Distractor("distractor_plate_1", "plate", fd.Pose(0.15, 0.14, 0.0, 1.0),
                                   fd.Blend(0.3,
                                            fd.Diffuse(fd.Bitmap("table_wood", (2.0, 2.0, 0.1, 0.2))),
                                            fd.Diffuse((0.5,) * 3))),),
        lamp=fd.Lamp("lamp", "lamp_tube", fd.Pose(0.0, -0.25, 0.0, 1.0), (200.0, 180.0, 150.0)))
    path = tmp_path / "hand.xml"
    path.write_text(family_xml(scene), encoding="utf-8")
    loaded = _load(path)
    assert not loaded.warnings
    assert [o.shape_id for o in loaded.objects] == ["cup__1", "scissors__1"]
    assert {"table", "wall_1", "distractor_plate_1", "lamp"} <= set(loaded.scenery)
    assert loaded.spec.defaults["lamp_radiance"] == "200.0000, 180.0000, 150.0000"
    assert loaded.spec.defaults["ambient"] == "0.20000"
    emitters = {s.id() for s in loaded.scene.shapes() if s.is_emitter()}
    assert emitters == {"ceiling_light", "lamp"}
    hull, _ = _world_hulls(loaded.scene)["cup__1"]
    want = fam.place_hull(fam.mesh_footprint("cup").hull, cup_pose.x, cup_pose.y,
                          cup_pose.yaw_deg, cup_pose.scale)
    assert np.allclose(hull.min(0), want.min(0), atol=2e-4)
    assert np.allclose(hull.max(0), want.max(0), atol=2e-4)


# ------------------------------------------------------------------------------- contents
@pytest.mark.parametrize("variant", VARIANTS)
def test_members_follow_the_convention(variant):
    members = fam.list_family(40, seed0=0, variant=variant)
    assert [m.seed for m in members] == list(range(40))
    n_classes, dup = set(), False
    for m in members:
        assert str(m).startswith(f"{variant} seed {m.seed}:")
        for sid in m.shape_ids:
            info = parse_shape_id(sid)
            assert info.category in DEFAULT_CLASSES and info.warning is None, sid
        for sid in m.distractors:
            info = parse_shape_id(sid)
            assert info.category is None and info.warning is None, sid
        assert 3 <= len(m.classes) <= 8
        dup |= len(m.classes) < len(m.shape_ids)
        n_classes.add(len(m.classes))
        if variant == "train":
            assert len(m.distractors) <= 3
            xml = fam.family_scene_xml(m.seed, variant)
            assert "lamp_tube" not in xml and 'id="lamp"' not in xml
    assert dup, "some members should hold two instances of a class (cup__2)"
    assert len(n_classes) >= 4, "the number of classes per member should vary"


@pytest.mark.parametrize("variant", VARIANTS)
def test_no_overlapping_footprints(variant):
    for seed in range(40):
        placed = fam.family_layout(seed, variant)
        for a, b in itertools.combinations(placed, 2):
            assert not fam.convex_overlap(a.hull, b.hull), (variant, seed, a.shape_id, b.shape_id)


@pytest.mark.parametrize("variant,seed", [("train", 0), ("train", 1), ("ood", 0), ("ood", 2), ("dim", 0),
                                          ("lamp", 0), ("lamp", 5)])
def test_member_loads_in_mitsuba(tmp_path, variant, seed):
    path = fam.write_family_scene(seed, tmp_path / f"{variant}_{seed}.xml", variant)
    member = fam.family_member(seed, variant)
    loaded = _load(path)
    assert not loaded.warnings
    assert sorted(o.shape_id for o in loaded.objects) == sorted(member.shape_ids)
    assert "table" in loaded.scenery and set(member.distractors) <= set(loaded.scenery)
    assert any("ceiling_light" in e for e in loaded.emitters)
    assert {"ambient", "ceiling_radiance"} <= set(loaded.spec.defaults)
    # the footprints Mitsuba builds from the XML are the ones the layout checked
    hulls = _world_hulls(loaded.scene, skip=("table", "floor", "ceiling_light",
                                             "ceiling_light_2", "wall_1", "wall_2", "wall_3"))
    for p in fam.family_layout(seed, variant):
        h, v = hulls[p.shape_id]
        assert abs(v[:, 2].min()) < 1e-4, "objects rest on the table"
        assert np.allclose(h.min(0), p.hull.min(0), atol=2e-4)
        assert np.allclose(h.max(0), p.hull.max(0), atol=2e-4)
    for (a, (ha, _)), (b, (hb, _)) in itertools.combinations(hulls.items(), 2):
        assert _gap(ha, hb) > 0, (a, b)


# -------------------------------------------------------------------------- benchmark scene
@pytest.fixture(scope="module")
def bench():
    return _load(BENCH)


def _grey(value: str) -> float:
    """A scene radiance default (a grey value or an 'r, g, b' colour) as its mean."""
    return float(np.mean([float(v) for v in value.split(",")]))


def test_benchmark_has_each_class_once(bench):
    cats = sorted(o.category for o in bench.objects)
    assert cats == sorted(DEFAULT_CLASSES)
    assert not bench.warnings
    assert {"table", "lamp", "lamp_housing", "wooden_block", "marker_card"} <= set(bench.scenery)


def test_benchmark_lamp_is_an_emitter(bench):
    lamp = [s for s in bench.scene.shapes() if s.id() == "lamp"]
    assert len(lamp) == 1 and lamp[0].emitter() is not None
    d = bench.spec.defaults
    assert {"lamp_radiance", "ambient"} <= set(d)
    # the room's light is the ceiling patch over the table (the lamp's light returned by the
    # room), facing down; the lamp outshines it by a wide margin in radiance (74x as calibrated
    # with the camera's haze, docs/sensor-model.md; the severe rule's own number, in irradiance
    # at the table, ~140: tests/scene/test_general.py)
    ceiling = [s for s in bench.scene.shapes() if s.id() == "ceiling_light"]
    assert len(ceiling) == 1 and ceiling[0].emitter() is not None
    assert ceiling[0].bbox().min.z > 1.5
    assert _grey(d["lamp_radiance"]) >= 50 * _grey(d["ambient"])
    assert not bench.spec.has_integrator


def test_benchmark_layout(bench):
    hulls = _world_hulls(bench.scene)
    for (a, (ha, _)), (b, (hb, _)) in itertools.combinations(hulls.items(), 2):
        if {a, b} == {"lamp", "lamp_housing"}:
            continue                           # the diffuser sits on the housing, by design
        assert _gap(ha, hb) > 0.002, f"{a} and {b} touch or interpenetrate"
    for sid, (_, v) in hulls.items():
        if sid != "lamp":
            assert abs(v[:, 2].min()) < 1e-4, f"{sid} does not rest on the table"
    objects = [o.shape_id for o in bench.objects]
    gaps = sorted((_gap(hulls[s][0], hulls["lamp_housing"][0]), s) for s in objects)
    assert {gaps[0][1], gaps[1][1]} == {"apple", "mouse"}, "apple and mouse lie next to the lamp"
    assert gaps[1][0] < 0.02


def test_benchmark_lamp_in_view(bench):
    from glowsim.scene.views import D435_FOV_X_DEG, sample_views

    v = _world_hulls(bench.scene)["lamp"][1]
    pts = np.hstack([v, np.ones((len(v), 1))])
    tx = math.tan(math.radians(D435_FOV_X_DEG) / 2)
    ty = tx * 480 / 640
    seen = 0
    poses = sample_views(100, seed=0)
    for pose in poses:
        c = (np.linalg.inv(pose.look_at_matrix()) @ pts.T).T
        inside = (c[:, 2] > 0) & (np.abs(c[:, 0]) < tx * c[:, 2]) & (np.abs(c[:, 1]) < ty * c[:, 2])
        seen += inside.mean() > 0.3
    assert seen >= 0.8 * len(poses)


def test_benchmark_lamp_outshines_objects(bench):
    """A tiny render from above: the lamp is orders of magnitude brighter than the clutter."""
    import mitsuba as mi

    sensor = mi.load_dict({
        "type": "perspective", "fov": 55.0,
        "to_world": mi.ScalarTransform4f().look_at(origin=[0.2, 0.05, 0.35], target=[0, 0, 0], up=[0, 0, 1]),
        "film": {"type": "hdrfilm", "width": 48, "height": 36, "rfilter": {"type": "box"},
                 "component_format": "float32"},
        "sampler": {"type": "independent", "sample_count": 4}})
    img = np.array(mi.render(bench.scene, sensor=sensor, spp=4,
                             integrator=mi.load_dict({"type": "path", "max_depth": 4}))).mean(-1)
    lamp = _grey(bench.spec.defaults["lamp_radiance"])
    assert img.max() > 0.3 * lamp
    assert np.median(img) < 1e-2 * lamp


# ------------------------------------------------------------------------------ the docs example
def test_worked_example_in_the_docs_loads(tmp_path):
    import re

    text = (REPO_ROOT / "docs" / "scene-authoring.md").read_text(encoding="utf-8")
    xml = re.search(r"```xml\n(.*?)```", text, re.S).group(1)
    path = tmp_path / "my.xml"
    path.write_text(xml, encoding="utf-8")
    loaded = _load(path)
    assert sorted(o.shape_id for o in loaded.objects) == ["apple__1", "apple__2", "cup", "fork"]
    assert not loaded.warnings
    hulls = _world_hulls(loaded.scene, skip=("table", "ceiling_light"))
    for (a, (ha, _)), (b, (hb, _)) in itertools.combinations(hulls.items(), 2):
        assert _gap(ha, hb) > 0, (a, b)


def test_dim_variant_is_the_training_family_in_dim_rooms():
    import re

    def irradiance_proxy(seed, variant):
        xml = fam.family_scene_xml(seed, variant)
        amb = float(re.search(r'name="ambient" value="([0-9.e+-]+)"', xml).group(1))
        return amb

    train = [irradiance_proxy(s, "train") for s in range(12)]
    dim = [irradiance_proxy(s, "dim") for s in range(12)]
    # ambient is a fixed fraction (0.03-0.15)/pi of the light's irradiance, so it follows the range
    assert max(dim) <= fam.DIM_IRRADIANCE[1] * 0.15 / np.pi + 1e-6
    assert min(train) >= fam.ROOM_IRRADIANCE[0] * 0.03 / np.pi - 1e-6
    assert np.median(dim) < np.median(train) / 5
    # no ood-only features: no walls, one colour-temperature (not saturated) light
    def black_body_like(rgb):
        # a black body of 2700-6500 K is white to orange: red >= green >= blue, and blue at least
        # a third of red (2700 K: 0.34); the ood lights are of any hue, 60-95 % saturated
        r, g, b = rgb
        return r >= g >= b and b >= 0.3 * r

    def lights(seed, variant):
        xml = fam.family_scene_xml(seed, variant)
        return xml, [[float(v) for v in m.split(",")]
                     for m in re.findall(r'name="ceiling_radiance(?:_\d)?" value="([^"]+)"', xml)]

    for seed in range(12):
        xml, rgbs = lights(seed, "dim")
        assert "wall_1" not in xml and len(rgbs) == 1
        assert black_body_like(rgbs[0]), (seed, rgbs)
    # the check tells the two kinds of light apart
    assert sum(not all(black_body_like(c) for c in lights(s, "ood")[1]) for s in range(12)) >= 8


def test_lamp_variant_puts_a_bright_lamp_among_the_clutter(tmp_path):
    import re

    lit, in_reach = [], 0
    for seed in range(30):
        xml = fam.family_scene_xml(seed, "lamp")
        member = fam.family_member(seed, "lamp")
        assert "lamp" not in member.distractors and "lamp" not in member.shape_ids
        assert parse_shape_id("lamp").category is None          # scenery: never a ground-truth box
        lamp = [p for p in fam.family_layout(seed, "lamp") if p.shape_id == "lamp"]
        assert len(lamp) == 1 and lamp[0].mesh == "lamp_tube"
        in_reach += math.hypot(lamp[0].x, lamp[0].y) < 0.3    # where the views look
        rgb = [float(v) for v in re.search(r'name="lamp_radiance" value="([^"]+)"', xml).group(1).split(",")]
        lit.append(0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2])
        amb = float(re.search(r'name="ambient" value="([0-9.e+-]+)"', xml).group(1))
        assert amb <= fam.LAMP_ROOM_IRRADIANCE[1] * 0.15 / np.pi + 1e-6
    lo, hi = fam.LAMP_RADIANCE
    assert lo * 0.9 < min(lit) and max(lit) < hi * 1.1 and max(lit) / min(lit) > 3
    assert in_reach >= 25
    # the objects and their order are not those of the train member with the same seed: the variant
    # draws from its own stream, and the train family is unchanged by it
    assert fam.family_scene_xml(4, "train") != fam.family_scene_xml(4, "lamp")
    assert 'id="lamp"' not in fam.family_scene_xml(4, "train")
    # the lamp is an emitter when loaded
    loaded = _load(fam.write_family_scene(2, tmp_path / "lamp_2.xml", "lamp"))
    emitters = {s.id() for s in loaded.scene.shapes() if s.is_emitter()}
    assert "lamp" in emitters
