"""dqnlab/QWOP-v0's metrics (study 001): each training episode's distance, race time (physics seconds and the
game's clock), fell and finished, from the env's info at the episode's end, and its action variability over the 9
key combinations that differ; the evaluation's mean and best distance, the shares that finished and fell, the
fastest finishing race time (on the game's clock, and in physics seconds); the report's study 001 figures and
greedy distance."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from dqnlab.envs.family import EnvIdIs, EvalField, MetricsFamily, Panel, StepData, Summary
from dqnlab.envs.qwop import ENV_ID

INFO_KEYS = ("distance", "time", "game_time", "fell", "finished")
# The 16 actions' key combinations as the game plays them (Q wins over W, O over P): for action i, the index among
# the 9 that differ (in 001's order: A B C E F G I J K), and each of those 9's first 16-action index (its letter).
_DISTINCT = (0, 1, 2, 4, 5, 6, 8, 9, 10)


def _played(i: int) -> int:
    q, w, o, p = (i >> 3) & 1, (i >> 2) & 1, (i >> 1) & 1, i & 1
    return (q << 3) | ((w & ~q & 1) << 2) | (o << 1) | (p & ~o & 1)


COMBINATION_OF_16 = np.array([_DISTINCT.index(_played(i)) for i in range(16)], dtype=np.int64)
LETTER_OF_COMBINATION = np.array(_DISTINCT, dtype=np.int64)


class CombinationTally:
    """How often each of the 9 distinct key combinations was pressed in each copy's current episode: J (Q+P) and
    N (Q+W+P) count as one. The 9-action env's actions are those combinations already."""

    arrays = ("combination_counts",)

    def __init__(self, num_envs: int, n_actions: int):
        self.combination_of = COMBINATION_OF_16 if n_actions == 16 else np.arange(len(_DISTINCT))
        self.combination_counts = np.zeros((num_envs, len(_DISTINCT)), dtype=np.int64)

    def add(self, valid: np.ndarray, step: StepData) -> None:
        if step.actions is not None:
            rows = np.flatnonzero(valid)
            np.add.at(self.combination_counts, (rows, self.combination_of[np.asarray(step.actions)[rows]]), 1)

    def end(self, index: np.ndarray, lengths: np.ndarray, step: StepData) -> dict[str, np.ndarray]:
        counts = self.combination_counts[index]
        out = {"combination_variability": np.round(counts.max(axis=1) / np.maximum(lengths, 1), 4),
               "top_combination": LETTER_OF_COMBINATION[counts.argmax(axis=1)]}
        self.combination_counts[index] = 0
        return out


def _tally(num_envs: int, n_actions: int) -> CombinationTally | None:
    return CombinationTally(num_envs, n_actions) if n_actions in (16, 9) else None


def summarize(infos: Mapping[str, list], lengths: Sequence[int]) -> Summary:
    """Mean and best distance, the share that finished and that fell, the fastest finishing race time on the
    game's clock and in physics seconds (None when none finished)."""
    out: Summary = {}
    d = np.asarray(infos["distance"], dtype=float)
    out["distance_mean"], out["distance_max"] = float(d.mean()), float(d.max())
    for key in ("finished", "fell"):
        if key in infos:
            out[key] = float(np.mean(np.asarray(infos[key], dtype=bool)))
    if "finished" in infos and "time" in infos:
        done = np.asarray(infos["finished"], dtype=bool)
        times = np.asarray(infos["time"], dtype=float)[done]
        out["finish_time"] = float(times.min()) if times.size else None
        # the game's clock counts 1/30 s a 0.04 s physics step (an info from before game_time: time / 1.2)
        game = np.asarray(infos["game_time"], dtype=float)[done] if "game_time" in infos else times / 1.2
        out["finish_game_time"] = float(game.min()) if game.size else None
    return out


QWOP = MetricsFamily(
    name="qwop",
    applies=EnvIdIs(ENV_ID),
    metrics_columns=(*INFO_KEYS, "combination_variability", "top_combination"),
    info_keys=INFO_KEYS,
    tally=_tally,
    eval_fields=(EvalField("distance_mean", "distance", ".1f", " m"), EvalField("distance_max", "best", ".1f", " m"),
                 EvalField("finished", "finished", ".0%"), EvalField("fell", "fell", ".0%"),
                 EvalField("finish_game_time", "fastest", ".2f", " s on the game's clock"),
                 EvalField("finish_time")),
    summarize=summarize,
    summary_needs=("distance",),
    panels=(
        Panel("Actions and distance (study 001)", "study1",
              "action variability (the most common action's share of the episode, over the 16 actions and over "
              "the 9 key combinations that differ; letters: the most common action), actions executed and distance "
              "run, per training episode", column="distance"),
        Panel("QWOP: greedy distance and race time", "qwop_evals",
              "greedy evaluations against env steps: the distance run (finish at 100 m) and, where the episodes "
              "finished, the fastest race time on the game's clock (physics time / 1.2; the human record: 45.53 s)",
              file="evals.csv", column="distance_mean"),
    ),
)
