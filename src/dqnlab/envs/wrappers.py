"""Wrappers dqnlab applies from the config. ``DiscreteActions`` turns a continuous (Box) action space into a
discrete one, so DQN can drive it (study 001's wish: bipedal walking): either ``bins`` evenly spaced values per
dimension (all their combinations: 3 bins on BipedalWalker's 4 motors give 81 actions), or a given list of
actions (each a vector of the Box's dimension, inside its bounds)."""

from __future__ import annotations

import itertools
from typing import Any

import gymnasium as gym
import numpy as np


def action_table(space: gym.spaces.Box, discretize: int | list[list[float]]) -> np.ndarray:
    """(n, dim) float32 actions for ``discretize`` = bins per dimension or a list of actions; ValueError in words."""
    low, high = space.low.astype(np.float64).ravel(), space.high.astype(np.float64).ravel()
    if isinstance(discretize, int):
        if discretize < 2:
            raise ValueError(f"env.discretize = {discretize}: at least 2 bins per dimension")
        if not (np.isfinite(low).all() and np.isfinite(high).all()):
            raise ValueError("env.discretize: the action space has infinite bounds; give a list of actions")
        grids = [np.linspace(lo, hi, discretize) for lo, hi in zip(low, high, strict=True)]
        if discretize ** len(grids) > 4096:
            raise ValueError(f"env.discretize = {discretize}: {discretize}^{len(grids)} actions is too many; "
                             "use fewer bins or a list of actions")
        table = np.array(list(itertools.product(*grids)))
    else:
        table = np.asarray(discretize, dtype=np.float64)
        if table.ndim != 2 or table.shape[1] != low.size or len(table) < 2:
            raise ValueError(f"env.discretize: a list of at least 2 actions, each of {low.size} numbers (the "
                             f"action space is {space})")
        if ((table < low - 1e-9) | (table > high + 1e-9)).any():
            raise ValueError(f"env.discretize: every action must lie within the action space's bounds {space}")
    return table.astype(np.float32).reshape(len(table), *space.shape)


class DiscreteActions(gym.ActionWrapper):
    """``Discrete(n)`` over a table of the wrapped env's continuous actions (see ``action_table``)."""

    def __init__(self, env: gym.Env, discretize: int | list[list[float]]):
        super().__init__(env)
        if not isinstance(env.action_space, gym.spaces.Box):
            raise ValueError(f"env.discretize is for a continuous (Box) action space; this one is {env.action_space}")
        self.table = action_table(env.action_space, discretize)
        self.action_space = gym.spaces.Discrete(len(self.table))

    def action(self, action: Any) -> np.ndarray:
        return self.table[int(action)]
