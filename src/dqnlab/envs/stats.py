"""Episode statistics for a vector environment, tracked in NumPy arrays, and the scores an episode is judged by.

Every episode has a ``return`` (the environment's own reward, summed), a ``train_return`` (the reward the agent
learned from, summed: it differs under reward shaping) and a ``score``: the return, unless a metrics family scores
the episode (study 002's score on MountainCar-v0: ``dqnlab.envs.mountaincar``). The records keep the three apart,
so that a run trained on a shaped reward is still judged by the game's own measure. What else an episode records
comes from the metrics families of the run (``dqnlab.envs.metrics``): their tallies and the env's info at the
episode's end.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from dqnlab.envs.metrics import MetricsFamily, StepData, Tally, episode_info_keys
from dqnlab.envs.mountaincar import FLAG_BONUS, study2_speed_reward

__all__ = ["EpisodeStats", "Ended", "FLAG_BONUS", "study2_speed_reward"]


@dataclass
class Ended:
    """The episodes that ended on one vector step: which copies, and each episode's tallies."""

    index: np.ndarray
    returns: np.ndarray
    lengths: np.ndarray
    train_returns: np.ndarray
    scores: np.ndarray
    columns: dict[str, np.ndarray] = field(default_factory=dict)  # the families' tallies (max_position, ...)
    infos: dict[str, np.ndarray] | None = None  # the env's own end-of-episode info the families keep

    def rows(self) -> list[dict[str, float | int | bool | None]]:
        """One metrics.csv row (less the loop's own columns) per episode."""
        rows = []
        extra = {**self.columns, **(self.infos or {})}
        for i in range(len(self.index)):
            row = {"return": float(self.returns[i]), "length": int(self.lengths[i]),
                   "train_return": float(self.train_returns[i]), "score": float(self.scores[i])}
            for key, values in extra.items():
                row[key] = values[i].item() if hasattr(values[i], "item") else values[i]
            rows.append(row)
        return rows


class EpisodeStats:
    """Running tallies of each copy's current episode; ``update`` hands back the episodes that ended.

    ``families``: the metrics families of the run (``dqnlab.envs.metrics.families_for``); ``n_actions`` > 0 lets
    the families that count actions count them; ``info_keys``: the env's end-of-episode info to keep (by default
    the families' ``info_keys``)."""

    BASE_ARRAYS = ("returns", "lengths", "train_returns")

    def __init__(self, num_envs: int, families: Sequence[MetricsFamily] = (), n_actions: int = 0,
                 info_keys: tuple[str, ...] | None = None):
        self.info_keys = episode_info_keys(families) if info_keys is None else info_keys
        self.tallies: list[Tally] = [t for f in families if f.tally is not None
                                     and (t := f.tally(num_envs, n_actions)) is not None]
        self.scored = any(f.scores for f in families)  # a family's score, not the return
        self.returns = np.zeros(num_envs, dtype=np.float64)
        self.lengths = np.zeros(num_envs, dtype=np.int64)
        self.train_returns = np.zeros(num_envs, dtype=np.float64)

    def update(self, reward: np.ndarray, done: np.ndarray, valid: np.ndarray, *,
               train_reward: np.ndarray | None = None, next_obs: np.ndarray | None = None,
               terminated: np.ndarray | None = None, actions: np.ndarray | None = None,
               infos: dict | None = None) -> Ended:
        """Add one vector step. ``valid`` is False for the reset step of NEXT_STEP autoreset, which belongs to no
        episode. ``train_reward``: the reward learned from, where it differs from ``reward``; ``next_obs``,
        ``terminated`` and ``actions``: what the families' tallies read (MountainCar's score, the action counts);
        ``infos``: the vector env's info, whose ``info_keys`` are kept for the episodes that ended."""
        self.returns += np.where(valid, reward, 0.0)
        self.train_returns += np.where(valid, reward if train_reward is None else train_reward, 0.0)
        self.lengths += valid
        step = StepData(next_obs=next_obs, terminated=terminated, actions=actions)
        for tally in self.tallies:
            tally.add(valid, step)
        ended = np.flatnonzero(done & valid)
        lengths = self.lengths[ended].copy()
        returns = self.returns[ended].copy()
        columns: dict[str, np.ndarray] = {}
        for tally in self.tallies:
            columns.update(tally.end(ended, lengths, step))
        scores = columns.pop("score", None)
        out = Ended(ended, returns, lengths, self.train_returns[ended].copy(),
                    returns.copy() if scores is None else scores, columns)
        if infos and ended.size:  # only on the steps that end an episode: this runs on every step
            out.infos = {k: np.asarray(infos[k])[ended] for k in self.info_keys
                         if k in infos and np.asarray(infos.get(f"_{k}", np.ones(len(done), bool)))[ended].all()}
        self.returns[ended] = 0.0
        self.lengths[ended] = 0
        self.train_returns[ended] = 0.0
        return out

    def _holders(self) -> dict[str, object]:
        """Which object holds each saved array: the base tallies here, the families' in their tallies."""
        return {**{name: self for name in self.BASE_ARRAYS},
                **{name: tally for tally in self.tallies for name in tally.arrays}}

    def state_arrays(self) -> dict[str, np.ndarray]:
        return {name: getattr(holder, name).copy() for name, holder in self._holders().items()}

    def load_state_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        """Tallies saved by ``state_arrays``; checkpoints older than the score keep only returns and lengths, and
        those of older versions all six arrays whichever families applied (the ones no family here keeps are
        left out)."""
        for name, holder in self._holders().items():
            if name in arrays:
                getattr(holder, name)[:] = arrays[name]
