"""The claims file: each study's claims, what measures each one, and the rule that gives its verdict.

A claims file (YAML; the shipped one is ``dqnlab/studies/claims.yaml``)::

    studies:
      - study: "002"
        title: Assessing Deep Q-Learning Models Through OpenAI Gym
        claims:
          - {id: cartpole-b, quote: "CartPole B: 500", source: Table 1, grid: study2,
             cell: {game: CartPole-v1, net.name: study2-b}, metric: final_score,
             target: 500, rule: within, tolerance: 25}

A claim is measured on the trials of one grid (``grid``: a shipped grid; ``cell``: the labels the trials must
have, every seed pooled) or on the seeds of one preset (``preset``). ``metric`` names a function of one run folder
(``dqnlab.studies.metrics.METRICS``), with its parameters in ``params``; its values over the seeds are summarised by
``statistic`` (the interquartile mean by default) with a 95% bootstrap interval, and ``rule`` turns that into a
verdict (``dqnlab.studies.verdict``). ``why`` is the measured reason a claim is not reproduced, shown beside it
when it is not.
"""

from __future__ import annotations

import inspect
from importlib import resources
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from dqnlab.config import ConfigError, read_yaml

RULES = ("within", "interval", "at_least", "at_most")
STATISTICS = ("iqm", "mean", "median")


class Claim(BaseModel):
    model_config = ConfigDict(extra="forbid", populate_by_name=True)

    id: str = Field(description="the claim's name, unique within its study")
    quote: str = Field(description="the study's own words or number")
    source: str = Field("", description="where in the study it says so (a table, a section, a figure)")
    grid: str | None = Field(None, description="the shipped grid whose trials measure the claim")
    cell: dict[str, str] = Field(default_factory=dict,
                                 description="the labels (axis -> label) of the grid's trials that measure it")
    preset: str | None = Field(None, description="the preset whose seeds measure the claim (instead of a grid)")
    metric: str = Field(description="a function of one run folder, by name (dqnlab.studies.metrics.METRICS)")
    params: dict[str, Any] = Field(default_factory=dict, description="the metric's parameters")
    statistic: Literal["iqm", "mean", "median"] = Field(
        "iqm", description="how the seeds' values are pooled: iqm, mean or median")
    target: float = Field(description="the study's number, or the threshold of a behavioural claim")
    rule: Literal["within", "interval", "at_least", "at_most"] = Field(
        description="within: |statistic - target| <= tolerance; interval: the 95% interval, widened by the "
                    "tolerance, holds the target; at_least / at_most: statistic >= target - tolerance / "
                    "<= target + tolerance")
    tolerance: float = Field(0.0, ge=0.0, description="how far from the target still reproduces it (>= 0)")
    why: str | None = Field(None, description="the measured reason the claim is not reproduced")

    @field_validator("cell", mode="before")
    @classmethod
    def _labels_as_text(cls, value: Any) -> Any:
        return {k: str(v) for k, v in value.items()} if isinstance(value, dict) else value

    @model_validator(mode="after")
    def _one_source(self) -> Claim:
        if (self.grid is None) == (self.preset is None):
            raise ValueError(f"claim {self.id!r}: give exactly one of grid (a shipped grid) or preset, got "
                             f"grid={self.grid!r}, preset={self.preset!r}")
        if self.preset is not None and self.cell:
            raise ValueError(f"claim {self.id!r}: cell selects a grid's trials; a preset's claim pools its seeds "
                             "and takes no cell")
        return self

    @property
    def source_name(self) -> str:
        """The grid folder's name under the studies folder: the grid's, or the preset's."""
        return self.grid if self.grid is not None else self.preset  # type: ignore[return-value]


class Study(BaseModel):
    model_config = ConfigDict(extra="forbid")

    study: str = Field(description="the study's number, as the README names it: 000, 001, 002, 003")
    title: str = Field("", description="the study's title")
    claims: list[Claim] = Field(description="its claims, in the order the table shows them")

    @field_validator("study", mode="before")
    @classmethod
    def _number_as_text(cls, value: Any) -> Any:
        return f"{value:03d}" if isinstance(value, int) and not isinstance(value, bool) else value

    @model_validator(mode="after")
    def _unique_ids(self) -> Study:
        seen: set[str] = set()
        for c in self.claims:
            if c.id in seen:
                raise ValueError(f"study {self.study}: two claims share the id {c.id!r}")
            seen.add(c.id)
        return self


