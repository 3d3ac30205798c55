"""Replay memories. Every replay returns a ``Batch`` (DESIGN convention 9)."""

from dqnlab.replay.prioritized import PrioritizedReplay, SumTree
from dqnlab.replay.uniform import Batch, UniformReplay

__all__ = ["Batch", "PrioritizedReplay", "SumTree", "UniformReplay"]
