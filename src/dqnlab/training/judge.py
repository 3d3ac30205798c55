"""Judging a run: when to evaluate, which evaluation is the best, the streaks that stop a run early, and why
it stopped. A small state machine over the run's Counters; it touches no environment and no network.

What is judged is ``train.stop_metric``: an evaluation's mean return, or its mean score (study 002's MountainCar
score; the return elsewhere). ``best_eval_mean`` / ``best_eval_score`` are the return and the score of the best
evaluation so judged; ``solved_at_step`` is the first evaluation at or above ``train.stop_threshold``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from dqnlab.config import TrainConfig


@dataclass
class Judged:
    """What one evaluation came to."""

    best: bool  # the best evaluation so far: save its weights
    value: float  # the judged number (return or score)


class Judge:
    """Reads and writes the judging fields of ``counters`` (a Counters), so a checkpoint carries its state."""

    def __init__(self, tc: TrainConfig, counters: Any):
        self.tc, self.c = tc, counters

    @property
    def stop_reason(self) -> str | None:
        return self.c.stop_reason

    def eval_due(self) -> bool:
        """Whether an evaluation is due at the current env step; moves the next one on past it if so."""
        c, every = self.c, self.tc.eval_every
        if not every or c.env_steps < c.next_eval_at:
            return False
        while c.next_eval_at <= c.env_steps:
            c.next_eval_at += every
        return True

    def episode(self, row: dict[str, Any]) -> bool:
        """An episode ended (``row``: its return, score...). Counts it, keeps the episode streak; returns whether
        a checkpoint is due (train.checkpoint_every_episodes)."""
        c, tc = self.c, self.tc
        c.episodes += 1
        c.recent_returns.append(row["return"])
        if len(c.recent_returns) > 200:
            del c.recent_returns[:100]
        if tc.stop_threshold is not None and tc.stop_after_episodes:
            won = self.reaches(row[tc.stop_metric])
            c.episode_streak = c.episode_streak + 1 if won else 0
            if c.episode_streak >= tc.stop_after_episodes:
                c.stop_reason = (f"{tc.stop_metric} {self.op} {tc.stop_threshold} for {c.episode_streak} episodes "
                                 "in a row")
        if tc.stop_threshold is not None and tc.stop_mean_episodes:
            window = c.stop_window
            window.append(float(row[tc.stop_metric]))
            del window[:-tc.stop_mean_episodes]
            mean = sum(window) / len(window)
            if len(window) == tc.stop_mean_episodes and self.reaches(mean) and c.stop_reason is None:
                c.stop_reason = (f"mean {tc.stop_metric} of the last {len(window)} episodes {mean:g} {self.op} "
                                 f"{tc.stop_threshold}")
        if tc.max_episodes is not None and c.episodes >= tc.max_episodes:
            c.stop_reason = c.stop_reason or f"reached train.max_episodes = {tc.max_episodes}"
        return bool(tc.checkpoint_every_episodes) and c.episodes % tc.checkpoint_every_episodes == 0

    @property
    def op(self) -> str:
        return ">" if self.tc.stop_strict else ">="

    def reaches(self, value: float) -> bool:
        """Whether ``value`` meets train.stop_threshold (above it with train.stop_strict, else at least it)."""
        threshold = self.tc.stop_threshold
        return value > threshold if self.tc.stop_strict else value >= threshold

    def evaluation(self, mean: float, score: float, worst: float) -> Judged:
        """An evaluation at the current env step: its mean return, mean score and worst episode's return."""
        c, tc = self.c, self.tc
        c.evals += 1
        c.last_eval_mean, c.last_eval_score, c.last_eval_min, c.last_eval_step = mean, score, worst, c.env_steps
        value = score if tc.stop_metric == "score" else mean
        best_value = c.best_eval_score if tc.stop_metric == "score" else c.best_eval_mean
        best = best_value is None or value > best_value
        if best:
            c.best_eval_mean, c.best_eval_score, c.best_eval_step = mean, score, c.env_steps
        threshold = tc.stop_threshold
        if threshold is not None:
            if self.reaches(value):
                c.eval_streak += 1
                if c.solved_at_step is None:
                    c.solved_at_step, c.solved_at_train_s = c.env_steps, round(c.train_wall_s, 3)
            else:
                c.eval_streak = 0
            if tc.stop_after_evals and c.eval_streak >= tc.stop_after_evals:
                c.stop_reason = (f"eval mean {tc.stop_metric} {self.op} {threshold} for {c.eval_streak} "
                                 "evaluations in a row")
        return Judged(best, value)

    def stop_requested(self, reason: str) -> None:
        """An interruption or a pause: the run stops here, to be resumed."""
        self.c.stop_reason = reason

    def finish(self) -> None:
        """The loop ran out of steps (or stopped early): name the reason when nothing else did."""
        if self.c.stop_reason is None:
            self.c.stop_reason = f"reached train.total_steps = {self.tc.total_steps}"