class ClaimsFile(BaseModel):
    model_config = ConfigDict(extra="forbid")

    studies: list[Study]

    @model_validator(mode="after")
    def _unique_studies(self) -> ClaimsFile:
        names = [s.study for s in self.studies]
        twice = sorted({n for n in names if names.count(n) > 1})
        if twice:
            raise ValueError(f"study {twice[0]} is listed twice")
        return self

    def select(self, only: list[str] | None) -> list[Study]:
        """The studies named in ``only`` (all when None); ConfigError for a study the file does not hold."""
        if only is None:
            return list(self.studies)
        known = [s.study for s in self.studies]
        unknown = [o for o in only if o not in known]
        if unknown:
            raise ConfigError(f"--only: no study {unknown[0]!r} in the claims file; it has {', '.join(known)}")
        return [s for s in self.studies if s.study in only]


def shipped_claims_path() -> Path:
    return Path(str(resources.files("dqnlab") / "studies" / "claims.yaml"))


def _where(loc: tuple[Any, ...], raw: Any) -> str:
    """A validation error's location in words: ``studies[002].claims[cartpole-b].target``."""
    parts: list[str] = []
    node = raw
    for p in loc:
        if isinstance(p, int) and isinstance(node, list) and p < len(node):
            item = node[p]
            name = item.get("study", item.get("id")) if isinstance(item, dict) else None
            parts[-1] += f"[{name if name is not None else p}]"
            node = item
        else:
            parts.append(str(p))
            node = node.get(p) if isinstance(node, dict) else None
    return ".".join(parts) or "claims"


def _check_references(data: ClaimsFile, where: str) -> None:
    """Every claim's metric, parameters, grid (and cell labels) or preset exists."""
    from dqnlab.config import preset_names
    from dqnlab.experiments.grid import grid_names, load_grid
    from dqnlab.studies.metrics import METRICS

    grids: dict[str, dict[str, set[str]]] = {}
    for study in data.studies:
        for c in study.claims:
            name = f"{where}: studies[{study.study}].claims[{c.id}]"
            if c.metric not in METRICS:
                raise ConfigError(f"{name}.metric = {c.metric!r}: unknown; the metrics are {', '.join(METRICS)}")
            allowed = [p for p in inspect.signature(METRICS[c.metric]).parameters if p != "run"]
            for p in c.params:
                if p not in allowed:
                    raise ConfigError(f"{name}.params.{p}: not a parameter of {c.metric}; it takes "
                                      f"{', '.join(allowed) or 'none'}")
            if c.preset is not None and c.preset not in preset_names():
                raise ConfigError(f"{name}.preset = {c.preset!r}: no such preset; see `dqnlab presets`")
            if c.grid is None:
                continue
            if c.grid not in grid_names():
                raise ConfigError(f"{name}.grid = {c.grid!r}: no such grid; the shipped grids are "
                                  f"{', '.join(grid_names())}")
            if c.grid not in grids:
                labels: dict[str, set[str]] = {}
                for t in load_grid(c.grid).trials:
                    for axis, label in t.labels.items():
                        labels.setdefault(axis, set()).add(label)
                grids[c.grid] = labels
            for axis, label in c.cell.items():
                if axis not in grids[c.grid]:
                    raise ConfigError(f"{name}.cell.{axis}: not an axis of grid {c.grid}; its axes are "
                                      f"{', '.join(grids[c.grid])}")
                if label not in grids[c.grid][axis]:
                    raise ConfigError(f"{name}.cell.{axis} = {label!r}: grid {c.grid} has no such label; its "
                                      f"labels are {', '.join(sorted(grids[c.grid][axis]))}")


def load_claims(path: str | Path | None = None, check: bool = True) -> ClaimsFile:
    """The claims file at ``path`` (default: the shipped one), validated; ConfigError naming the field, the value
    and what is allowed. ``check`` also checks that every metric, grid, cell label and preset exists."""
    path = Path(path) if path is not None else shipped_claims_path()
    where = str(path)
    try:
        text = path.read_text()
    except OSError as err:
        raise ConfigError(f"claims file {where}: cannot read it ({err.strerror or err})") from None
    raw = read_yaml(text, f"claims file {where}")
    if not isinstance(raw, dict):
        raise ConfigError(f"claims file {where}: expected a mapping with `studies: [...]`, got {type(raw).__name__}")
    try:
        data = ClaimsFile.model_validate(raw)
    except ValidationError as err:
        lines = []
        for e in err.errors():
            got = f" (got {e['input']!r})" if e["type"] not in ("missing",) and not isinstance(
                e["input"], dict | list) else ""
            lines.append(f"{_where(e['loc'], raw)}: {e['msg'].removeprefix('Value error, ')}{got}")
        raise ConfigError(f"claims file {where}: invalid:\n  " + "\n  ".join(lines)) from None
    if check:
        _check_references(data, where)
    return data


__all__ = ["RULES", "STATISTICS", "Claim", "Study", "ClaimsFile", "load_claims", "shipped_claims_path"]
