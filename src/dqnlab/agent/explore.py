"""Epsilon schedules as pure functions of the run's counters, so that resuming restores them exactly."""

from __future__ import annotations

from collections.abc import Callable

from dqnlab.config import ExploreConfig


def linear(cfg: ExploreConfig, steps: int, episodes: int, updates: int) -> float:
    """From ``start`` to ``end`` over ``cfg.steps`` env steps, then flat (the modern default)."""
    frac = min(1.0, steps / cfg.steps)
    return cfg.start + frac * (cfg.end - cfg.start)


def per_episode(cfg: ExploreConfig, steps: int, episodes: int, updates: int) -> float:
    """``start * decay**episodes`` with a floor (studies 001 and 003: x0.995 per episode)."""
    return max(cfg.end, cfg.start * cfg.decay**episodes)


def per_update(cfg: ExploreConfig, steps: int, episodes: int, updates: int) -> float:
    """``start * decay**updates`` with a floor (study 002's text: x0.9997 per minibatch)."""
    return max(cfg.end, cfg.start * cfg.decay**updates)


def per_step(cfg: ExploreConfig, steps: int, episodes: int, updates: int) -> float:
    """``start * decay**steps`` with a floor, from the first env step (study 002's code: divided by 1.0003 per
    env step, learning or not)."""
    return max(cfg.end, cfg.start * cfg.decay**steps)


SCHEDULES: dict[str, Callable[[ExploreConfig, int, int, int], float]] = {
    "linear": linear,
    "per_episode": per_episode,
    "per_update": per_update,
    "per_step": per_step,
}


def epsilon(cfg: ExploreConfig, steps: int, episodes: int, updates: int) -> float:
    """Epsilon after ``steps`` env steps, ``episodes`` finished episodes and ``updates`` gradient steps."""
    return float(SCHEDULES[cfg.schedule](cfg, steps, episodes, updates))
