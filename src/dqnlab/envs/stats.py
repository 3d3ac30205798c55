"""Episode statistics for a vector environment, tracked in NumPy arrays."""

from __future__ import annotations

import numpy as np


class EpisodeStats:
    """Running return and length of each copy's current episode; ``update`` hands back the episodes that ended."""

    def __init__(self, num_envs: int):
        self.returns = np.zeros(num_envs, dtype=np.float64)
        self.lengths = np.zeros(num_envs, dtype=np.int64)

    def update(
        self, reward: np.ndarray, done: np.ndarray, valid: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Add one vector step. ``valid`` is False for the reset step of NEXT_STEP autoreset, which belongs to no
        episode. Returns (env indices, returns, lengths) of the episodes that ended on this step."""
        self.returns += np.where(valid, reward, 0.0)
        self.lengths += valid
        ended = np.flatnonzero(done & valid)
        out = (ended, self.returns[ended].copy(), self.lengths[ended].copy())
        self.returns[ended] = 0.0
        self.lengths[ended] = 0
        return out

    def reset(self) -> None:
        self.returns[:] = 0.0
        self.lengths[:] = 0
