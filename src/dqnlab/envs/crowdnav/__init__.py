"""``dqnlab/CrowdNav-v0``: robot navigation among pedestrians with a LIDAR; see
``dqnlab.envs.crowdnav.env``.

``register()`` adds the id to Gymnasium's registry with string entry points, so nothing of the environment is
imported until it is made: ``gymnasium.make`` gives ``CrowdNavEnv`` (one world), ``gymnasium.make_vec`` the
``CrowdNavVectorEnv`` (N worlds in one NumPy pass).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

ENV_ID = "dqnlab/CrowdNav-v0"

__all__ = ["ENV_ID", "register", "CrowdNavEnv", "CrowdNavVectorEnv"]


def register() -> None:
    """Register ``dqnlab/CrowdNav-v0`` (idempotent). The env truncates at its own ``time_limit_s``."""
    if ENV_ID not in gym.registry:
        gym.register(ENV_ID, entry_point="dqnlab.envs.crowdnav.env:CrowdNavEnv",
                     vector_entry_point="dqnlab.envs.crowdnav.vector:CrowdNavVectorEnv")


def __getattr__(name: str) -> Any:
    if name == "CrowdNavEnv":
        from dqnlab.envs.crowdnav.env import CrowdNavEnv

        return CrowdNavEnv
    if name == "CrowdNavVectorEnv":
        from dqnlab.envs.crowdnav.vector import CrowdNavVectorEnv

        return CrowdNavVectorEnv
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
