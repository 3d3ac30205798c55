"""Action masks: which actions an environment allows in each state, read from a vector environment.

An environment gives its legal actions in one of two ways, both read here:

* ``info["action_mask"]``: a bool (or 0/1) array of length A in the info of ``reset`` and of every ``step``,
  for the observation returned with it. A Gymnasium vector env merges the copies' infos into an (N, A) array
  with its ``_action_mask`` presence flags (a copy that reports none allows every action).
* an ``action_masks()`` method (the convention of sb3-contrib's MaskablePPO), giving the mask of the current
  state: the vector env's own (``action_masks() -> (N, A)``), or each copy's, reached through
  ``VectorEnv.call("action_masks")`` (Sync and Async vector envs alike; wrappers pass it through).

``probe`` decides once, before a run builds its replay, whether the environment gives masks
(``env.action_mask``: auto, or off to ignore them); ``MaskReader`` then reads the (N, A) masks after every reset
and step. A mask is that of the observation it comes with, so with NEXT_STEP autoreset the mask after an
episode's last step belongs to its terminal state, which no target bootstraps from: a terminal state may allow
nothing, and such rows are made all-legal so no max runs over an empty set. A state that is not terminal and
allows no action is the environment's bug: ``MaskError`` names the copy (the run loop adds the env step).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from dqnlab.config import EnvConfig

INFO_KEY = "action_mask"
METHOD = "action_masks"
SOURCES = ("info", "vector", "call")


class MaskError(ValueError):
    """The environment's mask has the wrong shape, or allows no action in a state that is not terminal."""


def _has_method(env: Any) -> bool:
    try:
        return callable(env.get_wrapper_attr(METHOD))
    except AttributeError:
        return False


_ASK = object()  # probe: the single copy's answer is not known yet


def single_source(env: Any) -> str | None:
    """Where one copy ``env`` gives its masks: 'call' (its ``action_masks()``), 'info' (info["action_mask"]
    after a reset with seed 0), or None."""
    if _has_method(env):
        return "call"
    _, info = env.reset(seed=0)
    return "info" if INFO_KEY in info else None


def probe(cfg: EnvConfig, envs: Any, single: Any = _ASK) -> str | None:
    """Where ``envs`` (made from ``cfg``) gives its action masks: 'info' (info["action_mask"]), 'vector' (the
    vector env's own ``action_masks()``), 'call' (each copy's ``action_masks()``), or None (no masks, or
    ``env.action_mask`` = off). Checks the vector env first; else takes ``single``, a copy's ``single_source``
    where the caller has it (a run asks it through ``envs.inspect_env``, of the env it makes anyway), or
    makes and asks one (reset with seed 0, apart from the run's environments, so the run's draws do not change)."""
    if cfg.action_mask == "off":
        return None
    if callable(getattr(envs, METHOD, None)):
        return "vector"
    if single is not _ASK:
        return single
    from dqnlab.envs import make_env

    env = make_env(cfg)
    try:
        return single_source(env)
    finally:
        env.close()


def legal_or_all(mask: np.ndarray) -> np.ndarray:
    """Rows with no legal action made all-legal (terminal states, ignored by the targets)."""
    empty = ~mask.any(axis=-1)
    if empty.any():
        mask = mask.copy()
        mask[empty] = True
    return mask


class MaskReader:
    """Reads the (N, A) bool masks of a vector env's copies from ``source`` (``probe``'s answer)."""

    def __init__(self, envs: Any, source: str, n_actions: int):
        if source not in SOURCES:
            raise ValueError(f"mask source = {source!r}: allowed are {', '.join(map(repr, SOURCES))}")
        self.envs, self.source, self.n_actions = envs, source, int(n_actions)
        self.num_envs = envs.num_envs

    def read(self, infos: dict[str, Any], terminated: np.ndarray | None = None) -> np.ndarray:
        """The masks of the observations just returned (with their ``infos``); ``terminated``: which copies
        ended in a terminal state (None after a reset: none did)."""
        if INFO_KEY in infos:
            mask = np.asarray(infos[INFO_KEY])
            present = infos.get("_" + INFO_KEY)
        elif self.source == "info":
            raise MaskError(f"the environment gave info['{INFO_KEY}'] at its first reset but not now; give it "
                            "after every reset and step")
        else:
            mask = np.asarray(self.envs.action_masks() if self.source == "vector"
                              else np.stack([np.asarray(m) for m in self.envs.call(METHOD)]))
            present = None
        if mask.shape != (self.num_envs, self.n_actions):
            raise MaskError(f"the environment's action mask has shape {mask.shape}; expected (copies, actions) "
                            f"= ({self.num_envs}, {self.n_actions}), one bool per action")
        mask = mask.astype(bool)
        if present is not None and not np.all(present):
            mask[~np.asarray(present, dtype=bool)] = True  # a copy that reports no mask allows every action
        empty = ~mask.any(axis=1)
        if empty.any():
            bad = empty if terminated is None else empty & ~np.asarray(terminated, dtype=bool)
            if bad.any():
                raise MaskError(f"the environment's action mask allows no action in a state that is not terminal "
                                f"(copy {int(np.flatnonzero(bad)[0])}); every state an agent acts in or "
                                "bootstraps from needs at least one legal action")
            mask[empty] = True
        return mask


def single_mask(env: Any, info: dict[str, Any]) -> np.ndarray | None:
    """One (not vector) env's legal actions now, (A,) bool: its info["action_mask"], else its ``action_masks()``,
    else None (no masks). A state with none legal counts as all legal (a terminal one: nothing is chosen)."""
    if INFO_KEY in info:
        mask = np.asarray(info[INFO_KEY]).astype(bool)
    elif _has_method(env):
        mask = np.asarray(env.get_wrapper_attr(METHOD)()).astype(bool)
    else:
        return None
    return mask if mask.any() else np.ones_like(mask)
