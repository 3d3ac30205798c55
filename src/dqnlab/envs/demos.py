"""Which environments can give demonstrations (``replay.demonstrations``), and the planners that play them.

An environment with reference planners that act on its true state offers their episodes as transitions, in its
own observations: ``steps(env_cfg, planner, episodes, seed)`` yields them a vector step at a time (dicts of
``obs``, ``actions``, ``reward``, ``next_obs``, ``terminated``, ``truncated``, ``infos``, ``valid`` and, where
the environment gives action masks, ``next_mask``). ``dqnlab.training.demos`` stores them in a run's replay.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

from dqnlab.envs.crowdnav import ENV_ID as CROWDNAV_ID
from dqnlab.envs.crowdnav.planners import PLANNERS

# env id -> the planners that can demonstrate in it
DEMONSTRATORS: dict[str, tuple[str, ...]] = {CROWDNAV_ID: PLANNERS}


def check_demonstrator(env_id: str, planner: str, env_kwargs: dict[str, Any] | None = None) -> None:
    """ValueError naming the field and what is allowed, where ``env_id`` has no planner ``planner``, or (given
    ``env_kwargs``) where the planner cannot play in the env they make (the clairvoyant planner among pedestrians
    who see the robot)."""
    if env_id not in DEMONSTRATORS:
        raise ValueError(f"replay.demonstrations needs an environment with reference planners to play them; "
                         f"env.id = {env_id!r} has none (allowed: {', '.join(map(repr, DEMONSTRATORS))}), so "
                         "set replay.demonstrations = 0")
    if planner not in DEMONSTRATORS[env_id]:
        raise ValueError(f"replay.demonstrator = {planner!r}: allowed for {env_id} are "
                         f"{', '.join(map(repr, DEMONSTRATORS[env_id]))}")
    if env_kwargs is not None:
        from dqnlab.envs.crowdnav import demos

        try:
            demos.check(planner, **env_kwargs)
        except ValueError as err:
            raise ValueError(f"replay.demonstrator = {planner!r} cannot play in env.kwargs = {env_kwargs!r}: "
                             f"{err}") from None


def steps(env_cfg: Any, planner: str, episodes: int, seed: int) -> Iterator[dict[str, Any]]:
    """``episodes`` episodes of ``planner`` in the environment of ``env_cfg`` (its id and kwargs), episode j
    seeded ``seed + j``."""
    check_demonstrator(env_cfg.id, planner)
    from dqnlab.envs.crowdnav import demos

    return demos.steps(planner, episodes, seed, **dict(env_cfg.kwargs))
