"""One trial of a search: its parameters sampled, its seeds trained into an ordinary run (or population) folder
under ``OUT/trials/NNNN``, each evaluation reported to Optuna (which may prune the trial there), its value the
IQM over the seeds.

How a trial's seeds train: one seed is a single run (``training.run.run``); several seeds whose config the
stacked learner takes (``population.members.unstacked``), and takes faster than one seed after another (not
``slower_stacked``: a convolutional network on the CPU), train as one population (``train_population``), whose
evaluations come for all seeds at once; otherwise the seeds train one after another, each a run folder
``seed_<s>`` in the trial's folder, and only the first one's evaluations are reported (its curve is the one
that can be pruned; once it has finished, the others run to their end).
"""

from __future__ import annotations

import json
import math
import os
import socket
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from dqnlab.config import RunConfig, validate
from dqnlab.report.stats import iqm
from dqnlab.training.log import read_csv
from dqnlab.tune.space import Space, _set

TRIALS_DIR = "trials"
PRUNED_REASON = "pruned by the search at evaluation {k} (env step {step})"


class SearchInterrupted(Exception):
    """A signal stopped the trial's run (Ctrl-C / SIGTERM): the search stops, the trial reruns next time."""


@dataclass
class Context:
    """What every trial of one search shares."""

    space: Space
    base: dict[str, Any]  # the base config's data, with the budget
    out: Path

    @property
    def eval_every(self) -> int:
        return int(validate(self.base).train.eval_every)


def trial_dir(out: Path, number: int) -> Path:
    return out / TRIALS_DIR / f"{number:04d}"


def enabled(space: Space, name: str, values: dict[str, Any]) -> bool:
    """Whether ``name``'s conditions hold for the values sampled so far."""
    for field, want in space.params[name].when.items():
        if field not in values or values[field] not in (want if isinstance(want, list) else [want]):
            return False
    return True


def sample(trial: Any, space: Space) -> dict[str, Any]:
    """The trial's config values, field -> value, sampled in an order that puts each condition first; a
    parameter whose ``when`` does not hold is not sampled (and not in the trial's params)."""
    values: dict[str, Any] = {}
    for name in space.order():
        p = space.params[name]
        if not enabled(space, name, values):
            continue
        if p.type == "float":
            values[name] = trial.suggest_float(name, p.low, p.high, log=p.log, step=p.step)
        elif p.type == "int":
            values[name] = trial.suggest_int(name, int(p.low), int(p.high), log=p.log, step=int(p.step or 1))
        else:
            values[name] = p.decode(trial.suggest_categorical(name, p.optuna_choices()))
    return values


def configs(ctx: Context, values: dict[str, Any]) -> list[RunConfig]:
    """The trial's configs, one per seed (the base seed, +1, ...)."""
    data = _set(ctx.base, values)
    first = validate(data)
    return [first.model_copy(update={"seed": first.seed + k}) for k in range(ctx.space.budget.seeds)]


class Curve:
    """The trial's intermediate value after each evaluation: the objective's running value of each seed
    (final: the latest mean; best: the best so far; auc: the mean so far; steps_to: the step it was first
    reached), its IQM over the seeds evaluated so far.

    A steps_to seed that has not reached the threshold reports the budget plus how far its best evaluation so far
    falls short of it (in return). Reported as the bare budget, every trial would tie until some reached the
    threshold, and the pruner could tell a trial that hovers near the threshold from one that learns nothing only
    once most trials had reached it: on LunarLander, after most of a trial's cost was spent. With the shortfall a
    reached seed still ranks above every seed that has not (its step is at most the budget), and among those
    the closer one ranks higher. The trial's value (``seed_value``) stays the step, or the budget."""

    def __init__(self, space: Space, eval_every: int):
        self.metric, self.threshold = space.objective.metric, space.objective.threshold
        self.budget, self.eval_every = space.budget.total_steps, eval_every
        self.calls = 0
        self.state: dict[int, list[float]] = {}  # member -> [value, sum, count]
        self.best: dict[int, float] = {}  # steps_to: member -> its best evaluation mean so far

    def update(self, means: list[float | None]) -> tuple[int, float]:
        """(the evaluation's step on the search's common grid, the intermediate value)."""
        self.calls += 1
        step = self.calls * self.eval_every
        for k, mean in enumerate(means):
            if mean is None or not math.isfinite(mean):
                continue
            value, total, n = self.state.get(k, [math.nan, 0.0, 0])
            total, n = total + mean, n + 1
            if self.metric == "final":
                value = mean
            elif self.metric == "best":
                value = mean if math.isnan(value) else max(value, mean)
            elif self.metric == "auc":
                value = total / n
            else:
                best = self.best[k] = max(mean, self.best.get(k, -math.inf))
                if math.isnan(value) or value > self.budget:  # not reached yet: a reached step stays as it is
                    value = step if mean >= self.threshold else self.budget + (self.threshold - best)
            self.state[k] = [value, total, n]
        values = [v[0] for v in self.state.values() if math.isfinite(v[0])]
        return step, (iqm(values) if values else math.nan)


