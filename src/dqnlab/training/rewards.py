"""What the agent learns from, as transforms of the environment's reward and terminal, chosen once per run.

Each transform maps (reward, terminated, step) -> (reward, terminated) and leaves the environment's own episode
and its logged return alone: the records still show the game, the learner sees the shaped signal.
``make_transform(env_config)`` picks them from the config, in this order:
  env.time_limit_terminal           the time limit's truncation is learned as a termination (old Gym's done)
  env.reward = study2-speed          study 002's MountainCar reward: |velocity| per step, 10 on the flag step
  env.terminal_reward = R           the reward of a step learned as terminal is R (so the time limit's too, with
                                    env.time_limit_terminal)
  env.atari.clip_rewards            the reward's sign (-1, 0, 1)
  env.atari.terminal_on_life_loss   a lost life is learned as a terminal (the game goes on)
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from dqnlab.config import EnvConfig
from dqnlab.envs.stats import study2_speed_reward

Arrays = tuple[np.ndarray, np.ndarray]
Transform = Callable[[np.ndarray, np.ndarray, Any], Arrays]  # (reward, terminated, step) -> (reward, terminated)


def speed_reward(reward: np.ndarray, terminated: np.ndarray, step: Any) -> Arrays:
    """Study 002's MountainCar reward per step (``dqnlab.envs.stats``), in place of the environment's."""
    return study2_speed_reward(step.next_obs, step.terminated), terminated


def time_limit_terminal(reward: np.ndarray, terminated: np.ndarray, step: Any) -> Arrays:
    """The time limit's truncation learned as a termination: no bootstrap from the last state (old Gym's done,
    which did not tell the two apart)."""
    return reward, terminated | step.truncated


def terminal_reward(value: float) -> Transform:
    """A step learned as terminal is rewarded ``value`` in place of its own (e.g. a penalty for falling)."""
    r = np.float32(value)

    def apply(reward: np.ndarray, terminated: np.ndarray, step: Any) -> Arrays:  # noqa: ARG001
        return np.where(terminated, r, reward), terminated

    return apply


def clip_reward(reward: np.ndarray, terminated: np.ndarray, step: Any) -> Arrays:  # noqa: ARG001
    """Atari's reward clipping: the sign of the reward."""
    return np.sign(reward).astype(np.float32), terminated


class LifeLossTerminal:
    """Atari's terminal on life loss: a step whose ``lives`` info dropped is learned as terminal. It remembers the
    lives after the last step (the only state a transform keeps; not checkpointed: the first step after a resume
    compares with nothing). The step after a game over is a reset (not valid), so its jump in lives is no loss."""

    def __init__(self) -> None:
        self.lives: np.ndarray | None = None

    def __call__(self, reward: np.ndarray, terminated: np.ndarray, step: Any) -> Arrays:
        if "lives" not in step.infos:
            return reward, terminated
        lives = np.asarray(step.infos["lives"])
        if self.lives is not None:
            terminated = terminated | (step.valid & (lives < self.lives))
        self.lives = lives
        return reward, terminated


def transforms_for(env: EnvConfig) -> list[Transform]:
    """The config's transforms, in the order they apply."""
    chosen: list[Transform] = []
    if env.time_limit_terminal:
        chosen.append(time_limit_terminal)
    if env.reward == "study2-speed":
        chosen.append(speed_reward)
    if env.terminal_reward is not None:
        chosen.append(terminal_reward(env.terminal_reward))
    if env.atari is not None:
        if env.atari.clip_rewards:
            chosen.append(clip_reward)
        if env.atari.terminal_on_life_loss:
            chosen.append(LifeLossTerminal())
    return chosen


def make_transform(env: EnvConfig) -> Callable[[Any], Arrays]:
    """step -> (reward learned, terminal learned), composed once from the config."""
    chosen = transforms_for(env)

    def transform(step: Any) -> Arrays:
        reward, terminated = step.reward, step.terminated
        for f in chosen:
            reward, terminated = f(reward, terminated, step)
        return reward, terminated

    return transform
