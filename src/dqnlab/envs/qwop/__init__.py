"""``dqnlab/QWOP-v0``: dqnlab's own QWOP-like runner; see ``dqnlab.envs.qwop.env``.

``register()`` adds the id to Gymnasium's registry without importing Box2D: the entry point is a string, so
Box2D (the ``box2d`` package) is imported only when the environment is made. ``QWOPEnv``, ``ACTION_KEYS``,
``DISTINCT_ACTIONS``, ``LETTERS`` and ``action_name`` are imported from here on first use.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

ENV_ID = "dqnlab/QWOP-v0"

__all__ = ["ENV_ID", "register", "QWOPEnv", "ACTION_KEYS", "DISTINCT_ACTIONS", "LETTERS", "action_name"]


def register() -> None:
    """Register ``dqnlab/QWOP-v0`` (idempotent). The env truncates at its own ``time_limit`` (1000 actions)."""
    if ENV_ID not in gym.registry:
        gym.register(ENV_ID, entry_point="dqnlab.envs.qwop.env:QWOPEnv")


def __getattr__(name: str) -> Any:
    if name == "QWOPEnv":
        from dqnlab.envs.qwop.env import QWOPEnv

        return QWOPEnv
    if name in ("ACTION_KEYS", "DISTINCT_ACTIONS", "LETTERS", "action_name"):
        from dqnlab.envs.qwop import body

        return getattr(body, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
