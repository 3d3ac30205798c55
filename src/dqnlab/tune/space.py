"""The search space file of ``dqnlab tune``, validated against the config it tunes before any trial runs.

A space file (YAML)::

    params:                         # config field (dotted) -> its distribution
      agent.lr: {type: float, low: 1.0e-4, high: 3.0e-3, log: true}
      agent.gamma: {type: float, low: 0.95, high: 0.995}
      replay.batch_size: {type: categorical, choices: [32, 64, 128]}
      agent.target: {type: categorical, choices: [td, nstep]}
      agent.n_step: {type: int, low: 2, high: 5, when: {agent.target: nstep}}   # only when the choice holds
    objective:
      metric: final                 # final | best | steps_to | auc (the evaluation curve's mean)
      threshold: 475                # steps_to: the evaluation mean return to reach
      direction: maximize           # default: maximize, minimize for steps_to
    budget:
      total_steps: 20000            # env steps per seed of a trial
      seeds: 3                      # a trial's value is the IQM over these seeds (the base seed, +1, ...)
      eval_every: 2000              # env steps between evaluations (what pruning judges); default the config's
    sampler: tpe                    # tpe | random | gp | cmaes | qmc, or {name: tpe, seed: 0}
    pruner: median                  # median | halving | none, or {name: median, startup_trials: 5, warmup_steps: 0}

Every distribution is checked by building the config with the field at its low and high ends (and each
choice), with the conditions of its ``when`` set, so a range the field's own bounds refuse is told here, in the
config's words. A ``when`` names another parameter of the space and the value (or list of values) that
enables the field.
"""

from __future__ import annotations

import importlib.util
import json
import types
import typing
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from dqnlab.config import ConfigError, RunConfig, apply_pairs, read_yaml, validate

METRICS = ("final", "best", "steps_to", "auc")
SAMPLERS = {"tpe": None, "random": None, "gp": "scipy", "cmaes": "cmaes", "qmc": "scipy"}  # name -> needs
PRUNERS = ("median", "halving", "none")
BUDGET_FIELDS = ("seed", "train.total_steps", "train.eval_every")  # the budget's, never a parameter


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Param(_Strict):
    """One field's distribution."""

    type: Literal["float", "int", "categorical"]
    low: float | None = None
    high: float | None = None
    log: bool = False
    step: float | None = Field(None, gt=0)
    choices: list[Any] | None = None
    when: dict[str, Any] = Field(default_factory=dict)

    @model_validator(mode="after")
    def _shape(self) -> Param:
        if self.type == "categorical":
            if not self.choices:
                raise ValueError("a categorical parameter needs choices: a non-empty list")
            if self.low is not None or self.high is not None or self.log or self.step is not None:
                raise ValueError("a categorical parameter takes choices only (no low, high, log, step)")
            for c in self.choices:
                flat = c if isinstance(c, list) else [c]
                if not all(v is None or isinstance(v, (bool, int, float, str)) for v in flat):
                    raise ValueError(f"choice {c!r}: allowed are numbers, strings, booleans, null and lists of "
                                     "those (net.hidden: [[64, 64], [128, 128]])")
            return self
        if self.choices is not None:
            raise ValueError(f"a {self.type} parameter takes low and high, not choices")
        if self.low is None or self.high is None:
            raise ValueError(f"a {self.type} parameter needs low and high")
        if self.low > self.high:
            raise ValueError(f"low ({self.low:g}) must be <= high ({self.high:g})")
        if self.log and self.low <= 0:
            raise ValueError(f"log = true needs low > 0, got {self.low:g}")
        if self.log and self.step is not None:
            raise ValueError("log and step cannot both be set (Optuna samples a log range without a step)")
        if self.type == "int":
            for name in ("low", "high", "step"):
                v = getattr(self, name)
                if v is not None and float(v) != int(v):
                    raise ValueError(f"an int parameter's {name} must be a whole number, got {v:g}")
        return self

    def optuna_choices(self) -> list[Any]:
        """The choices as the study stores them: a list as its JSON text."""
        return [json.dumps(c) if isinstance(c, list) else c for c in self.choices or []]

    def decode(self, value: Any) -> Any:
        """A value the study gave back, as the config takes it (a list choice from its JSON text)."""
        if self.type == "categorical" and isinstance(value, str):
            for c in self.choices or []:
                if isinstance(c, list) and json.dumps(c) == value:
                    return c
        return value

    def ends(self) -> list[Any]:
        """The values the config is built with to check the range: both ends, or every choice."""
        if self.type == "categorical":
            return list(self.choices or [])
        if self.type == "int":
            return [int(self.low), int(self.high)]
        return [float(self.low), float(self.high)]


