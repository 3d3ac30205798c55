"""A tune folder's page (it has ``tune.json``, written by ``dqnlab tune``): the search's counts and best trial,
the optimisation history, the parameter importances Optuna computed at the search's end (PED-ANOVA), a slice
per parameter (each completed trial's value against its setting), and the trials' table with links to their
own reports. Everything comes from ``tune.json`` and ``trials.csv``: the database is not opened."""

from __future__ import annotations

import csv
import json
import math
from html import escape
from pathlib import Path
from typing import Any

import numpy as np

from dqnlab.errors import RunFolderError
from dqnlab.report.page import cell, figure, heading, read_json, report_link, status_cell, table, tally, text_cell
from dqnlab.report.plots import _figure, _no_data, _save

MANIFEST = "tune.json"


def is_tune_folder(folder: Path) -> bool:
    return (folder / MANIFEST).is_file()


def read_trials(folder: Path) -> list[dict[str, str]]:
    try:
        with (folder / "trials.csv").open(newline="") as f:
            return list(csv.DictReader(f))
    except OSError:
        return []


def _num(text: str | None) -> float:
    try:
        return float(text) if text not in (None, "") else math.nan
    except ValueError:
        return math.nan


def history(rows: list[dict[str, str]], direction: str, out: Path, title: str = "") -> Path:
    """Each trial's value by trial number (pruned trials at their last reported value, as crosses) and the best
    value so far."""
    fig, (ax,) = _figure(height=3.6)
    done = [(int(r["number"]), _num(r["value"])) for r in rows if r["state"] == "complete"]
    pruned = [(int(r["number"]), _num(r["value"])) for r in rows if r["state"] == "pruned"]
    if not done and not pruned:
        _no_data(ax, "no trial has ended")
    else:
        if done:
            xs, ys = np.array(done).T
            ax.scatter(xs, ys, color="tab:blue", s=22, label="complete", zorder=3)
            best = np.maximum.accumulate(ys) if direction == "maximize" else np.minimum.accumulate(ys)
            last = max(int(r["number"]) for r in rows)
            ax.step([*xs, last], [*best, best[-1]], where="post", color="tab:red", label="best so far")
        if pruned:
            xs, ys = np.array(pruned).T
            ax.scatter(xs, ys, color="0.55", marker="x", s=22, label="pruned (last report)", zorder=2)
        ax.legend(loc="best", fontsize=8)
    ax.set_xlabel("trial")
    ax.set_ylabel("objective")
    ax.set_title(title or "optimisation history")
    ax.grid(alpha=0.3)
    return _save(fig, out)


def importance(values: dict[str, float] | None, out: Path) -> Path:
    """Optuna's parameter importances as horizontal bars, the largest on top."""
    fig, (ax,) = _figure(height=max(2.0, 0.5 * len(values or {}) + 1.2))
    if not values:
        _no_data(ax, "importances need 3 completed trials and a parameter that varies")
    else:
        names = sorted(values, key=values.get)
        ax.barh(names, [values[n] for n in names], color="tab:blue")
        ax.set_xlabel("importance (PED-ANOVA, sums to 1)")
        ax.set_xlim(0, max(1e-9, max(values.values())) * 1.1)
    ax.set_title("parameter importances")
    ax.grid(alpha=0.3, axis="x")
    return _save(fig, out)


