"""Episode statistics for a vector environment, tracked in NumPy arrays, and the scores an episode is judged by.

Every episode has a ``return`` (the environment's own reward, summed), a ``train_return`` (the reward the agent
learned from, summed: it differs under reward shaping) and a ``score``: study 002's score on MountainCar-v0 (below),
the return everywhere else. The records keep the three apart, so that a run trained on a shaped reward is still
judged by the game's own measure.

Study 002's MountainCar: "the score of a game was the average overall speed of the car plus [10] if it made it to
the top of the mountain", with the speed scaled so that "the maximum average speed the car could acquire through a
game was around 6". dqnlab scales |velocity| by ``SPEED_SCALE`` = 200 (MountainCar's top speed is 0.07; the
energy-pumping policy, push the way the car moves, averages 4.5 over its ~120-step episodes, at most 5.6 over 20
seeds: "around 6"; 002's learned A and B scored 13.8 and 13.3, i.e. 3.3-3.8 of speed plus the flag), and adds
``FLAG_BONUS`` = 10 on the step that reaches the flag. The shaped reward (``env.reward = seed2-speed``) is the
same per-step quantity: 200 |v| on every step, plus 10 on the flag.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

SPEED_SCALE = 200.0
FLAG_BONUS = 10.0
SCORED_ENVS = ("MountainCar-v0",)  # envs whose score is not their return


def seed2_speed_reward(next_obs: np.ndarray, terminated: np.ndarray) -> np.ndarray:
    """Study 002's MountainCar reward per step: 200 |velocity| after the step, plus 10 on reaching the flag."""
    return (SPEED_SCALE * np.abs(next_obs[:, 1]) + FLAG_BONUS * terminated).astype(np.float32)


@dataclass
class Ended:
    """The episodes that ended on one vector step: which copies, and each episode's tallies."""

    index: np.ndarray
    returns: np.ndarray
    lengths: np.ndarray
    train_returns: np.ndarray
    scores: np.ndarray
    max_positions: np.ndarray | None  # MountainCar: the highest car position of the episode (002's figures)
    variability: np.ndarray | None = None  # count of the most common action / actions (001's Figure 11)
    top_actions: np.ndarray | None = None  # the most common action's index (QWOP: 001's letter, A = 0)
    infos: dict[str, np.ndarray] | None = None  # the env's own end-of-episode info (QWOP: distance, time, fell...;
    # CrowdNav: success, collision, timeout)

    def rows(self) -> list[dict[str, float | int | None]]:
        mp, var, top = self.max_positions, self.variability, self.top_actions
        rows = []
        for i in range(len(self.index)):
            row = {"return": float(self.returns[i]), "length": int(self.lengths[i]),
                   "train_return": float(self.train_returns[i]), "score": float(self.scores[i]),
                   "max_position": None if mp is None else float(mp[i]),
                   "variability": None if var is None else round(float(var[i]), 4),
                   "top_action": None if top is None else int(top[i])}
            for key, values in (self.infos or {}).items():
                row[key] = values[i].item() if hasattr(values[i], "item") else values[i]
            rows.append(row)
        return rows


class EpisodeStats:
    """Running tallies of each copy's current episode; ``update`` hands back the episodes that ended."""

    ARRAYS = ("returns", "lengths", "train_returns", "speed_sums", "max_positions", "action_counts")
    # recorded at an episode's end where the env reports them: QWOP's distance, race time, fell, finished;
    # CrowdNav's time, success, collision, timeout (its path_length and discomfort_steps too when asked for: the
    # evaluator)
    INFO_KEYS = ("distance", "time", "fell", "finished", "success", "collision", "timeout")

    def __init__(self, num_envs: int, env_id: str = "", n_actions: int = 0,
                 info_keys: tuple[str, ...] | None = None):
        self.info_keys = self.INFO_KEYS if info_keys is None else info_keys
        self.mountaincar = env_id in SCORED_ENVS
        self.action_counts = np.zeros((num_envs, max(n_actions, 1)), dtype=np.int64)
        self.count_actions = n_actions > 0
        self.returns = np.zeros(num_envs, dtype=np.float64)
        self.lengths = np.zeros(num_envs, dtype=np.int64)
        self.train_returns = np.zeros(num_envs, dtype=np.float64)
        self.speed_sums = np.zeros(num_envs, dtype=np.float64)
        self.max_positions = np.full(num_envs, -np.inf)

    def update(self, reward: np.ndarray, done: np.ndarray, valid: np.ndarray, *,
               train_reward: np.ndarray | None = None, next_obs: np.ndarray | None = None,
               terminated: np.ndarray | None = None, actions: np.ndarray | None = None,
               infos: dict | None = None) -> Ended:
        """Add one vector step. ``valid`` is False for the reset step of NEXT_STEP autoreset, which belongs to no
        episode. ``train_reward``: the reward learned from, where it differs from ``reward``; ``next_obs`` and
        ``terminated`` are needed for MountainCar's score; ``actions`` for the action counts (when counting);
        ``infos``: the vector env's info, whose INFO_KEYS are kept for the episodes that ended."""
        self.returns += np.where(valid, reward, 0.0)
        self.train_returns += np.where(valid, reward if train_reward is None else train_reward, 0.0)
        self.lengths += valid
        if self.count_actions and actions is not None:
            rows = np.flatnonzero(valid)
            np.add.at(self.action_counts, (rows, np.asarray(actions)[rows]), 1)
        if self.mountaincar:
            self.speed_sums += np.where(valid, SPEED_SCALE * np.abs(next_obs[:, 1]), 0.0)
            self.max_positions = np.where(valid, np.maximum(self.max_positions, next_obs[:, 0]), self.max_positions)
        ended = np.flatnonzero(done & valid)
        lengths = self.lengths[ended].copy()
        returns = self.returns[ended].copy()
        if self.mountaincar:
            flag = np.asarray(terminated)[ended]
            scores = self.speed_sums[ended] / np.maximum(lengths, 1) + FLAG_BONUS * flag
            max_pos = self.max_positions[ended].copy()
        else:
            scores, max_pos = returns.copy(), None
        out = Ended(ended, returns, lengths, self.train_returns[ended].copy(), scores, max_pos)
        if self.count_actions:
            counts = self.action_counts[ended]
            out.variability = counts.max(axis=1) / np.maximum(lengths, 1)
            out.top_actions = counts.argmax(axis=1)
        if infos and ended.size:  # only on the steps that end an episode: this runs on every step
            out.infos = {k: np.asarray(infos[k])[ended] for k in self.info_keys
                         if k in infos and np.asarray(infos.get(f"_{k}", np.ones(len(done), bool)))[ended].all()}
        self._clear(ended)
        return out

    def _clear(self, index) -> None:
        self.returns[index] = 0.0
        self.lengths[index] = 0
        self.train_returns[index] = 0.0
        self.speed_sums[index] = 0.0
        self.max_positions[index] = -np.inf
        self.action_counts[index] = 0

    def reset(self) -> None:
        self._clear(slice(None))

    def state_arrays(self) -> dict[str, np.ndarray]:
        return {name: getattr(self, name).copy() for name in self.ARRAYS}

    def load_state_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        """Tallies saved by ``state_arrays``; checkpoints older than the score keep only returns and lengths."""
        for name in self.ARRAYS:
            if name in arrays:
                getattr(self, name)[:] = arrays[name]
