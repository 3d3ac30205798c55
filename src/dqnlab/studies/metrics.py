"""What measures a claim: functions of one run folder, by name (``METRICS``).

Each metric reads the files the loop writes (``summary.json``, ``metrics.csv`` with a row per training episode,
``values.csv`` with study 000's predicted and observed returns) and gives one number for the run, a
``Measured``; a run that cannot give one (it ended before the episodes asked for, a file is missing) raises
``NoValue`` with the reason. Episodes are counted from 1, windows ``[first, last]`` include both ends (``last``
None: to the run's last episode). A metric is a function and one line in ``METRICS``.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

LETTERS = "ABCDEFGHIJKLMNOP"  # study 001's names of the 16 key combinations, A = none ... J = Q+P ... P = all


class NoValue(Exception):
    """The run cannot give this metric a value; the message says why."""


@dataclass(frozen=True)
class Measured:
    """One run's value of a metric; ``censored``: a bound, not the value (a stop that never came is counted at
    the run's last episode)."""

    value: float
    censored: bool = False


class RunFiles:
    """A run folder's files, read once each and only when a metric asks."""

    def __init__(self, run_dir: str | Path):
        self.dir = Path(run_dir)

    def _read(self, name: str) -> str:
        try:
            return (self.dir / name).read_text()
        except OSError:
            raise NoValue(f"{self.dir.name}: no {name}") from None

    @cached_property
    def summary(self) -> dict[str, Any]:
        return json.loads(self._read("summary.json"))

    def _csv(self, name: str) -> list[dict[str, str]]:
        return list(csv.DictReader(self._read(name).splitlines()))

    @cached_property
    def episodes(self) -> list[dict[str, str]]:
        """metrics.csv: a row per training episode, in order."""
        return self._csv("metrics.csv")

    @cached_property
    def values(self) -> list[dict[str, str]]:
        """values.csv: a row per step, the predicted Q of the action taken and the discounted return."""
        return self._csv("values.csv")

    def window(self, first: int, last: int | None) -> list[dict[str, str]]:
        """The training episodes numbered ``first`` to ``last`` (both included); NoValue if the run never
        reached episode ``first``."""
        if first < 1 or (last is not None and last < first):
            raise ValueError(f"episode window [{first}, {last}]: give 1 <= first <= last")
        rows = [r for r in self.episodes if int(r["episode"]) >= first and (last is None or int(r["episode"]) <= last)]
        if not rows:
            raise NoValue(f"the run ended after {len(self.episodes)} episodes, before episode {first}")
        return rows

    def column(self, rows: list[dict[str, str]], name: str) -> np.ndarray:
        """A metrics.csv column as floats (True / False as 1 / 0); NoValue where the run does not write it."""
        if rows and name not in rows[0]:
            raise NoValue(f"metrics.csv has no column {name!r} (its columns: {', '.join(rows[0])})")
        out = []
        for r in rows:
            text = r[name]
            out.append(1.0 if text == "True" else 0.0 if text == "False" else float(text) if text else math.nan)
        return np.asarray(out, dtype=np.float64)


def _summary_value(run: RunFiles, key: str) -> Measured:
    value = run.summary.get(key)
    if value is None:
        raise NoValue(f"summary.json has no {key} (no evaluation ran)")
    return Measured(float(value))


def final_score(run: RunFiles) -> Measured:
    """The final greedy evaluation's mean score (002's score on MountainCar; elsewhere the return)."""
    return _summary_value(run, "final_eval_score")


def final_return(run: RunFiles) -> Measured:
    """The final greedy evaluation's mean return (the environment's own reward)."""
    return _summary_value(run, "final_eval_mean")


def _stop_fired(run: RunFiles) -> bool:
    """Whether the run ended on its stop rule (a streak of wins), not on its budget (train.total_steps or
    train.max_episodes: "reached train....")."""
    reason = run.summary.get("stop_reason") or ""
    return bool(reason) and not reason.startswith("reached train.")


def stop_episode(run: RunFiles) -> Measured:
    """The training episode at which the run's stop rule fired (002: the 20th win in a row); a run that never
    stopped is counted at its last episode, as a lower bound (censored)."""
    return Measured(float(run.summary["episodes"]), censored=not _stop_fired(run))


def stopped(run: RunFiles) -> Measured:
    """1 if the run's stop rule fired, 0 if it ran to its budget; over seeds, the mean is the share that stopped."""
    return Measured(float(_stop_fired(run)))


def window_mean(run: RunFiles, column: str, first: int = 1, last: int | None = None) -> Measured:
    """The mean of a metrics.csv column over the training episodes ``first`` to ``last``."""
    x = run.column(run.window(first, last), column)
    return Measured(float(np.nanmean(x)))


def window_mean_return(run: RunFiles, first: int = 1, last: int | None = None) -> Measured:
    """The mean training return over the episodes ``first`` to ``last``."""
    return window_mean(run, "return", first, last)


def return_rise(run: RunFiles, early: tuple[int, int] = (1, 40), late: tuple[int, int] = (101, 140)) -> Measured:
    """How much the mean training return of the episodes ``late`` exceeds that of the episodes ``early``."""
    return Measured(window_mean_return(run, *late).value - window_mean_return(run, *early).value)


