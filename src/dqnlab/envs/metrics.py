"""What each environment family adds to a run's records, declared once: its episode metrics, its evaluation
metrics, its CSV columns and its report panels. Stats (``EpisodeStats``), logs (``metrics.csv``, ``evals.csv``),
the evaluator, the report and ``dqnlab eval`` read these declarations; none of them names an environment.

A family is a ``MetricsFamily``; ``registry()`` lists them in the order their columns and panels appear, and
``families_for(env)`` picks those that apply to a run's ``EnvConfig``. A new environment's metrics take one file
beside the environment (see ``dqnlab.envs.qwop.metrics``) and one line in ``registry()``.

Where the families apply:

- ``base`` every run: return, length, score (the return, unless a family scores the episode), train_return; the
  evaluation's mean, std, min, max of the returns and the mean and std of the scores;
- ``actions`` every run's training episodes: action variability (the most common action's share of the episode,
  study 001's Figure 11) and that action's index;
- ``mountaincar``, ``qwop``, ``crowdnav``: their environment id (see their modules);
- ``values`` (study 000's figures): a report panel only, shown where ``values.csv`` exists.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from functools import cache
from typing import Any

import numpy as np

from dqnlab.config import EnvConfig
from dqnlab.envs.family import EvalField, MetricsFamily, Panel, StepData, Summary, Tally


def _always(env: EnvConfig) -> bool:
    return True


BASE = MetricsFamily(
    name="base",
    applies=_always,
    # the run loop's own columns (episode, step, epsilon, loss, wall_s) with the episode's tallies
    metrics_columns=("episode", "step", "return", "length", "epsilon", "loss", "wall_s", "score", "train_return"),
    eval_fields=tuple(EvalField(k) for k in ("step", "mean", "std", "min", "max", "episodes", "train_wall_s",
                                              "score_mean", "score_std")),
)


class ActionTally:
    """How often each action was taken in each copy's current episode."""

    arrays = ("action_counts",)

    def __init__(self, num_envs: int, n_actions: int):
        self.action_counts = np.zeros((num_envs, n_actions), dtype=np.int64)

    def add(self, valid: np.ndarray, step: StepData) -> None:
        if step.actions is not None:
            rows = np.flatnonzero(valid)
            np.add.at(self.action_counts, (rows, np.asarray(step.actions)[rows]), 1)

    def end(self, index: np.ndarray, lengths: np.ndarray, step: StepData) -> dict[str, np.ndarray]:
        counts = self.action_counts[index]
        out = {"variability": np.round(counts.max(axis=1) / np.maximum(lengths, 1), 4),
               "top_action": counts.argmax(axis=1)}
        self.action_counts[index] = 0
        return out


ACTIONS = MetricsFamily(
    name="actions",
    applies=_always,
    metrics_columns=("variability", "top_action"),
    tally=lambda num_envs, n_actions: ActionTally(num_envs, n_actions) if n_actions > 0 else None,
)

VALUES = MetricsFamily(
    name="values",
    applies=_always,
    panels=(Panel(
        "Episode lengths, values and exploration (study 000)", "study0",
        {"study0_length.png": "episode length per training episode",
         "study0_values.png": "predicted Q of the action taken against the observed discounted return; points on "
                             "the dashed line are predicted exactly",
         "study0_epsilon_loss.png": "epsilon and the loss at each episode's end, over env steps"},
        file="values.csv"),),
)


@cache
def registry() -> tuple[MetricsFamily, ...]:
    """Every family, in the order their columns and report panels appear."""
    from dqnlab.envs.crowdnav.metrics import CROWDNAV
    from dqnlab.envs.mountaincar import MOUNTAINCAR
    from dqnlab.envs.qwop.metrics import QWOP

    return (BASE, MOUNTAINCAR, ACTIONS, QWOP, CROWDNAV, VALUES)


def families_for(env: EnvConfig) -> tuple[MetricsFamily, ...]:
    """The families that apply to a run of ``env``, in registry order."""
    return tuple(f for f in registry() if f.applies(env))


def _columns(names: Sequence[Sequence[str]]) -> list[str]:
    return list(dict.fromkeys(c for cols in names for c in cols))


def metrics_columns(env: EnvConfig) -> list[str]:
    """The columns of ``metrics.csv`` for a run of ``env``: those of the families that apply."""
    return _columns([f.metrics_columns for f in families_for(env)])


def evals_columns(env: EnvConfig) -> list[str]:
    """The columns of ``evals.csv`` for a run of ``env``: those of the families that apply."""
    return _columns([f.evals_columns for f in families_for(env)])


def episode_info_keys(families: Sequence[MetricsFamily]) -> tuple[str, ...]:
    """The end-of-episode info a training run keeps: the families' ``info_keys``."""
    return tuple(_columns([f.info_keys for f in families]))


def eval_info_keys(families: Sequence[MetricsFamily]) -> tuple[str, ...]:
    """The end-of-episode info an evaluation keeps: the families' ``info_keys`` and ``eval_info_keys``."""
    return tuple(_columns([(*f.info_keys, *f.eval_info_keys) for f in families]))


def summarize(infos: Mapping[str, list], lengths: Sequence[int]) -> Summary:
    """The families' evaluation metrics of these episodes (their ``evals.csv`` fields), for each family whose
    ``summary_needs`` are all in ``infos``; {} where none is. The evaluator keeps only the info of the families
    that apply, so these are the families of the run."""
    out: Summary = {}
    for f in registry():
        if f.summarize is not None and all(k in infos for k in f.summary_needs):
            out.update(f.summarize(infos, lengths))
    return out


def eval_lines(summary: Mapping[str, Any]) -> list[str]:
    """``dqnlab eval``'s lines of the families' metrics: one per family with a labelled field in ``summary``."""
    lines = []
    for f in registry():
        shown = [e.text(summary[e.key]) for e in f.eval_fields if e.label and e.key in summary]
        if shown:
            lines.append("  " + "  ".join(shown))
    return lines


def report_panels() -> tuple[Panel, ...]:
    """Every family's report panels, in registry order (each shown where its data is)."""
    return tuple(p for f in registry() for p in f.panels)


__all__ = ["MetricsFamily", "Panel", "EvalField", "Tally", "StepData", "registry", "families_for",
           "metrics_columns", "evals_columns", "episode_info_keys", "eval_info_keys", "summarize", "eval_lines",
           "report_panels", "BASE", "ACTIONS", "VALUES"]
