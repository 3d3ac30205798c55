"""What a search leaves beside its study: ``trials.csv``, ``best.yaml`` (a ready preset) and the results in
``tune.json`` (counts, the best trial, the env steps pruning saved, the parameter importances), all read back
by ``dqnlab report`` without the database."""

from __future__ import annotations

import csv
import io
import json
import math
import warnings
from typing import Any

import yaml

from dqnlab.io import atomic_write_json, atomic_write_text

COLUMNS = ("number", "state", "value", "env_steps", "steps_not_spent", "wall_s", "retry_of", "folder", "error")


def _params(study: Any) -> list[str]:
    names: list[str] = []
    for t in study.get_trials(deepcopy=False):
        names += [p for p in t.params if p not in names]
    return names


def trial_rows(study: Any, space: Any) -> list[dict[str, Any]]:
    """A row per trial: the COLUMNS, then one column per parameter (blank where a condition left it out; list
    choices as the config takes them)."""
    names = _params(study)
    rows = []
    for t in study.get_trials(deepcopy=False):
        a = t.user_attrs
        value = t.value if t.value is not None else (t.intermediate_values[max(t.intermediate_values)]
                                                      if t.state.name == "PRUNED" and t.intermediate_values else None)
        row = {"number": t.number, "state": t.state.name.lower(), "value": value, "env_steps": a.get("env_steps"),
               "steps_not_spent": a.get("steps_not_spent"), "wall_s": a.get("wall_s"),
               "retry_of": a.get("retry_of"), "folder": a.get("folder"),
               "error": a.get("error") or t.system_attrs.get("fail_reason")}
        for n in names:
            v = t.params.get(n)
            p = space.params.get(n)
            row[n] = json.dumps(p.decode(v)) if p is not None and isinstance(p.decode(v), list) else v
        rows.append(row)
    return rows


def _csv(rows: list[dict[str, Any]], columns: list[str]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r.get(k) is None else r[k]) for k in columns})
    return buf.getvalue()


def _nested(values: dict[str, Any], base: dict[str, Any]) -> dict[str, Any]:
    """Dotted fields -> the nested mapping a preset file holds. A field under env.kwargs brings the whole
    kwargs mapping (a preset's kwargs replace the parent's, they do not merge)."""
    out: dict[str, Any] = {}
    for dotted, v in values.items():
        path = dotted.split(".")
        if path[:2] == ["env", "kwargs"]:
            kwargs = dict((base.get("env") or {}).get("kwargs") or {})
            kwargs.update((out.get("env") or {}).get("kwargs") or {})
            node = kwargs
            for part in path[2:-1]:
                node = node.setdefault(part, {})
            node[path[-1]] = v
            out.setdefault("env", {})["kwargs"] = kwargs
            continue
        node = out
        for part in path[:-1]:
            node = node.setdefault(part, {})
        node[path[-1]] = v
    return out


def best_preset(search: Any, trial: Any) -> str:
    """The best trial as a preset: ``extends:`` the base preset with the best params (a base given as a file:
    that file's settings in full, with the params), without the search's budget."""
    from dqnlab.config import apply_overrides, is_file_source, load_raw

    space = search.space
    values = {n: space.params[n].decode(v) for n, v in trial.params.items() if n in space.params}
    raw = apply_overrides(load_raw(search.base_source), search.overrides)
    name = f"{raw.get('name') or 'run'}-tuned"
    head = (f"# dqnlab tune: the best of {search.study_name!r}, trial {trial.number} ({search.space.objective.metric}"
            f" = {trial.value:.4g}, IQM over {space.budget.seeds} seed(s) at {space.budget.total_steps} env steps "
            "each).\n# The base's own budget and stop rule apply; the search trained each trial "
            f"{space.budget.total_steps} env steps.\n")
    if is_file_source(search.base_source):
        from dqnlab.tune.space import _set

        data = _set(raw, values)
        data["name"], data["description"] = name, f"{raw.get('description') or ''} (tuned)".strip()
        return head + yaml.safe_dump(data, sort_keys=False)
    data = {"extends": search.base_source, "name": name,
            "description": f"{raw.get('description') or search.base_source} (tuned by dqnlab tune)"}
    from dqnlab.config import parse_override

    given = {".".join(path): v for path, v in map(parse_override, search.overrides)}  # the base's --set
    over = _nested({**given, **values}, raw)
    data.update(over)
    return head + yaml.safe_dump(data, sort_keys=False)


def importances(study: Any) -> dict[str, float] | None:
    """Optuna's parameter importances (PED-ANOVA: no dependency beyond Optuna) over the completed trials, or
    None where there are too few of them or a single parameter."""
    import optuna
    from optuna.importance import PedAnovaImportanceEvaluator

    done = [t for t in study.get_trials(deepcopy=False) if t.state == optuna.trial.TrialState.COMPLETE]
    if len(done) < 3:
        return None
    try:
        with warnings.catch_warnings():  # a few trials: "importances will be equal", which the figure shows
            warnings.simplefilter("ignore", UserWarning)
            got = optuna.importance.get_param_importances(study, evaluator=PedAnovaImportanceEvaluator())
    except (ValueError, RuntimeError, ZeroDivisionError):
        return None
    return {k: float(v) for k, v in got.items() if math.isfinite(v)}


def write_outputs(search: Any) -> dict[str, Any]:
    """trials.csv, best.yaml (where a trial completed) and the results in tune.json; returns those results."""
    import optuna

    study, out = search.study, search.out
    rows = trial_rows(study, search.space)
    atomic_write_text(out / "trials.csv", _csv(rows, [*COLUMNS, *_params(study)]))
    states = [r["state"] for r in rows]
    counts = {s: states.count(s) for s in sorted(set(states))}
    complete = [t for t in study.get_trials(deepcopy=False) if t.state == optuna.trial.TrialState.COMPLETE]
    results: dict[str, Any] = {"counts": counts, "trials": len(rows),
                               "env_steps": sum(int(r["env_steps"] or 0) for r in rows),
                               "steps_not_spent": sum(int(r["steps_not_spent"] or 0) for r in rows),
                               "best": None, "importances": importances(study)}
    if complete:
        best = study.best_trial
        atomic_write_text(out / "best.yaml", best_preset(search, best))
        results["best"] = {"number": best.number, "value": best.value,
                           "params": {n: search.space.params[n].decode(v) for n, v in best.params.items()
                                      if n in search.space.params},
                           "folder": best.user_attrs.get("folder")}
    try:
        manifest = json.loads((out / "tune.json").read_text())
    except (OSError, ValueError):
        manifest = {}
    manifest["results"] = results
    atomic_write_json(out / "tune.json", manifest)
    return results
