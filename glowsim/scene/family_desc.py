"""The description of a scene family member: plain frozen data, apart from the renderer.

``glowsim.scene.family_draw`` draws a ``FamilyScene`` from a member's seeded generator and
``glowsim.scene.family_xml`` writes it as Mitsuba XML, so the random stream decides only what is in
the scene and the writer only how it is spelt. Every field is a str, an int, a float, None, a
tuple or another of these dataclasses (no arrays), so two descriptions compare, hash and pickle as
values. Units: metres, degrees for yaw, renderer radiance units for light.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Union

#: A linear RGB triple (reflectance, or radiance for an emitter).
Colour = tuple[float, float, float]


# ------------------------------------------------------------------------------------- materials
@dataclass(frozen=True)
class Bitmap:
    """The shipped ``textures/<texture>.png``, optionally tiled: ``to_uv`` = (scale u, scale v,
    offset u, offset v)."""

    texture: str
    to_uv: tuple[float, float, float, float] | None = None


@dataclass(frozen=True)
class Checkerboard:
    """Two colours in a checkerboard of ``repeats`` × ``repeats`` cells over the uv square."""

    color0: Colour
    color1: Colour
    repeats: int


@dataclass(frozen=True)
class Mask:
    """A texture used as a blend weight, read raw (not sRGB) with nearest filtering: 0 picks a
    blend's ``first``, 1 its ``second``."""

    texture: str


Reflectance = Union[Colour, Bitmap, Checkerboard]


@dataclass(frozen=True)
class Diffuse:
    reflectance: Reflectance


@dataclass(frozen=True)
class Plastic:
    """Smooth plastic (a glaze)."""

    reflectance: Reflectance


@dataclass(frozen=True)
class RoughPlastic:
    reflectance: Reflectance
    alpha: float                      # GGX roughness


@dataclass(frozen=True)
class Conductor:
    material: str                     # Mitsuba's name of the metal: "Al", "Cr", "Ag"
    alpha: float                      # GGX roughness


@dataclass(frozen=True)
class Blend:
    """``weight`` 0 gives ``first``, 1 gives ``second``."""

    weight: Union[float, Mask]
    first: "Material"
    second: "Material"


Material = Union[Diffuse, Plastic, RoughPlastic, Conductor, Blend]


# ----------------------------------------------------------------------------------------- scene
@dataclass(frozen=True)
class Pose:
    """Where a mesh lies on the table: scaled by ``scale``, turned by ``yaw_deg`` about z, then
    moved to (x, y) (its base stays on z = 0)."""

    x: float
    y: float
    yaw_deg: float
    scale: float


@dataclass(frozen=True)
class SceneObject:
    """An object to detect: shape id (``cup__2``), class, mesh, pose and material."""

    shape_id: str
    category: str
    mesh: str
    pose: Pose
    material: Material


@dataclass(frozen=True)
class Distractor:
    """Scenery among the objects (a plate, a block, a card): never a ground-truth box."""

    shape_id: str
    mesh: str
    pose: Pose
    material: Material


@dataclass(frozen=True)
class Lamp:
    """A tube lamp lying among the clutter: a diffuse white mesh that emits ``radiance``."""

    shape_id: str
    mesh: str
    pose: Pose
    radiance: Colour


@dataclass(frozen=True)
class CeilingLight:
    """A rectangular area light of ``width`` × ``depth`` at ``origin``, facing the table centre;
    its radiance is the scene parameter ``radiance_name``."""

    shape_id: str
    radiance_name: str
    width: float
    depth: float
    origin: tuple[float, float, float]
    radiance: Colour


@dataclass(frozen=True)
class Wall:
    """A coloured wall standing at (x, y), facing the table centre."""

    shape_id: str
    x: float
    y: float
    colour: Colour


@dataclass(frozen=True)
class Room:
    """What surrounds the table: a constant ambient light (grey radiance ``ambient``) and walls
    (the floor is the same in every member)."""

    ambient: float
    walls: tuple[Wall, ...]


@dataclass(frozen=True)
class Table:
    """The table top: a rectangle of half-size ``half`` centred on the origin."""

    half: tuple[float, float]
    material: Material


@dataclass(frozen=True)
class FamilyMember:
    """What a family member holds: its seed and variant, the objects placed (shape ids, in the
    order they appear in the XML) and the distractors."""

    seed: int
    variant: str
    shape_ids: tuple[str, ...]
    distractors: tuple[str, ...]
    layout: str

    @property
    def classes(self) -> tuple[str, ...]:
        return tuple(sorted({sid.partition("__")[0] for sid in self.shape_ids}))

    @property
    def description(self) -> str:
        extra = f"; distractors: {', '.join(self.distractors)}" if self.distractors else ""
        return (f"{self.variant} seed {self.seed}: {len(self.shape_ids)} objects "
                f"({', '.join(self.shape_ids)}){extra}; layout {self.layout}")

    def __str__(self) -> str:
        return self.description


@dataclass(frozen=True)
class FamilyScene:
    """A whole family member. ``objects``, ``distractors`` and ``lamp`` are in XML order (the
    objects by class, then the distractors, then the lamp); ``layout`` names the layout style."""

    seed: int
    variant: str
    layout: str
    room: Room
    lights: tuple[CeilingLight, ...]
    table: Table
    objects: tuple[SceneObject, ...]
    distractors: tuple[Distractor, ...]
    lamp: Lamp | None
    #: The kind of lighting (the ``general`` variant's GENERAL_KINDS; else the variant's name).
    lighting: str = ""

    @property
    def member(self) -> FamilyMember:
        return FamilyMember(seed=self.seed, variant=self.variant,
                            shape_ids=tuple(o.shape_id for o in self.objects),
                            distractors=tuple(d.shape_id for d in self.distractors),
                            layout=self.layout)
