"""The types an environment family declares its metrics with (``MetricsFamily`` and its parts). Kept apart from
``dqnlab.envs.metrics`` (the registry, which imports every family) so that a family's module imports these and
nothing imports back."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from dqnlab.config import EnvConfig

Summary = dict[str, float | int | None]


@dataclass(frozen=True)
class StepData:
    """What a tally may read of one vector step: the observations after it, which copies terminated, the actions."""

    next_obs: np.ndarray | None = None
    terminated: np.ndarray | None = None
    actions: np.ndarray | None = None


class Tally(Protocol):
    """Per-copy running sums a family keeps through each episode (NumPy arrays of ``num_envs`` rows). The arrays
    named in ``arrays`` are saved in checkpoints (as ``ep.<name>``) and restored on resume."""

    arrays: tuple[str, ...]

    def add(self, valid: np.ndarray, step: StepData) -> None:
        """Add one vector step; ``valid`` is False for the copies whose step is an autoreset, not a transition."""

    def end(self, index: np.ndarray, lengths: np.ndarray, step: StepData) -> dict[str, np.ndarray]:
        """The family's columns (name -> values) for the episodes of copies ``index`` that ended on this step,
        whose lengths are ``lengths``; clears those copies' sums."""


@dataclass(frozen=True)
class EvalField:
    """One column of ``evals.csv``; with a ``label``, ``dqnlab eval`` prints it as ``label value unit``
    (``fmt``: a format spec; None shows as ``-``)."""

    key: str
    label: str = ""
    fmt: str = ".3f"
    unit: str = ""

    def text(self, value: Any) -> str:
        return f"{self.label} {'-' if value is None else format(value, self.fmt)}{self.unit}"


@dataclass(frozen=True)
class Panel:
    """A section of a run's ``report.html``: ``plot`` names a function of ``dqnlab.report.plots``,
    ``plot(run_dir, out) -> Path`` (one figure, ``caption`` a string), or ``-> list[Path]`` (several, written into
    the folder ``out``; ``caption`` maps each file name to its caption). Shown where the run folder's ``file`` has a
    value in ``column`` (with ``column`` None: where ``file`` exists)."""

    title: str
    plot: str
    caption: str | Mapping[str, str]
    file: str = "metrics.csv"
    column: str | None = None


@dataclass(frozen=True)
class EnvIdIs:
    """``applies`` for a family that belongs to one environment id: ``EnvIdIs("MountainCar-v0")(env)``."""

    env_id: str

    def __call__(self, env: EnvConfig) -> bool:
        return env.id == self.env_id


@dataclass(frozen=True)
class MetricsFamily:
    """What one environment family adds to a run's records.

    - ``applies(env)``: whether the family applies to a run of this ``EnvConfig``;
    - ``metrics_columns``: its ``metrics.csv`` columns, one value per training episode: those in ``info_keys`` are
      copied from the env's info on the step that ends the episode, the others come from its ``tally``;
    - ``tally(num_envs, n_actions)``: a ``Tally`` (or None: nothing to count with these arguments);
    - ``scores``: its tally gives each episode's ``score`` (which is the return elsewhere);
    - ``eval_info_keys``: the env's end-of-episode info the evaluator keeps besides ``info_keys``;
    - ``eval_fields``: its ``evals.csv`` columns (and what ``dqnlab eval`` prints), computed by
      ``summarize(infos, lengths)`` from the evaluation's episodes where every key of ``summary_needs`` is in
      their info;
    - ``panels``: its sections of the run report.
    """

    name: str
    applies: Callable[[EnvConfig], bool]
    metrics_columns: tuple[str, ...] = ()
    info_keys: tuple[str, ...] = ()
    tally: Callable[[int, int], Tally | None] | None = None
    scores: bool = False
    eval_info_keys: tuple[str, ...] = ()
    eval_fields: tuple[EvalField, ...] = ()
    summarize: Callable[[Mapping[str, list], Sequence[int]], Summary] | None = None
    summary_needs: tuple[str, ...] = ()
    panels: tuple[Panel, ...] = field(default=())

    def __post_init__(self) -> None:
        extra = [k for k in self.info_keys if k not in self.metrics_columns]
        if extra:
            raise ValueError(f"metrics family {self.name!r}: info_keys {extra} are not among its metrics_columns "
                             f"{list(self.metrics_columns)}")

    @property
    def evals_columns(self) -> tuple[str, ...]:
        return tuple(f.key for f in self.eval_fields)