class Objective(_Strict):
    metric: Literal["final", "best", "steps_to", "auc"] = "final"
    threshold: float | None = None
    direction: Literal["maximize", "minimize"] | None = None

    @model_validator(mode="after")
    def _threshold(self) -> Objective:
        if self.metric == "steps_to" and self.threshold is None:
            raise ValueError("metric steps_to needs a threshold: the evaluation mean return to reach")
        if self.metric != "steps_to" and self.threshold is not None:
            raise ValueError(f"threshold is for metric steps_to, not {self.metric!r}")
        if self.direction is None:
            self.direction = "minimize" if self.metric == "steps_to" else "maximize"
        return self


class Budget(_Strict):
    total_steps: int = Field(..., ge=1)
    seeds: int = Field(1, ge=1, le=64)
    eval_every: int | None = Field(None, ge=1)


class Named(_Strict):
    name: str
    seed: int | None = Field(None, ge=0)
    startup_trials: int | None = Field(None, ge=0)
    warmup_steps: int | None = Field(None, ge=0)


class Space(_Strict):
    params: dict[str, Param]
    objective: Objective = Field(default_factory=Objective)
    budget: Budget
    sampler: Named = Field(default_factory=lambda: Named(name="tpe"))
    pruner: Named = Field(default_factory=lambda: Named(name="median"))

    @model_validator(mode="before")
    @classmethod
    def _names(cls, data: Any) -> Any:
        if isinstance(data, dict):
            data = dict(data)
            for key in ("sampler", "pruner"):
                if isinstance(data.get(key), str):
                    data[key] = {"name": data[key]}
        return data

    def fingerprint(self) -> str:
        return json.dumps(self.model_dump(mode="json"), sort_keys=True)

    def order(self) -> list[str]:
        """The parameters in an order where every ``when`` names one sampled before it."""
        done: list[str] = []
        left = list(self.params)
        while left:
            ready = [p for p in left if all(w in done for w in self.params[p].when)]
            if not ready:
                raise ConfigError(f"space: the when conditions of {', '.join(left)} go round in a circle")
            done.append(ready[0])
            left.remove(ready[0])
        return done


def _format(err: ValidationError, source: str) -> str:
    lines = []
    for e in err.errors():
        loc = ".".join(str(p) for p in e["loc"])
        msg = e["msg"].removeprefix("Value error, ")
        if e["type"] == "extra_forbidden":
            lines.append(f"unknown key '{loc}'")
        elif e["type"] == "missing":
            lines.append(f"{loc}: missing")
        else:
            lines.append(f"{loc} = {e.get('input')!r}: {msg}" if "input" in e and not isinstance(e.get("input"), dict)
                         else f"{loc}: {msg}")
    return f"{source}: invalid search space:\n  " + "\n  ".join(lines)


def space_names() -> list[str]:
    """The shipped search spaces, by name (``dqnlab/spaces/<name>.yaml``)."""
    from importlib import resources

    folder = resources.files("dqnlab") / "spaces"
    return sorted(p.name[: -len(".yaml")] for p in folder.iterdir() if p.name.endswith(".yaml"))