def seed_value(run_dir: Path, space: Space) -> float | None:
    """One seed's objective from its run folder (summary.json, evals.csv); None without an evaluation."""
    try:
        summary = json.loads((run_dir / "summary.json").read_text())
    except (OSError, ValueError):
        return None
    metric = space.objective.metric
    if metric in ("final", "best"):
        v = summary.get(f"{metric}_eval_mean")
        return None if v is None else float(v)
    rows = [(int(r["step"]), float(r["mean"])) for r in read_csv(run_dir / "evals.csv") if r.get("mean")]
    if not rows:
        return None
    if metric == "auc":
        return float(np.mean([m for _, m in rows]))
    return float(next((s for s, m in rows if m >= space.objective.threshold), space.budget.total_steps))


def _summary(run_dir: Path) -> dict[str, Any]:
    try:
        return json.loads((run_dir / "summary.json").read_text())
    except (OSError, ValueError):
        return {}


def run_one(trial: Any, ctx: Context) -> float:
    """The Optuna objective: train the trial, report its evaluations, prune it when Optuna says so. Raises
    ``optuna.TrialPruned`` for a pruned trial, ``SearchInterrupted`` when a signal stopped it."""
    import optuna

    from dqnlab.population.members import slower_stacked, unstacked

    values = sample(trial, ctx.space)
    folder = trial_dir(ctx.out, trial.number)
    trial.set_user_attr("folder", folder.relative_to(ctx.out).as_posix())
    trial.set_user_attr("host", socket.gethostname())
    trial.set_user_attr("pid", os.getpid())
    cfgs = configs(ctx, values)
    curve = Curve(ctx.space, ctx.eval_every)
    pruned: dict[str, Any] = {}

    def on_eval(step: int, means: list[float | None]) -> str | None:
        at, value = curve.update(means)
        if math.isnan(value):
            return None
        trial.report(value, at)
        if trial.should_prune():
            pruned["at"] = at
            return PRUNED_REASON.format(k=curve.calls, step=at)
        return None

    stacked = unstacked(cfgs[0]) is None and slower_stacked(cfgs[0]) is None
    if len(cfgs) == 1:
        from dqnlab.training.run import run

        run(cfgs[0], folder, progress=False, overwrite=True, on_eval=on_eval)
        dirs = [folder]
    elif stacked:
        from dqnlab.population.run import train_population

        result = train_population(cfgs, folder, progress=False, overwrite=True, on_eval=on_eval)
        dirs = [Path(m["dir"]) for m in result.members]
    else:
        from dqnlab.training.run import run

        dirs = []
        for k, cfg in enumerate(cfgs):
            d = folder / f"seed_{cfg.seed}"
            run(cfg, d, progress=False, overwrite=True, on_eval=on_eval if k == 0 else None)
            dirs.append(d)
            if pruned:
                break
    summaries = [_summary(d) for d in dirs]
    spent = sum(int(s.get("env_steps") or 0) for s in summaries)
    trial.set_user_attr("env_steps", spent)
    trial.set_user_attr("kind", "run" if len(cfgs) == 1 else ("population" if stacked else "runs"))
    trial.set_user_attr("wall_s", round(sum(float(s.get("wall_s") or 0) for s in summaries), 3))
    if any(s.get("status") == "interrupted" for s in summaries):
        raise SearchInterrupted(f"trial {trial.number} was interrupted")
    if pruned:
        trial.set_user_attr("steps_not_spent", ctx.space.budget.total_steps * len(cfgs) - spent)
        raise optuna.TrialPruned(f"pruned at env step {pruned['at']}")
    per_seed = [seed_value(d, ctx.space) for d in dirs]
    got = [v for v in per_seed if v is not None and math.isfinite(v)]
    if not got:
        statuses = ", ".join(str(s.get("status")) for s in summaries)
        raise RuntimeError(f"trial {trial.number}: no seed has an evaluation to judge (statuses: {statuses})")
    trial.set_user_attr("seed_values", [None if v is None else round(v, 4) for v in per_seed])
    return iqm(got)
