"""MountainCar-v0's metrics (study 002): the score of an episode and its highest car position.

Study 002's MountainCar: "the score of a game was the average overall speed of the car plus [10] if it made it to
the top of the mountain", with the speed scaled so that "the maximum average speed the car could acquire through a
game was around 6". dqnlab scales |velocity| by ``SPEED_SCALE`` = 200 (MountainCar's top speed is 0.07; the
energy-pumping policy, push the way the car moves, averages 4.5 over its ~120-step episodes, at most 5.6 over 20
seeds: "around 6"; 002's learned A and B scored 13.8 and 13.3, i.e. 3.3-3.8 of speed plus the flag), and adds
``FLAG_BONUS`` = 10 on the step that reaches the flag. The shaped reward (``env.reward = study2-speed``) is the
same per-step quantity: 200 |v| on every step, plus 10 on the flag.
"""

from __future__ import annotations

import numpy as np

from dqnlab.envs.family import EnvIdIs, MetricsFamily, Panel, StepData

ENV_ID = "MountainCar-v0"
SPEED_SCALE = 200.0
FLAG_BONUS = 10.0


def study2_speed_reward(next_obs: np.ndarray, terminated: np.ndarray) -> np.ndarray:
    """Study 002's MountainCar reward per step: 200 |velocity| after the step, plus 10 on reaching the flag."""
    return (SPEED_SCALE * np.abs(next_obs[:, 1]) + FLAG_BONUS * terminated).astype(np.float32)


class MountainCarTally:
    """Each copy's summed scaled speed and highest car position in its current episode."""

    arrays = ("speed_sums", "max_positions")

    def __init__(self, num_envs: int, n_actions: int = 0):
        self.speed_sums = np.zeros(num_envs, dtype=np.float64)
        self.max_positions = np.full(num_envs, -np.inf)

    def add(self, valid: np.ndarray, step: StepData) -> None:
        obs = step.next_obs
        self.speed_sums += np.where(valid, SPEED_SCALE * np.abs(obs[:, 1]), 0.0)
        self.max_positions = np.where(valid, np.maximum(self.max_positions, obs[:, 0]), self.max_positions)

    def end(self, index: np.ndarray, lengths: np.ndarray, step: StepData) -> dict[str, np.ndarray]:
        flag = np.asarray(step.terminated)[index]
        out = {"score": self.speed_sums[index] / np.maximum(lengths, 1) + FLAG_BONUS * flag,
               "max_position": self.max_positions[index].copy()}
        self.speed_sums[index] = 0.0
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