def resolve_space(source: str | Path) -> Path:
    """A space file's path: ``source`` itself, or the shipped space of that name."""
    from importlib import resources

    path = Path(source)
    if path.is_file():
        return path
    if str(source) in space_names():
        return Path(str(resources.files("dqnlab") / "spaces" / f"{source}.yaml"))
    raise ConfigError(f"--space {source}: no such file, nor a shipped space; shipped: {', '.join(space_names())}")


def read_space(source: str | Path) -> Space:
    """The space file at ``source`` (or the shipped space of that name), its own shape validated (not yet
    against a config: ``check_space``)."""
    return read_space_file(source)[1]


def read_space_file(source: str | Path) -> tuple[Any, Space]:
    """The space file's YAML as read, and the Space it validates to: read once, for a caller that keeps both."""
    data = read_yaml(resolve_space(source).read_text(), str(source))
    return data, parse_space(data, str(source))


def parse_space(data: Any, source: str = "space") -> Space:
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: a search space must be a mapping with params, objective, budget; got "
                          f"{type(data).__name__}")
    if not data.get("params"):
        raise ConfigError(f"{source}: params is empty: name at least one config field and its distribution, e.g. "
                          "agent.lr: {type: float, low: 1.0e-4, high: 1.0e-2, log: true}")
    try:
        space = Space.model_validate(data)
    except ValidationError as err:
        raise ConfigError(_format(err, source)) from None
    if space.sampler.name not in SAMPLERS:
        raise ConfigError(f"{source}: sampler = {space.sampler.name!r}: allowed are {', '.join(SAMPLERS)}")
    needs = SAMPLERS[space.sampler.name]
    if needs and importlib.util.find_spec(needs) is None:
        raise ConfigError(f"{source}: sampler = {space.sampler.name!r} needs the {needs} package, which is not "
                          "installed; pick tpe or random, or install it")
    if space.pruner.name not in PRUNERS:
        raise ConfigError(f"{source}: pruner = {space.pruner.name!r}: allowed are {', '.join(PRUNERS)}")
    return space


# ---------------------------------------------------------------- against the config


def _field_type(path: str) -> Any:
    """The annotation of a dotted config field, or a ConfigError naming the unknown part. Below a mapping
    field (env.kwargs) any key is a field, of any type."""
    model: Any = RunConfig
    parts = path.split(".")
    for k, part in enumerate(parts):
        fields = model.model_fields
        if part not in fields:
            where = ".".join(parts[:k]) or "the top level"
            raise ConfigError(f"space: params.{path}: unknown config field '{part}' in {where}; allowed there: "
                              f"{', '.join(fields)}")
        ann = fields[part].annotation
        if isinstance(ann, type) and issubclass(ann, BaseModel):
            if k == len(parts) - 1:
                raise ConfigError(f"space: params.{path}: {path} is a section, not a field; name one of its "
                                  f"fields: {', '.join(ann.model_fields)}")
            model = ann
            continue
        if typing.get_origin(ann) is dict:
            return Any if k < len(parts) - 1 else ann
        if k < len(parts) - 1:
            raise ConfigError(f"space: params.{path}: '{part}' is a value, not a section")
        return ann
    return Any


def _kinds(ann: Any) -> set[type]:
    """The plain types a field's annotation admits (int, float, bool, str, NoneType...)."""
    origin = typing.get_origin(ann)
    if origin in (typing.Union, types.UnionType):
        return set().union(*(_kinds(a) for a in typing.get_args(ann)))
    if origin is Literal:
        return {type(a) for a in typing.get_args(ann)}
    if ann is Any:
        return {int, float, bool, str, type(None)}
    return {ann} if isinstance(ann, type) else {object}


def _set(base: dict[str, Any], values: dict[str, Any]) -> dict[str, Any]:
    return apply_pairs(base, [(f"params.{k}", k.split("."), v) for k, v in values.items()])