def slices(rows: list[dict[str, str]], space: dict[str, Any], out: Path) -> Path:
    """One panel per parameter: each completed trial's value against that parameter's setting (log axis for a
    log-uniform parameter; categories in their order in the space file)."""
    params = list((space.get("params") or {}).keys())
    fig, axes = _figure(rows=max(1, math.ceil(len(params) / 2)), height=2.8, width=9.0) if len(params) > 1 else \
        _figure(height=3.0)
    if len(params) > 1:  # a grid of two columns
        fig.clear()
        nrows = math.ceil(len(params) / 2)
        axes = [fig.add_subplot(nrows, 2, i + 1) for i in range(len(params))]
    done = [r for r in rows if r["state"] == "complete"]
    for ax, name in zip(axes, params, strict=False):
        p = space["params"][name]
        pts = [(r.get(name, ""), _num(r["value"])) for r in done if r.get(name, "") != ""]
        if not pts:
            _no_data(ax, f"no completed trial set {name}")
        elif p.get("type") == "categorical":
            labels = [json.dumps(c) if isinstance(c, list) else str(c) for c in p.get("choices") or []]
            where = {lab: k for k, lab in enumerate(labels)}
            xs = [where.get(_label(v), -1) for v, _ in pts]
            ax.scatter(xs, [y for _, y in pts], color="tab:blue", s=18)
            ax.set_xticks(range(len(labels)), labels, fontsize=8)
            ax.set_xlim(-0.5, len(labels) - 0.5)
        else:
            ax.scatter([_num(v) for v, _ in pts], [y for _, y in pts], color="tab:blue", s=18)
            low, high = p.get("low"), p.get("high")
            if p.get("log"):
                ax.set_xscale("log")
                if low and high and high > low:
                    ax.set_xlim(low / 1.1, high * 1.1)
            elif low is not None and high is not None and high > low:
                pad = 0.05 * (high - low)
                ax.set_xlim(low - pad, high + pad)
        ax.set_title(name, fontsize=9)
        ax.grid(alpha=0.3)
    return _save(fig, out)


def _label(v: str) -> str:
    """A trials.csv cell as the choice's label: booleans and numbers as the space file writes them."""
    for cast in (int, float):
        try:
            return str(cast(v))
        except ValueError:
            pass
    return v


def tune_body(folder: Path, tmp: Path) -> tuple[str, str]:
    manifest = read_json(folder / MANIFEST)
    if not isinstance(manifest, dict):
        raise RunFolderError(f"{folder / MANIFEST} is not a readable JSON object")
    rows = read_trials(folder)
    space = manifest.get("space") or {}
    results = manifest.get("results") or {}
    direction = str(manifest.get("direction") or "maximize")
    name = str(manifest.get("study") or folder.name)
    note = (f"tune folder: <code>{escape(str(folder))}</code>; base <code>{escape(str(manifest.get('base')))}"
            f"</code>; {direction} {escape(str(manifest.get('metric')))} (IQM over {manifest.get('seeds')} seed(s), "
            f"{manifest.get('total_steps')} env steps each); storage <code>{escape(str(manifest.get('storage')))}"
            f"</code>; {len(rows)} trials: {escape(tally([r['state'] for r in rows]))}")
    parts = heading(f"search: {name}", "", note)
    best = results.get("best")
    parts.append("<h2>Best</h2>")
    if best:
        parts.append(table(["trial", "value", "params", "folder"], [[
            cell(best.get("number")), cell(best.get("value")), cell(best.get("params")),
            cell(best.get("folder"))]]))
        if (folder / "best.yaml").exists():
            parts.append(f'<p class="note">best.yaml, a preset: <code>dqnlab train {escape(str(folder / "best.yaml"))}'
                         f'</code></p><pre>{escape((folder / "best.yaml").read_text())}</pre>')
    else:
        parts.append('<p class="note">no trial has completed yet</p>')
    parts.append(f'<p class="note">env steps spent {results.get("env_steps", "-")}; not spent thanks to pruning '
                 f'{results.get("steps_not_spent", "-")}</p>')
    parts.append("<h2>Search</h2>")
    figs = [figure(history(rows, direction, tmp / "tune_history.png", f"{name}: optimisation history"),
                   "each trial's objective by trial number; crosses: pruned trials at their last reported value; "
                   "line: the best so far"),
            figure(importance(results.get("importances"), tmp / "tune_importance.png"),
                   "parameter importances over the completed trials (Optuna's PED-ANOVA)")]
    parts.append(f'<div class="figures">{"".join(figs)}</div>')
    parts.append(figure(slices(rows, space, tmp / "tune_slices.png"),
                        "slices: each completed trial's objective against each parameter"))
    parts.append("<h2>Trials</h2>")
    params = [p for p in space.get("params") or {} if rows and p in rows[0]]
    body = []
    for r in rows:
        body.append([text_cell(r["number"]), status_cell(r["state"]), text_cell(r["value"]),
                     *(text_cell(r.get(p, "")) for p in params), text_cell(r.get("env_steps", "")),
                     text_cell(r.get("steps_not_spent", "")), report_link(folder, r.get("folder") or None)])
    parts.append(table(["trial", "state", "value", *params, "env steps", "not spent", "report"], body)
                 if rows else '<p class="note">no trials</p>')
    return f"search: {name}", "\n".join(parts)
