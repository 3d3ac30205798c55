"""Snapshots of a vector environment's inner state, so that a resumed run continues its episodes exactly.

Nothing here pickles: a snapshot is NumPy arrays (saved in npz without pickle) plus JSON-able values. It covers
the environments whose whole state is known, and only those, by their exact class (``WHOLE_STATE``): CartPole's
NumPy vector env, and synchronous vector envs of Gymnasium's classic-control CartPole, Acrobot and Pendulum (a
``state`` array and an RNG, behind the TimeLimit / OrderEnforcing / PassiveEnvChecker wrappers; MountainCar keeps
its state as a tuple once stepped, so it is not captured). Having a ``state`` array is not enough: a subclass or
a third-party environment may keep more (a step counter, a target, a second RNG) that a snapshot would silently
drop. For any other environment ``capture`` returns None, and a resumed run starts fresh episodes instead
(``NOT_CAPTURED`` says so). Gymnasium keeps part of that state in private
attributes (``_autoreset_envs``, ``_elapsed_steps``, ``_has_reset``; pyproject.toml pins the tested range): where a
Gymnasium release lacks one, ``capture`` returns None too, the same fallback.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.envs.classic_control.acrobot import AcrobotEnv
from gymnasium.envs.classic_control.cartpole import CartPoleEnv, CartPoleVectorEnv
from gymnasium.envs.classic_control.pendulum import PendulumEnv

Snapshot = tuple[dict[str, np.ndarray], dict[str, Any]]

# Environments whose whole state is ``state``, ``np_random`` (and CartPole's ``steps_beyond_terminated``); checked
# by exact class, since a subclass may add state of its own.
WHOLE_STATE: tuple[type, ...] = (CartPoleEnv, AcrobotEnv, PendulumEnv)

NOT_CAPTURED = ("{env}'s inner state is not one dqnlab knows how to save whole (it does so for CartPole, "
                "Acrobot and Pendulum), so this resume starts fresh episodes; the agent, its "
                "replay and counters continue")


def capture(envs: gym.vector.VectorEnv) -> Snapshot | None:
    """(arrays, meta) that ``restore`` puts back, or None where this environment's state is not known."""
    base = envs.unwrapped
    if type(base) is CartPoleVectorEnv:
        arrays = {"state": np.asarray(base.state).copy(), "steps": base.steps.copy(),
                  "prev_done": base.prev_done.copy()}
        return arrays, {"kind": "cartpole_vector", "rng": base.np_random.bit_generator.state,
                        "low": float(base.low), "high": float(base.high)}
    if isinstance(base, gym.vector.SyncVectorEnv) and hasattr(base, "_autoreset_envs"):
        subs = [_capture_single(env) for env in base.envs]
        if any(s is None for s in subs):
            return None
        arrays = {f"env{i}.{k}": v for i, (a, _) in enumerate(subs) for k, v in a.items()}
        arrays["autoreset"] = base._autoreset_envs.copy()
        return arrays, {"kind": "sync", "envs": [m for _, m in subs]}
    return None


def restore(envs: gym.vector.VectorEnv, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> None:
    """Put a snapshot back into freshly made envs of the same config (after their first reset)."""
    base = envs.unwrapped
    kind = meta.get("kind")
    if kind == "cartpole_vector" and type(base) is CartPoleVectorEnv:
        base.state = arrays["state"].copy()
        base.steps = arrays["steps"].copy()
        base.prev_done = arrays["prev_done"].copy()
        base.np_random.bit_generator.state = meta["rng"]
        base.low, base.high = meta["low"], meta["high"]
        return
    if kind == "sync" and isinstance(base, gym.vector.SyncVectorEnv) and len(base.envs) == len(meta["envs"]):
        for i, (env, m) in enumerate(zip(base.envs, meta["envs"], strict=True)):
            prefix = f"env{i}."
            _restore_single(env, {k[len(prefix):]: v for k, v in arrays.items() if k.startswith(prefix)}, m)
        base._autoreset_envs = arrays["autoreset"].copy()
        return
    raise ValueError(f"the saved environment state ({kind}) does not fit this environment ({type(base).__name__})")


def _wrappers(env: gym.Env) -> list[gym.Env]:
    chain = [env]
    while isinstance(chain[-1], gym.Wrapper):
        chain.append(chain[-1].env)
    return chain


def _capture_single(env: gym.Env) -> Snapshot | None:
    inner = env.unwrapped
    if type(inner) not in WHOLE_STATE:  # not `isinstance`: a subclass may keep state a snapshot would miss
        return None
    state = getattr(inner, "state", None)
    if not isinstance(state, np.ndarray):
        return None
    meta: dict[str, Any] = {"rng": inner.np_random.bit_generator.state, "wrappers": []}
    for w in _wrappers(env)[:-1]:
        if isinstance(w, gym.wrappers.TimeLimit) and hasattr(w, "_elapsed_steps"):
            meta["wrappers"].append({"elapsed_steps": w._elapsed_steps})
        elif isinstance(w, gym.wrappers.OrderEnforcing) and hasattr(w, "_has_reset"):
            meta["wrappers"].append({"has_reset": w._has_reset})
        elif isinstance(w, gym.wrappers.PassiveEnvChecker):
            meta["wrappers"].append({})
        else:  # a wrapper with state of its own that we do not know
            return None
    if hasattr(inner, "steps_beyond_terminated"):
        meta["steps_beyond_terminated"] = inner.steps_beyond_terminated
    return {"state": state.copy()}, meta


def _restore_single(env: gym.Env, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> None:
    inner = env.unwrapped
    inner.state = arrays["state"].copy()
    inner.np_random.bit_generator.state = meta["rng"]
    if "steps_beyond_terminated" in meta:
        inner.steps_beyond_terminated = meta["steps_beyond_terminated"]
    for w, saved in zip(_wrappers(env)[:-1], meta["wrappers"], strict=True):
        if "elapsed_steps" in saved:
            w._elapsed_steps = saved["elapsed_steps"]
        if "has_reset" in saved:
            w._has_reset = saved["has_reset"]
