"""A Gymnasium environment for camera control (docs/learned-control.md).

``import glowsim.gym`` registers ``glowsim/CameraControl-v0`` (and its vector form), so that::

    import gymnasium as gym
    import glowsim.gym  # noqa: F401

    env = gym.make("glowsim/CameraControl-v0", source="general")
    envs = gym.make_vec("glowsim/CameraControl-v0", num_envs=4,
                        vectorization_mode="vector_entry_point", source="general")

The layer sits below the bench (it scores with the bench's matching rule and renders the
protocols' views as the bench does) and above the cli; the ``learned`` strategy runs the policy
without it (``glowsim.strategies.learned`` holds the network, the observation and the action rule).
"""
from __future__ import annotations

from gymnasium.envs.registration import register, registry

from glowsim.gym.env import (BUDGET, ENV_ID, FRAME_COST, CameraControlEnv,
                             CameraControlVectorEnv, World)
from glowsim.gym.sources import (FamilySource, ProtocolSource, RenderFolders, SceneFiles, Source,
                                 make_source)

__all__ = ["BUDGET", "ENV_ID", "FRAME_COST", "CameraControlEnv", "CameraControlVectorEnv",
           "World", "FamilySource", "ProtocolSource", "RenderFolders", "SceneFiles", "Source",
           "make_source"]

if ENV_ID not in registry:
    register(id=ENV_ID, entry_point="glowsim.gym.env:CameraControlEnv",
             vector_entry_point="glowsim.gym.env:CameraControlVectorEnv")
