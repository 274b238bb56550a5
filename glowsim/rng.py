"""Deterministic seeds and random generators.

Every random draw in glowsim comes from a generator made here and passed down explicitly; no code
uses numpy's or torch's global state, except that torch's module constructors draw a model's
initial weights from torch's global generator, which training seeds through
``seed_torch_global``. A protocol has one root seed; each consumer derives its own seed from the
root and a *path* of names and integers that says what it is for::

    seed = derive_seed(protocol.root_seed, "view", 3, "strategy", "nf_grad", "eval", 17)
    rng = generator(seed)

The derivation is a SHA-256 hash of a canonical encoding of ``(root, *path)``, so it is the same on
every machine, Python version and process (Python's ``hash()`` is salted per process and is never
used). Each element is encoded with its type, so ``("view", 3)`` and ``("view", "3")`` differ, and
adding an element to a path gives an unrelated seed.

A few streams predate ``derive_seed``: the view poses, the renderer's sampler seeds, the camera's
auto-exposure preview frames, the scene family and the procedural textures. Every shipped output
depends on them (renders and their cache keys, the data sets the shipped weights were trained on,
the ci golden, the texture hashes in ``assets/manifest.json``), so they keep their numpy
``SeedSequence`` encodings; their salts and seeds are named below, with one helper each, so that
no other module makes a seed or a generator of its own (``tests/strategies/test_rng.py`` checks the
package for that). New consumers use ``derive_seed``.
"""
from __future__ import annotations

import hashlib
import operator
from typing import TYPE_CHECKING, Union

import numpy as np

if TYPE_CHECKING:
    import torch

PathItem = Union[str, int]

#: Derived seeds lie in [0, 2**63): valid for numpy, torch.manual_seed and Mitsuba alike.
SEED_BITS = 63
_DOMAIN = b"glowsim.rng.derive_seed/v1"


def _check_int(value: object, what: str) -> int:
    if isinstance(value, bool):
        raise TypeError(f"{what} must be an int or a str, got a bool ({value!r})")
    try:
        return operator.index(value)  # int, numpy integers
    except TypeError:
        raise TypeError(f"{what} must be an int or a str, got {type(value).__name__} "
                        f"({value!r})") from None


def _encode(item: PathItem, position: int) -> bytes:
    if isinstance(item, str):
        data = item.encode("utf-8")
        return b"s" + len(data).to_bytes(8, "big") + data
    value = _check_int(item, f"seed path element {position}")
    data = str(value).encode("ascii")
    return b"i" + len(data).to_bytes(8, "big") + data


def derive_seed(root: int, *path: PathItem) -> int:
    """The seed for ``path`` under ``root``: an int in [0, 2**63), stable across runs and machines.

    ``root`` is a non-negative int (a protocol's ``root_seed``); ``path`` is any sequence of str and
    int (numpy integers are accepted; bools and floats are refused, since their meaning as a seed
    path is ambiguous). ``derive_seed(root)`` with an empty path is itself a hash of the root, not
    the root.
    """
    root = _check_int(root, "root seed")
    if root < 0:
        raise ValueError(f"root seed must be >= 0, got {root}")
    digest = hashlib.sha256()
    digest.update(_DOMAIN)
    digest.update(_encode(root, 0))
    for position, item in enumerate(path, start=1):
        digest.update(_encode(item, position))
    return int.from_bytes(digest.digest()[:8], "big") >> (64 - SEED_BITS)


def generator(seed: int) -> np.random.Generator:
    """A numpy Generator (PCG64) for ``seed``; the same seed always gives the same stream."""
    seed = _check_int(seed, "seed")
    if seed < 0:
        raise ValueError(f"seed must be >= 0, got {seed}")
    return np.random.Generator(np.random.PCG64(seed))


def derive_generator(root: int, *path: PathItem) -> np.random.Generator:
    """Shorthand for ``generator(derive_seed(root, *path))``."""
    return generator(derive_seed(root, *path))


def torch_generator(seed: int, device: "str | torch.device" = "cpu") -> "torch.Generator":
    """A ``torch.Generator`` on ``device`` seeded with ``seed`` (torch is imported lazily)."""
    import torch

    seed = _check_int(seed, "seed")
    gen = torch.Generator(device=device)
    gen.manual_seed(seed)
    return gen


