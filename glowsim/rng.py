"""Deterministic seeds and random generators.

Every random draw in glowsim comes from a generator made here and passed down explicitly; no code
uses numpy's or torch's global state. A protocol has one root seed; each consumer derives its own
seed from the root and a *path* of names and integers that says what it is for::

    seed = derive_seed(protocol.root_seed, "view", 3, "strategy", "nf_grad", "eval", 17)
    rng = generator(seed)

The derivation is a SHA-256 hash of a canonical encoding of ``(root, *path)``, so it is the same on
every machine, Python version and process (Python's ``hash()`` is salted per process and is never
used). Each element is encoded with its type, so ``("view", 3)`` and ``("view", "3")`` differ, and
adding an element to a path gives an unrelated seed.
"""
from __future__ import annotations

import hashlib
import operator
from typing import Union

import numpy as np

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


def torch_generator(seed: int, device: str = "cpu"):
    """A ``torch.Generator`` on ``device`` seeded with ``seed`` (torch is imported lazily)."""
    import torch

    seed = _check_int(seed, "seed")
    gen = torch.Generator(device=device)
    gen.manual_seed(seed)
    return gen
