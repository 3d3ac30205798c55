"""Learning: the gradient steps a run owes, prioritized replay's priorities, and the divergence check.

``gradient_steps`` are owed every ``train_freq`` env steps from ``learning_starts`` on, counted from the step
counter, so a vector step of n transitions owes what n single steps would. While the buffer is too small to
sample (or is being refilled after a resume without it) the steps are waived, not owed later in a burst.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from dqnlab.config import RunConfig
from dqnlab.replay import PrioritizedReplay, UniformReplay


class Diverged(Exception):
    """The loss became non-finite; the run stops without saving anything after it."""

    def __init__(self, loss: float, updates: int, advice: str):
        super().__init__(f"loss {loss} at gradient step {updates}")
        self.loss, self.updates, self.advice = loss, updates, advice


def divergence_advice(loss_kind: str) -> str:
    advice = "lower agent.lr or clip harder (agent.max_grad_norm)"
    if loss_kind == "mse":
        advice += ", or try agent.loss=huber"
    return advice


class Learner:
    """Takes the owed gradient steps on batches from the replay; ``counters`` is the run's Counters."""

    def __init__(self, cfg: RunConfig, agent: Any, replay: UniformReplay, rng: np.random.Generator, counters: Any):
        self.tc, self.batch_size, self.loss_kind = cfg.train, cfg.replay.batch_size, cfg.agent.loss
        self.agent, self.replay, self.rng, self.c = agent, replay, rng, counters
        self.prioritized = isinstance(replay, PrioritizedReplay)

    def owed(self) -> int:
        """Gradient steps owed in all by now, the waived ones left out."""
        c, tc = self.c, self.tc
        rounds = (c.env_steps - tc.learning_starts) // tc.train_freq + 1
        return rounds * tc.gradient_steps - c.skipped_updates

    def learn_due(self) -> float | None:
        """Take the gradient steps owed; the last loss, or None when none was taken. Raises Diverged."""
        c = self.c
        if c.env_steps < self.tc.learning_starts:
            return None
        due = self.owed()
        if c.env_steps < c.learn_resume_at or len(self.replay) < self.batch_size:
            c.skipped_updates += max(0, due - self.agent.updates)  # waived, not owed later in a burst
            return None
        info = None
        while self.agent.updates < due:
            if self.prioritized:  # beta follows the update counter, not a count kept in the buffer
                batch = self.replay.sample(self.batch_size, self.rng, self.agent.updates)
            else:
                batch = self.replay.sample(self.batch_size, self.rng)
            info = self.agent.learn(batch)
            if self.prioritized:
                self.replay.update_priorities(batch.indices, info.td_abs)
        if info is None:
            return None
        loss = info.loss  # read once per round: a non-finite loss stays non-finite
        if not math.isfinite(loss):
            raise Diverged(loss, self.agent.updates, divergence_advice(self.loss_kind))
        c.last_loss = loss
        return loss
