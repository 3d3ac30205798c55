"""Acting among legal actions only: the greedy argmax and the uniform random action over an action mask
(bool, True where legal; ``dqnlab.envs.masks`` reads it from the environment)."""

from __future__ import annotations

import numpy as np


def random_legal(mask: np.ndarray, u: np.ndarray) -> np.ndarray:
    """For each row of ``mask`` (..., A), the legal action at uniform position ``u`` (..., in [0, 1)) among
    them, in index order: uniform over the legal actions. Every row needs a legal action."""
    counts = mask.sum(axis=-1)
    pick = np.minimum((u * counts).astype(np.int64), counts - 1)
    return (np.cumsum(mask, axis=-1) > pick[..., None]).argmax(axis=-1)


def masked_argmax(q: np.ndarray, mask: np.ndarray | None) -> np.ndarray:
    """argmax over the last axis among the legal actions (all of them without a mask)."""
    if mask is None:
        return q.argmax(axis=-1)
    return np.where(mask, q, -np.inf).argmax(axis=-1)


def explore_actions(rng: np.random.Generator, n: int, n_actions: int, mask: np.ndarray | None) -> np.ndarray:
    """n random actions: uniform over all ``n_actions`` without a mask (``rng.integers``, the draws of an
    unmasked run), uniform over each row's legal actions with one (``rng.random``)."""
    if mask is None:
        return rng.integers(0, n_actions, size=n)
    return random_legal(mask, rng.random(n))