def with_budget(base: dict[str, Any], space: Space) -> dict[str, Any]:
    """The base config's data with the search's budget (env steps, evaluation cadence) in it."""
    budget = {"train.total_steps": space.budget.total_steps}
    if space.budget.eval_every is not None:
        budget["train.eval_every"] = space.budget.eval_every
    return _set(base, budget)


def conditions(space: Space, name: str) -> dict[str, Any]:
    """The values that enable ``name``: its ``when`` and theirs, one value each (the first listed)."""
    out: dict[str, Any] = {}
    for field, value in space.params[name].when.items():
        out.update(conditions(space, field))
        out[field] = value[0] if isinstance(value, list) else value
    return out


def check_space(space: Space, base: dict[str, Any], source: str = "space") -> RunConfig:
    """Every parameter against the base config's data: a known field, a type the field takes, a range the
    field's bounds allow at both ends (each choice), conditions that name parameters and values they can take.
    Returns the base config with the budget, validated."""
    try:
        budgeted = validate(with_budget(base, space))
    except ConfigError as err:
        raise ConfigError(f"{source}: budget: {err}") from None
    if space.objective.metric in ("final", "best", "steps_to", "auc") and not budgeted.train.eval_every:
        raise ConfigError(f"{source}: the objective reads evaluations, but train.eval_every = 0; set "
                          "budget.eval_every")
    data = budgeted.model_dump(mode="json")
    for name, p in space.params.items():
        if name in BUDGET_FIELDS:
            raise ConfigError(f"{source}: params.{name}: the budget sets {name} (budget.total_steps, budget.seeds, "
                              "budget.eval_every); tune other fields")
        kinds = _kinds(_field_type(name))
        if p.type == "int" and not kinds & {int, float, object}:
            raise ConfigError(f"{source}: params.{name}: type int does not fit the field, which takes "
                              f"{_names(kinds)}; use type categorical with its choices")
        if p.type == "float" and float not in kinds and object not in kinds:
            hint = "use type int" if int in kinds else "use type categorical with its choices"
            raise ConfigError(f"{source}: params.{name}: type float does not fit the field, which takes "
                              f"{_names(kinds)}; {hint}")
        for field, value in p.when.items():
            if field not in space.params:
                raise ConfigError(f"{source}: params.{name}.when names {field!r}, which is not a parameter of the "
                                  f"space; allowed: {', '.join(k for k in space.params if k != name)}")
            if field == name:
                raise ConfigError(f"{source}: params.{name}.when names the parameter itself")
            parent = space.params[field]
            values = value if isinstance(value, list) else [value]
            for v in values:
                if parent.type == "categorical" and v not in (parent.choices or []):
                    raise ConfigError(f"{source}: params.{name}.when: {field} = {v!r} is not among its choices "
                                      f"{parent.choices}")
                if parent.type != "categorical" and not (isinstance(v, (int, float)) and
                                                         parent.low <= v <= parent.high):
                    raise ConfigError(f"{source}: params.{name}.when: {field} = {v!r} is outside its range "
                                      f"[{parent.low:g}, {parent.high:g}]")
        cond = conditions(space, name)
        for value in p.ends():
            try:
                cfg = validate(_set(data, {**cond, name: value}))
                if name.startswith(("env.", "net.")):  # what only the env and the network can tell
                    from dqnlab.training.run import check_config

                    check_config(cfg)
            except ConfigError as err:
                detail = str(err).removeprefix("invalid config:\n  ").replace("\n  ", "; ")
                what = "choice" if p.type == "categorical" else ("low" if value == p.ends()[0] else "high")
                raise ConfigError(f"{source}: params.{name}: {what} {value!r} does not fit the config: {detail}"
                                  ) from None
    space.order()
    return budgeted


def _names(kinds: set[type]) -> str:
    return ", ".join(sorted(k.__name__ if k is not type(None) else "null" for k in kinds))
