"""MountainCar-v0's metrics (study 002): the score of an episode and its highest car position.

Study 002 reshaped MountainCar's reward "to encourage speed": the reward of a step is the car's speed |velocity|
after it, and the step that reaches the flag is worth ``FLAG_BONUS`` = 10 instead ("the maximum average speed the
car could acquire through a game was around 6, so we defined the reward to get to the top of the hill to be 10":
the flag outweighs a whole game's speed). 002's code does exactly this (``reward = |v|``, then ``reward = 10`` where
the position reaches 0.5), and its score of a game is the sum of those rewards: the episode's summed |velocity|
(the flag step's left out) plus 10 for the flag. MountainCar's top speed is 0.07, so the summed speed of a
200-step game stays under 14; the energy-pumping policy (push the way the car moves) gathers 2.2 to 3.1 of it in
its 114 to 124 steps (seeds 0-9), scoring 12.2 to 13.1. A score of 10 or more means the flag (002's A and B: 13.79,
13.29; C, 1.78, mostly missed it).
The shaped reward (``env.reward = study2-speed``) is the same per-step quantity, so the score is the shaped return.
"""

from __future__ import annotations

import numpy as np

from dqnlab.envs.family import EnvIdIs, MetricsFamily, Panel, StepData

ENV_ID = "MountainCar-v0"
FLAG_BONUS = 10.0


def study2_speed_reward(next_obs: np.ndarray, terminated: np.ndarray) -> np.ndarray:
    """Study 002's MountainCar reward per step: |velocity| after the step, or 10 on the step that reaches the
    flag."""
    return np.where(terminated, FLAG_BONUS, np.abs(next_obs[:, 1])).astype(np.float32)


class MountainCarTally:
    """Each copy's study-002 score so far (summed |velocity|, 10 for the flag step) and highest car position in
    its current episode."""

    arrays = ("score_sums", "max_positions")

    def __init__(self, num_envs: int, n_actions: int = 0):
        self.score_sums = np.zeros(num_envs, dtype=np.float64)
        self.max_positions = np.full(num_envs, -np.inf)

    def add(self, valid: np.ndarray, step: StepData) -> None:
        obs = step.next_obs
        flag = np.zeros(len(obs), dtype=bool) if step.terminated is None else np.asarray(step.terminated)
        speed = np.abs(obs[:, 1]).astype(np.float64)
        self.score_sums += np.where(valid, np.where(flag, FLAG_BONUS, speed), 0.0)
        self.max_positions = np.where(valid, np.maximum(self.max_positions, obs[:, 0]), self.max_positions)

    def end(self, index: np.ndarray, lengths: np.ndarray, step: StepData) -> dict[str, np.ndarray]:
        out = {"score": self.score_sums[index].copy(), "max_position": self.max_positions[index].copy()}
        self.score_sums[index] = 0.0
        self.max_positions[index] = -np.inf
        return out


MOUNTAINCAR = MetricsFamily(
    name="mountaincar",
    applies=EnvIdIs(ENV_ID),
    metrics_columns=("max_position",),
    tally=MountainCarTally,
    scores=True,
    panels=(Panel("MountainCar (study 002)", "mountaincar",
                  "highest car position per episode (flag at 0.5) and steps per episode (limit 200)",
                  column="max_position"),),
)