def dominant_action_share(run: RunFiles, first: int = 1, last: int | None = None,
                          over: str = "combinations") -> Measured:
    """001's action variability: the most common action's share of an episode, averaged over the episodes
    ``first`` to ``last``; over the 9 key combinations that differ (``combinations``), or the 16 indices
    (``actions``, 001's own count, where J and N are two)."""
    columns = {"combinations": "combination_variability", "actions": "variability"}
    if over not in columns:
        raise ValueError(f"over = {over!r}: give combinations or actions")
    return window_mean(run, columns[over], first, last)


def top_action_share(run: RunFiles, action: str = "J", first: int = 1, last: int | None = None) -> Measured:
    """The share of the episodes ``first`` to ``last`` whose most pressed key combination is ``action`` (001's
    letters: A = none ... J = Q+P ... P = all four; J and N, the same keys as the game plays them, count as J)."""
    if action not in LETTERS:
        raise ValueError(f"action = {action!r}: give one of 001's letters {LETTERS[0]}..{LETTERS[-1]}")
    top = run.column(run.window(first, last), "top_combination")
    return Measured(float(np.mean(top == LETTERS.index(action))))


def cap_share(run: RunFiles, cap: int = 500, first: int = 1, last: int | None = None) -> Measured:
    """The share of the episodes ``first`` to ``last`` that lasted ``cap`` actions (001: all 500)."""
    lengths = run.column(run.window(first, last), "length")
    return Measured(float(np.mean(lengths >= cap)))


def goal_episodes(run: RunFiles, first: int = 1, last: int | None = 140) -> Measured:
    """How many of the training episodes ``first`` to ``last`` reached the goal (CrowdNav's ``success``)."""
    return Measured(float(np.sum(run.column(run.window(first, last), "success") > 0)))


def _episode_errors(run: RunFiles) -> dict[int, float]:
    """Per episode of values.csv: the mean |predicted - observed| over its steps, relative to the mean |observed|
    (at least 1, so that near-zero returns do not blow it up)."""
    sums: dict[int, list[float]] = {}
    for r in run.values:
        e = sums.setdefault(int(r["episode"]), [0.0, 0.0, 0.0])
        q, g = float(r["q_taken"]), float(r["return"])
        e[0] += abs(q - g)
        e[1] += abs(g)
        e[2] += 1
    return {ep: (err / n) / max(ret / n, 1.0) for ep, (err, ret, n) in sums.items()}


def value_pattern(run: RunFiles, early: int = 20, good_error: float = 0.5, spike_factor: float = 3.0,
                  confusion_window: int = 20, confusion_factor: float = 2.0, last: int = 20,
                  learned_share: float = 0.75) -> Measured:
    """1 if the run shows 000's pattern, else 0: predictions good (the mean relative error of the first
    ``early`` episodes' values at most ``good_error``); a sudden spike (a later episode at least ``spike_factor``
    times the median length of the first ``early``); a moment of confusion (within ``confusion_window`` episodes
    after the spike, an episode whose relative error is at least ``confusion_factor`` times the early one); then
    learning (the median length of the last ``last`` episodes at least ``learned_share`` of the spike's)."""
    lengths = run.column(run.episodes, "length")
    if lengths.size < early + last + 1:
        raise NoValue(f"the run has {lengths.size} episodes; the pattern needs more than {early + last}")
    errors = _episode_errors(run)
    err = np.array([errors.get(i + 1, math.nan) for i in range(lengths.size)])
    early_error = float(np.nanmean(err[:early]))
    if not early_error <= good_error:
        return Measured(0.0)
    later = np.flatnonzero(lengths[early:] >= spike_factor * np.median(lengths[:early]))
    if later.size == 0:
        return Measured(0.0)
    spike = early + int(later[0])
    after = err[spike + 1: spike + 1 + confusion_window]
    if not (after.size and np.nanmax(after) >= confusion_factor * early_error):
        return Measured(0.0)
    return Measured(float(np.median(lengths[-last:]) >= learned_share * lengths[spike]))


METRICS: dict[str, Callable[..., Measured]] = {
    "final_score": final_score,
    "final_return": final_return,
    "stop_episode": stop_episode,
    "stopped": stopped,
    "window_mean": window_mean,
    "window_mean_return": window_mean_return,
    "return_rise": return_rise,
    "dominant_action_share": dominant_action_share,
    "top_action_share": top_action_share,
    "cap_share": cap_share,
    "goal_episodes": goal_episodes,
    "value_pattern": value_pattern,
}


def measure(name: str, run_dir: str | Path, params: dict[str, Any] | None = None) -> Measured:
    """The metric ``name`` of one run folder (NoValue when the run cannot give it)."""
    return METRICS[name](RunFiles(run_dir), **(params or {}))


__all__ = ["METRICS", "LETTERS", "Measured", "NoValue", "RunFiles", "measure", "final_score", "final_return",
           "stop_episode", "stopped", "window_mean", "window_mean_return", "return_rise", "dominant_action_share",
           "top_action_share", "cap_share", "goal_episodes", "value_pattern"]
