"""Proportional prioritized replay (Schaul et al. 2016) on a sum tree kept in one NumPy array.

A transition i is drawn with probability p_i^alpha / sum_k p_k^alpha, where p_i is its last absolute TD error
(plus a small epsilon); new transitions enter at the largest priority seen, so each is replayed at least once
soon. The bias this brings is corrected by importance weights (N * P(i))^-beta, normalised by the batch's
largest, with beta annealed from ``beta`` to 1 over the run's gradient steps: ``beta_at`` of the learner's update
counter, which the caller passes to ``sample`` (so a resume without the stored buffer goes on at the right
beta). Updates and sampling walk the tree level by level for the whole batch at once: no per-sample Python loop.
"""

from __future__ import annotations

import numpy as np

from dqnlab.replay.uniform import Batch, UniformReplay


class SumTree:
    """Leaves hold priorities; each inner node holds the sum of its two children; node 1 is the total."""

    def __init__(self, capacity: int):
        self.leaves = 1 << max(0, int(capacity - 1).bit_length())  # a power of two >= capacity
        self.depth = self.leaves.bit_length() - 1
        self.tree = np.zeros(2 * self.leaves, dtype=np.float64)

    @property
    def total(self) -> float:
        return float(self.tree[1])

    def update(self, indices: np.ndarray, priorities: np.ndarray) -> None:
        """Set the priorities of data slots ``indices`` (duplicates: the last one wins) and refresh the sums."""
        nodes = np.asarray(indices, dtype=np.int64) + self.leaves
        self.tree[nodes] = priorities
        nodes = np.unique(nodes // 2)
        while nodes[0] >= 1:
            self.tree[nodes] = self.tree[2 * nodes] + self.tree[2 * nodes + 1]
            if nodes[0] == 1:
                break
            nodes = np.unique(nodes // 2)

    def find(self, mass: np.ndarray) -> np.ndarray:
        """For each value in [0, total), the data slot whose cumulative priority range holds it."""
        mass = np.array(mass, dtype=np.float64)
        nodes = np.ones(len(mass), dtype=np.int64)
        for _ in range(self.depth):
            left = 2 * nodes
            go_right = mass >= self.tree[left]
            mass -= np.where(go_right, self.tree[left], 0.0)
            nodes = np.where(go_right, left + 1, left)
        return nodes - self.leaves

    def priorities(self, indices: np.ndarray) -> np.ndarray:
        return self.tree[np.asarray(indices, dtype=np.int64) + self.leaves]


def beta_at(beta0: float, updates: int, beta_steps: int) -> float:
    """The importance-weight exponent after ``updates`` gradient steps: linear from ``beta0`` to 1 over
    ``beta_steps``, then 1."""
    return min(1.0, beta0 + (1.0 - beta0) * updates / max(1, beta_steps))


class PrioritizedReplay(UniformReplay):
    """UniformReplay's storage with proportional sampling; ``update_priorities`` takes the learner's |TD|."""

    def __init__(self, capacity: int, obs_shape: tuple[int, ...], obs_dtype: np.dtype, gamma: float,
                 alpha: float = 0.6, beta: float = 0.4, eps: float = 1e-6, beta_steps: int = 100_000,
                 variable_discount: bool = False, frames: bool = False, frame_window: int = 64,
                 mask_actions: int = 0, demo_flags: bool = False):
        super().__init__(capacity, obs_shape, obs_dtype, gamma, variable_discount, frames, frame_window,
                         mask_actions, demo_flags)
        self.alpha, self.beta0, self.eps = float(alpha), float(beta), float(eps)
        self.beta_steps = max(1, int(beta_steps))
        self.tree = SumTree(self.capacity)
        self.max_priority = 1.0  # of |TD| + eps, before the alpha power

    def beta(self, updates: int) -> float:
        return beta_at(self.beta0, updates, self.beta_steps)

    def add(self, obs, action, reward, next_obs, terminated, truncated, discount=None, next_mask=None,
            demo: bool = False) -> None:
        kept = min(len(action), self.capacity)  # the slots UniformReplay.add writes, from the current position
        slots = (self.pos + np.arange(kept)) % self.capacity
        super().add(obs, action, reward, next_obs, terminated, truncated, discount, next_mask, demo)
        if kept:
            self.tree.update(slots, np.full(kept, self.max_priority**self.alpha))

    def sample(self, batch_size: int, rng: np.random.Generator, updates: int = 0) -> Batch:
        """A stratified batch, weighted with beta after ``updates`` gradient steps (the learner's counter)."""
        if self.size == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        total = self.tree.total
        # one draw in each of batch_size equal slices of the total mass (stratified, as in the paper)
        mass = (np.arange(batch_size) + rng.random(batch_size)) * (total / batch_size)
        idx = np.minimum(self.tree.find(np.minimum(mass, np.nextafter(total, 0))), self.size - 1)
        if self.frames is not None:
            stale = idx[~self.frames.valid(idx)]
            if len(stale):  # their frames were overwritten: never drawn again (until their slot is rewritten)
                self.tree.update(stale, np.zeros(len(stale)))
                return self.sample(batch_size, rng, updates)
        probs = self.tree.priorities(idx) / total
        weights = (self.size * probs) ** (-self.beta(updates))
        weights = (weights / weights.max()).astype(np.float32)
        obs, next_obs = self._obs_at(idx)
        return Batch(obs=obs, action=self.action[idx], reward=self.reward[idx],
                     discount=self._discount_at(idx), terminated=self.terminated[idx],
                     next_obs=next_obs, weights=weights, indices=idx, next_mask=self._next_mask_at(idx),
                     demo=self._demo_at(idx))

    def update_priorities(self, indices: np.ndarray, td_abs: np.ndarray) -> None:
        p = np.abs(np.asarray(td_abs, dtype=np.float64)) + self.eps
        self.tree.update(indices, p**self.alpha)
        self.max_priority = max(self.max_priority, float(p.max()))

    def state_arrays(self) -> dict[str, np.ndarray]:
        arrays = super().state_arrays()
        arrays["priorities"] = self.tree.priorities(np.arange(self.size))
        arrays["per_state"] = np.array([self.max_priority], dtype=np.float64)
        return arrays

    def load_state_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        super().load_state_arrays(arrays)
        self.tree = SumTree(self.capacity)
        if self.size:
            self.tree.update(np.arange(self.size), arrays["priorities"])
        self.max_priority = float(arrays["per_state"][0])
