"""Grid files: a base config and axes whose product is a list of trials, each an ordinary run config.

A grid file (YAML)::

    name: study2
    description: study 002's Table 1
    base: study2-cartpole            # optional: the preset or YAML file every trial starts from
    set:                            # optional: overrides for every trial, field -> value
      train.eval_episodes: 10
    axes:                           # the product, in this order; a trial's id joins one label per axis
      game:                         # named settings: label -> overrides ("preset" picks the trial's base)
        CartPole-v1: {preset: study2-cartpole}
        MountainCar-v0: {preset: study2-mountaincar}
      net.name: [study2-a, study2-b]  # a field and its values; the label is the value
      seed: [0, 1, 2]               # seeds are labelled s0, s1, ...
    where:                          # optional: overrides for the trials whose labels match (per-cell settings)
      - match: {game: MountainCar-v0, net.name: study2-a}
        set: {agent.lr: 0.002}
    table:                          # optional: how `table.md` / `table.csv` lay the results out
      rows: game
      cols: net.name
      metric: score                 # score (the final evaluation's score) or return
      reference_label: "002"
      reference: {CartPole-v1: {study2-a: 38.1, study2-b: 500}}

gives the trials ``CartPole-v1/study2-a/s0`` ... ``MountainCar-v0/study2-b/s2`` (a grid is data: a list of
configs). Every trial's config is built and validated when the grid is loaded, so a mistake in any cell is
reported before a single trial runs, naming the trial.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import re
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from dqnlab.config import ConfigError, RunConfig, apply_pairs, load_raw, read_yaml, validate

_LABEL_OK = re.compile(r"[^A-Za-z0-9._=+\-]")


class TableSpec(BaseModel):
    model_config = ConfigDict(extra="forbid")

    rows: str | None = Field(None, description="the axis whose labels are the table's rows")
    cols: str | None = Field(None, description="the axis whose labels are the table's columns")
    metric: Literal["score", "return"] = Field(
        "score", description="score: the final evaluation's score (002's on MountainCar, else the return)")
    reference_label: str = Field("reference", description="whose numbers `reference` holds")
    reference: dict[str, dict[str, float | None]] = Field(
        default_factory=dict, description="published numbers by row label, then column label")


class WhereRule(BaseModel):
    model_config = ConfigDict(extra="forbid")

    match: dict[str, str | int | float | bool] = Field(
        description="axis -> label (or value); the rule applies to the trials with all of them")
    set: dict[str, Any] = Field(description="overrides for those trials, applied after the axes'")


class GridFile(BaseModel):
    model_config = ConfigDict(extra="forbid")

    name: str = Field(description="the grid's name; its default folder is runs/<name>")
    description: str = ""
    base: str | None = Field(None, description="preset or YAML file every trial starts from")
    set: dict[str, Any] = Field(default_factory=dict, description="overrides for every trial")
    axes: dict[str, list[Any] | dict[str, dict[str, Any]]] = Field(
        description="axis name -> list of values (the name is a config field) or label -> overrides")
    where: list[WhereRule] = Field(default_factory=list, description="per-cell overrides")
    table: TableSpec = Field(default_factory=TableSpec)

    @model_validator(mode="after")
    def _table_axes_exist(self) -> GridFile:
        if not self.axes:
            raise ValueError("axes: a grid needs at least one axis")
        for i, rule in enumerate(self.where):
            for axis in rule.match:
                if axis not in self.axes:
                    raise ValueError(f"where[{i}].match: {axis!r} is not an axis; axes are {', '.join(self.axes)}")
        for side in ("rows", "cols"):
            name = getattr(self.table, side)
            if name is not None and name not in self.axes:
                raise ValueError(f"table.{side} = {name!r}: not an axis; axes are {', '.join(self.axes)}")
        for name, values in self.axes.items():
            if not values:
                raise ValueError(f"axes.{name}: empty; give at least one value")
        return self


@dataclass
class Trial:
    """One cell of the grid: its id, the label it has on each axis, and its validated config."""

    id: str
    labels: dict[str, str]
    config: RunConfig
    config_sha: str = field(init=False)

    def __post_init__(self) -> None:
        self.config_sha = config_sha(self.config)

    @property
    def folder(self) -> str:
        return f"trials/{self.id}"


@dataclass
class Grid:
    name: str
    description: str
    axes: list[str]
    trials: list[Trial]
    table: TableSpec
    source: str
    text: str  # the grid file as given, copied into the grid folder


def config_sha(cfg: RunConfig) -> str:
    """A fingerprint of everything a run does (its name and description aside)."""
    data = cfg.model_dump(mode="json")
    data.pop("name", None)
    data.pop("description", None)
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16]


def grid_names() -> list[str]:
    folder = resources.files("dqnlab") / "grids"
    return sorted(p.name[: -len(".yaml")] for p in folder.iterdir() if p.name.endswith(".yaml"))


def _read_grid_text(source: str) -> tuple[str, str]:
    path = Path(source)
    if source.endswith((".yaml", ".yml")) or path.is_file():
        if not path.is_file():
            raise ConfigError(f"grid file '{source}' does not exist")
        return path.read_text(), source
    names = grid_names()
    if source not in names:
        raise ConfigError(f"unknown grid '{source}': give a YAML file, or one of the shipped grids: "
                          f"{', '.join(names)}")
    return (resources.files("dqnlab") / "grids" / f"{source}.yaml").read_text(), f"grid {source}"


def _label(value: Any, axis: str) -> str:
    if axis == "seed":
        text = f"s{value}"
    elif isinstance(value, str):
        text = value
    else:
        text = f"{axis.rsplit('.', 1)[-1]}={json.dumps(value) if isinstance(value, list | dict) else value}"
    return _LABEL_OK.sub("_", text.replace("/", "_")) or "_"


def _matches(rule: WhereRule, labels: dict[str, str]) -> bool:
    """Whether a trial's labels are all the rule's (a seed may be given as 3 or as its label s3)."""
    return all(labels.get(axis) in (str(value), _label(value, axis)) for axis, value in rule.match.items())


def _axis_cells(name: str, values: list[Any] | dict[str, dict[str, Any]]) -> list[tuple[str, dict[str, Any]]]:
    """(label, overrides) for each value of an axis."""
    if isinstance(values, dict):
        cells = []
        for label, over in values.items():
            if not isinstance(over, dict):
                raise ConfigError(f"axes.{name}.{label}: expected a mapping of field -> value, got {over!r}")
            cells.append((_label(str(label), name), over))
        return cells
    return [(_label(v, name), {name: v}) for v in values]


def load_grid(source: str | Path) -> Grid:
    """A grid from a shipped name (``study2``) or a YAML file, every trial's config built and validated."""
    text, where = _read_grid_text(str(source))
    raw = read_yaml(text, where)
    if not isinstance(raw, dict):
        raise ConfigError(f"{where}: a grid must be a mapping with name, axes, ...")
    try:
        spec = GridFile.model_validate(raw)
    except ValidationError as err:
        lines = [f"{'.'.join(str(p) for p in e['loc']) or 'grid'}: {e['msg'].removeprefix('Value error, ')}"
                 for e in err.errors()]
        raise ConfigError(f"{where}: invalid grid:\n  " + "\n  ".join(lines) +
                          f"\n  allowed keys: {', '.join(GridFile.model_fields)}") from None
    axes = list(spec.axes)
    per_axis = [_axis_cells(name, spec.axes[name]) for name in axes]
    trials: list[Trial] = []
    seen: dict[str, str] = {}
    matched: set[int] = set()
    for combo in itertools.product(*per_axis):
        labels = {name: label for name, (label, _) in zip(axes, combo, strict=True)}
        trial_id = "/".join(labels.values())
        if trial_id in seen:
            raise ConfigError(f"{where}: two trials would share the id {trial_id!r}; give the axis values "
                              "labels of their own (an axis as a mapping label -> overrides)")
        seen[trial_id] = trial_id
        overrides: dict[str, Any] = dict(spec.set)
        for _, over in combo:
            overrides.update(over)
        for i, rule in enumerate(spec.where):
            if _matches(rule, labels):
                overrides.update(rule.set)
                matched.add(i)
        trials.append(Trial(trial_id, labels, _trial_config(spec, trial_id, overrides, where)))
    unused = [i for i in range(len(spec.where)) if i not in matched]
    if unused:
        raise ConfigError(f"{where}: where[{unused[0]}] matches no trial ({spec.where[unused[0]].match}); the "
                          "labels are: " + "; ".join(f"{a}: {', '.join(dict.fromkeys(lab for lab, _ in cells))}"
                                                     for a, cells in zip(axes, per_axis, strict=True)))
    return Grid(spec.name, spec.description, axes, trials, spec.table, where, text)


def _trial_config(spec: GridFile, trial_id: str, overrides: dict[str, Any], where: str) -> RunConfig:
    overrides = dict(overrides)
    base = overrides.pop("preset", spec.base)
    try:
        data = load_raw(base) if base is not None else {}
        pairs = [(f"{where}, trial {trial_id}: {key}", key.split("."), value) for key, value in overrides.items()]
        data = apply_pairs(data, pairs)
        data.setdefault("train", {}).setdefault("torch_threads", 1)  # one thread per worker, unless set
        data["name"] = f"{spec.name}/{trial_id}"
        return validate(data)
    except ConfigError as err:
        raise ConfigError(f"{where}, trial {trial_id}: {err}") from None
