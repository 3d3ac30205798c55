"""Learning: the gradient steps a run owes, prioritized replay's priorities, and the divergence check.

``gradient_steps`` are owed every ``train_freq`` env steps from ``learning_starts`` on, counted from the step
counter, so a vector step of n transitions owes what n single steps would. While the buffer is too small to
sample (or is being refilled after a resume without it) the steps are waived, not owed later in a burst.

With ``train.update = "episode_end"`` the network is fitted instead after each vector step in which an episode
ended (from ``learning_starts`` on): ``train.update_epochs`` passes over the whole replay, each in a fresh random
order drawn from the run's generator, in minibatches of ``replay.batch_size`` (the last one what is left), as
Keras' ``fit(X, Y, nb_epoch=K)`` walks its data (study 000). ``Counters.fitted_episodes`` remembers the episodes
already fitted for, so a resumed run fits exactly when the uninterrupted one would.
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
        if self.tc.update == "episode_end":
            return self._fit_after_episodes()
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
        return self._checked(info)

    def _fit_after_episodes(self) -> float | None:
        """train.update = 'episode_end': the epochs over the replay once an episode has ended since the last fit."""
        c = self.c
        if c.episodes == c.fitted_episodes:
            return None
        c.fitted_episodes = c.episodes
        if c.env_steps < self.tc.learning_starts or c.env_steps < c.learn_resume_at or len(self.replay) == 0:
            return None
        info = None
        for _ in range(self.tc.update_epochs):
            order = epoch_order(self.replay, self.rng)
            for start in range(0, len(order), self.batch_size):
                info = self.agent.learn(self.replay.gather(order[start:start + self.batch_size]))
        return self._checked(info)

    def _checked(self, info: Any) -> float | None:
        """The round's last loss (None when no step was taken), kept in the counters. Raises Diverged."""
        if info is None:
            return None
        loss = info.loss  # read once per round: a non-finite loss stays non-finite
        if not math.isfinite(loss):
            raise Diverged(loss, self.agent.updates, divergence_advice(self.loss_kind))
        self.c.last_loss = loss
        return loss


def epoch_order(replay: UniformReplay, rng: np.random.Generator) -> np.ndarray:
    """The stored slots in a fresh random order, for one pass over the replay; with pixel frames, only the
    transitions whose frames are all still stored."""
    order = rng.permutation(len(replay))
    if replay.frames is not None:
        order = order[replay.frames.valid(order)]
    return order
