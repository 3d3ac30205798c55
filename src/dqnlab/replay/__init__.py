"""Replay memories. Every replay returns the same ``Batch`` (``dqnlab.replay.uniform.Batch``), whatever its kind."""

from dqnlab.replay.prioritized import PrioritizedReplay, SumTree
from dqnlab.replay.uniform import Batch, UniformReplay

__all__ = ["Batch", "PrioritizedReplay", "SumTree", "UniformReplay"]
