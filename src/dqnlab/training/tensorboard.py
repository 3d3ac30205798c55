"""TensorBoard event files for a run (``train.tensorboard = true``): ``run_dir/tb/``, one scalar per record.

Scalars, all against the env step (``row["step"]``):

    episode/return, episode/length, episode/score (when the row has one)   per training episode (metrics.csv)
    train/epsilon, train/loss (once learning has started)                  per training episode
    eval/mean, eval/score_mean (when the row has one)                      per greedy evaluation (evals.csv)

The ``tensorboard`` package is an optional extra (``pip install 'dqnlab[tensorboard]'``); without it the
constructor raises a ConfigError saying so, before anything is written.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from dqnlab.config import ConfigError

TB_DIR = "tb"
MISSING_MESSAGE = "train.tensorboard = true needs the tensorboard package: pip install 'dqnlab[tensorboard]'"

EPISODE_SCALARS = {"return": "episode/return", "length": "episode/length", "score": "episode/score",
                   "epsilon": "train/epsilon", "loss": "train/loss"}
EVAL_SCALARS = {"mean": "eval/mean", "score_mean": "eval/score_mean"}


def _number(value: Any) -> float | None:
    """A finite float, or None for a missing, empty or non-finite value."""
    if value is None or value == "":
        return None
    try:
        x = float(value)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def require_tensorboard() -> None:
    """ConfigError, before a run writes anything, where the tensorboard package is missing."""
    try:
        import tensorboard  # noqa: F401
    except ImportError:
        raise ConfigError(MISSING_MESSAGE) from None


class TensorBoardLog:
    """Writes a run's episodes and evaluations as TensorBoard scalars under ``run_dir/tb/``."""

    def __init__(self, run_dir: str | Path):
        try:
            from torch.utils.tensorboard import SummaryWriter
        except ImportError:
            raise ConfigError(MISSING_MESSAGE) from None
        self.log_dir = Path(run_dir) / TB_DIR
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self._writer = SummaryWriter(log_dir=str(self.log_dir))

    def _scalars(self, row: dict[str, Any], names: dict[str, str]) -> None:
        step = int(row["step"])
        for key, tag in names.items():
            value = _number(row.get(key))
            if value is not None:
                self._writer.add_scalar(tag, value, global_step=step)

    def episode(self, row: dict[str, Any]) -> None:
        """One training episode: a metrics.csv row (episode, step, return, length, epsilon, loss, score...)."""
        self._scalars(row, EPISODE_SCALARS)

    def evaluation(self, row: dict[str, Any]) -> None:
        """One greedy evaluation: an evals.csv row (step, mean, score_mean...)."""
        self._scalars(row, EVAL_SCALARS)

    def flush(self) -> None:
        self._writer.flush()

    def close(self) -> None:
        self._writer.close()

    def __enter__(self) -> TensorBoardLog:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


__all__ = ["TensorBoardLog", "TB_DIR", "MISSING_MESSAGE"]
