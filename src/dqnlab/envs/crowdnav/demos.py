"""Demonstrations for dqnlab/CrowdNav-v0: episodes a reference planner (``planners.py``) plays, as the
transitions an agent in the same environment would see (its LIDAR observations, history and all), for a run to
store in its replay before it starts (``replay.demonstrations``, see ``dqnlab.training.demos``).

The planner acts on the true state of ``CrowdNavVectorEnv``'s worlds, stepped as the env steps them, so every
observation is the env's own. Each of a batch's worlds plays one episode (episode j seeded ``seed + j``, as
``CrowdNavEnv.reset(seed=seed + j)`` plays it); a world whose episode has ended waits, its steps marked not valid,
until the batch's last episode ends.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np

from dqnlab.envs.crowdnav import planners
from dqnlab.envs.crowdnav.env import settings_of
from dqnlab.envs.crowdnav.vector import CrowdNavVectorEnv

BATCH = 64  # worlds stepped together


def check(planner: str, planner_options: dict[str, Any] | None = None, **env_options: Any) -> None:
    """ValueError, in words, where ``planner`` cannot play in the env ``env_options`` make (or they make none):
    before a run starts, not at its first step."""
    planners.make(planner, settings_of(env_options), **(planner_options or {}))


def steps(planner: str, episodes: int, seed: int, batch: int = BATCH,
          planner_options: dict[str, Any] | None = None, **env_options: Any) -> Iterator[dict[str, Any]]:
    """The steps of ``episodes`` episodes of ``planner`` in ``dqnlab/CrowdNav-v0`` made with ``env_options``,
    ``batch`` worlds at a time. Yields, per step of a batch: ``obs``, ``actions``, ``reward``, ``next_obs``,
    ``terminated``, ``truncated``, ``infos`` (as the vector env gives them), ``valid`` (False for a world
    whose episode has ended) and, where the env gives action masks (``mask_wall_turns``), ``next_mask``."""
    if not (isinstance(episodes, int | np.integer) and episodes >= 1):
        raise ValueError(f"episodes = {episodes!r}: must be a whole number of at least 1")
    for first in range(0, int(episodes), int(batch)):
        n = min(int(batch), int(episodes) - first)
        env = CrowdNavVectorEnv(num_envs=n, **env_options)
        try:
            act = planners.make(planner, env.settings, **(planner_options or {}))
            obs, _ = env.reset(seed=int(seed) + first)
            act.start(env.world, list(env.np_random))
            running = np.ones(n, dtype=bool)
            while running.any():
                actions = np.asarray(act.act(env.world), dtype=np.int64)
                next_obs, reward, terminated, truncated, infos = env.step(actions)
                out = {"obs": obs, "actions": actions, "reward": reward, "next_obs": next_obs,
                       "terminated": terminated, "truncated": truncated, "infos": infos, "valid": running.copy()}
                if hasattr(env, "action_masks"):
                    out["next_mask"] = np.asarray(env.action_masks(), dtype=bool)
                yield out
                running &= ~(terminated | truncated)
                obs = next_obs
        finally:
            env.close()