# --------------------------------------------------------------------------------- older streams
#: Salt of the view-pose sampler: pose ``i`` of ``glowsim.scene.views.sample_views(n, seed)`` draws
#: from ``SeedSequence([seed, i, VIEW_POSE_SALT])``, so a pose does not depend on ``n``.
VIEW_POSE_SALT = 0x5EE
#: Salt of the renderer's per-view sampler seed (``glowsim.scene.render.view_seed``).
RENDER_SALT = 0x12E
#: Salt of the auto-exposure preview frames (``glowsim.sensor.auto.frame_seed``); it sits between
#: the capture seed and the frame index.
AUTO_FRAME_SALT = 0xAE
#: The scene family's variants (``glowsim.scene.family``): member ``seed`` of variant ``v`` draws
#: from ``SeedSequence([seed, FAMILY_VARIANT_SALTS[v]])``, so each variant has its own stream and a
#: new variant leaves the others' members as they are. A new variant needs a new salt here.
FAMILY_VARIANT_SALTS: dict[str, int] = {"train": 0, "ood": 1, "dim": 2, "lamp": 3, "general": 4}
#: Seeds of the procedural textures' random layers (``glowsim.scene.textures``, written by
#: ``glowsim assets build``), by (texture, layer): each layer has a stream of its own.
TEXTURE_SEEDS: dict[tuple[str, str], int] = {
    ("apple", "streak"): 11, ("apple", "blush"): 12, ("apple", "fine"): 13,
    ("apple", "lenticels"): 14,
    ("banana", "streak"): 21, ("banana", "mottle"): 22, ("banana", "flecks"): 23,
    ("book_cover", "paper"): 31, ("book_cover", "print"): 32, ("book_cover", "page_lines"): 33,
    ("cup", "speck"): 41,
    ("table_wood", "warp"): 51, ("table_wood", "fibre"): 52,
    ("marker_card", "grain"): 61, ("marker_card", "bits"): 62,
}


def _entropy(*values: object) -> list[int]:
    out = []
    for position, value in enumerate(values):
        value = _check_int(value, f"seed element {position}")
        if value < 0:
            raise ValueError(f"seed element {position} must be >= 0, got {value}")
        out.append(value)
    return out


def view_pose_generator(seed: int, index: int) -> np.random.Generator:
    """The generator of view pose ``index`` of a view set sampled with ``seed``."""
    return np.random.default_rng(np.random.SeedSequence(_entropy(seed, index, VIEW_POSE_SALT)))


def render_sampler_seed(seed: int, index: int) -> int:
    """Mitsuba's sampler seed for view ``index`` of a render with run seed ``seed``, in [0, 2**31)
    (Mitsuba's ``seed`` is a 32-bit field)."""
    state = np.random.SeedSequence(_entropy(seed, index, RENDER_SALT)).generate_state(1)[0]
    return int(state & 0x7FFFFFFF)


def auto_frame_seed(seed: int, frame: int) -> int:
    """The noise seed of preview frame ``frame`` of an auto-exposure convergence started with
    ``seed``, in [0, 2**32)."""
    return int(np.random.SeedSequence(_entropy(seed, AUTO_FRAME_SALT, frame)).generate_state(1)[0])


def family_generator(seed: int, variant: str) -> np.random.Generator:
    """The generator that draws scene family member ``seed`` of ``variant``."""
    if variant not in FAMILY_VARIANT_SALTS:
        raise ValueError(f"no seed salt for scene family variant {variant!r}")
    entropy = _entropy(seed, FAMILY_VARIANT_SALTS[variant])
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(entropy)))


def texture_generator(texture: str, layer: str) -> np.random.Generator:
    """The generator of random layer ``layer`` of procedural texture ``texture``."""
    try:
        return generator(TEXTURE_SEEDS[(texture, layer)])
    except KeyError:
        raise ValueError(f"no seed for layer {layer!r} of texture {texture!r}") from None


def seed_torch_global(seed: int) -> None:
    """Seed torch's global generator, which torch's module constructors draw their initial weights
    from (they take no generator): training calls this once before building a model. It is the
    one use of global random state in glowsim; every draw after it takes an explicit generator."""
    import torch

    torch.manual_seed(_check_int(seed, "seed"))
