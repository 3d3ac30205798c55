"""The members' replays as one set of arrays with a member axis.

Each member keeps its own ``UniformReplay`` (its ring position and size, ``add``, and the checkpoint format a
single run saves and loads), but the arrays it writes into are views of member ``k``'s row of stacked arrays
``[K, capacity, ...]``. A gradient step of the whole population then gathers every member's batch with one fancy
index per field, instead of K gathers. Member ``k`` draws its batch's slots from its own generator exactly as
``UniformReplay.sample`` would, so its samples are the ones its own run would draw from the same contents.
"""

from __future__ import annotations

import numpy as np

from dqnlab.config import ConfigError
from dqnlab.replay import Batch, UniformReplay


class SharedReplays:
    """Rebinds the members' arrays to rows of stacked ones; ``sample`` gathers a batch for each member asked."""

    def __init__(self, replays: list[UniformReplay]):
        first = replays[0]
        if any(len(r) for r in replays):
            raise ValueError("SharedReplays takes new, empty replays (load a checkpoint into them afterwards)")
        for k, r in enumerate(replays):
            if type(r) is not UniformReplay:
                raise ConfigError(f"a population needs replay.kind = 'uniform' (member {k} has {type(r).__name__})")
            if r.frames is not None:
                raise ConfigError("a population cannot share frame-stored replays (replay.frames = true); "
                                  "allowed: replay.frames = false")
            if r.capacity != first.capacity or r._fields != first._fields or r.obs.shape != first.obs.shape \
                    or r.obs_dtype != first.obs_dtype:
                raise ConfigError(f"member {k}'s replay differs in shape from member 0's "
                                  "(replay.capacity and the observation shape must be the same)")
        self.replays = replays
        self.fields = first._fields
        self.gammas = np.array([r.gamma for r in replays], dtype=np.float32)
        self.stacked: dict[str, np.ndarray] = {}
        for f in self.fields:
            template = getattr(first, f)
            stack = np.zeros((len(replays), *template.shape), dtype=template.dtype)
            for k, r in enumerate(replays):
                setattr(r, f, stack[k])  # the members' replays are new (a checkpoint is loaded into them later)
            self.stacked[f] = stack
        self._ones: dict[tuple[int, int], np.ndarray] = {}

    def sizes(self, members: list[int]) -> list[int]:
        return [self.replays[k].size for k in members]

    def sample(self, members: list[int], batch_size: int, rngs: list[np.random.Generator]) -> Batch:
        """A batch ``[len(members), batch_size, ...]``: member ``members[i]`` draws with ``rngs[i]``."""
        idx = np.stack([rng.integers(0, self.replays[k].size, size=batch_size)
                        for k, rng in zip(members, rngs, strict=True)])
        rows = np.asarray(members)[:, None]
        s = self.stacked
        if "discount" in self.fields:
            discount = s["discount"][rows, idx]
        else:
            discount = np.broadcast_to(self.gammas[rows], idx.shape)
        key = idx.shape
        weights = self._ones.get(key)
        if weights is None:
            weights = self._ones[key] = np.ones(key, dtype=np.float32)
        return Batch(obs=s["obs"][rows, idx], action=s["action"][rows, idx], reward=s["reward"][rows, idx],
                     discount=np.ascontiguousarray(discount), terminated=s["terminated"][rows, idx],
                     next_obs=s["next_obs"][rows, idx], weights=weights, indices=idx,
                     next_mask=s["next_mask"][rows, idx] if "next_mask" in self.fields else None)
