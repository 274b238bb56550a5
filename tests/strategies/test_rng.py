from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from glowsim.paths import REPO_ROOT
from glowsim.rng import derive_generator, derive_seed, generator, torch_generator


def test_stable_across_processes():
    code = ("from glowsim.rng import derive_seed;"
            "print(derive_seed(2024, 'view', 3, 'strategy', 'nf_grad', 'eval', 17))")
    outs = {subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           env={**os.environ, "PYTHONHASHSEED": str(h)}, check=True,
                           cwd=str(REPO_ROOT)).stdout.strip()
            for h in (0, 1)}
    assert outs == {str(derive_seed(2024, "view", 3, "strategy", "nf_grad", "eval", 17))}


def test_pinned_value():
    # A change here changes every derived seed of every protocol: bump the docs if intended.
    assert derive_seed(0) == derive_seed(0)
    assert derive_seed(2024, "views") == 1352400982918298086


def test_paths_are_distinguished():
    seeds = {derive_seed(1, *p) for p in [(), ("view",), ("view", 3), ("view", "3"),
                                           ("view", 3, "eval", 0), ("view", 30), ("vie", "w3")]}
    assert len(seeds) == 7
    assert derive_seed(1, "a") != derive_seed(2, "a")
    assert derive_seed(1, np.int64(3)) == derive_seed(1, 3)
    assert all(0 <= s < 2 ** 63 for s in seeds)


def test_bad_inputs():
    for bad in (True, 1.5, None):
        with pytest.raises(TypeError):
            derive_seed(0, bad)
    with pytest.raises(ValueError):
        derive_seed(-1)
    with pytest.raises(ValueError):
        generator(-1)


def test_generators():
    a = generator(5).random(4)
    np.testing.assert_array_equal(a, generator(5).random(4))
    np.testing.assert_array_equal(derive_generator(1, "x").random(3),
                                  generator(derive_seed(1, "x")).random(3))
    import torch

    t1 = torch.rand(3, generator=torch_generator(derive_seed(1, "noise")))
    t2 = torch.rand(3, generator=torch_generator(derive_seed(1, "noise")))
    assert torch.equal(t1, t2)
