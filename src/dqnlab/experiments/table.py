"""The grid's results as tables, read from the grid folder's files (never from live objects).

``trials.csv``: one row per trial. ``table.md`` / ``table.csv``: the columns are one axis of the grid (the
table's ``cols``), the rows every other axis but the seed (``rows`` first; study 002's Table 1: games x networks),
and each cell pools its seeds: mean +- sample std (ddof=1) of the final score, the interquartile mean with a 95%
bootstrap interval (rliable's practice), the published number beside it, and the episodes and env steps the trials
took to their stop. A grid of seeds alone gives one row. An interval from fewer than 5 seeds is marked (a dagger
and a footnote in table.md; ``n`` and ``few_seeds`` in table.csv): with 3 it is only [min, max]. A failed trial is
never dropped: its cell says how many of its trials failed, and the failures are listed below the table with their
errors.
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path
from typing import Any

from dqnlab.experiments.trial import read_done
from dqnlab.io import atomic_write_text
from dqnlab.report.stats import MIN_VALUES_FOR_CI, summarize

TRIAL_COLUMNS = ["id", "status", "final_score", "final_return", "episodes", "env_steps", "solved_at_step",
                 "wall_s", "stop_reason", "error"]


def _fmt(x: float | None, digits: int = 2) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return f"{x:.{digits}f}" if abs(x) < 1000 else f"{x:,.0f}"


def trial_rows(grid_dir: Path) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """grid.json and, per trial, its state joined with its summary (``done.json``)."""
    grid = json.loads((grid_dir / "grid.json").read_text())
    rows = []
    for t in grid["trials"]:
        done = read_done(grid_dir / t["run_dir"]) if t["status"] == "finished" else None
        s = done["summary"] if done else {}
        rows.append({**t, "final_score": s.get("final_eval_score"), "final_return": s.get("final_eval_mean"),
                     "final_min": s.get("final_eval_min"),
                     "episodes": s.get("episodes"), "env_steps": s.get("env_steps"),
                     "solved_at_step": s.get("solved_at_step"), "wall_s": s.get("wall_s"),
                     "stop_reason": s.get("stop_reason")})
    return grid, rows


def _write_csv(path: Path, header: list[str], rows: list[list[Any]]) -> None:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(rows)
    atomic_write_text(path, buf.getvalue())


SEED_AXIS = "seed"
ALL_ROW = "all"  # the one row's label where every axis is pooled (a grid of seeds alone)
CELL_COLUMNS = ["mean", "std", "iqm", "ci_low", "ci_high", "n", "few_seeds", "ref", "episodes", "env_steps",
                "finished", "failed"]
FEW = "†"  # marks an interval from fewer than MIN_VALUES_FOR_CI seeds


def table_axes(axes: list[str], rows: str | None, cols: str | None) -> tuple[list[str], str | None]:
    """The axes a table's rows are made of, and its column axis: only the seed axis is pooled. The columns are
    ``cols`` (default: the second axis that is not the seed); the rows ``rows`` (default: the first such axis)
    and then every other axis that is neither the seed nor the columns. A grid of seeds alone has no row axes
    (one row)."""
    others = [a for a in axes if a != SEED_AXIS]
    if cols is None:
        cols = next((a for a in others if a != rows), None) if rows is not None else \
            (others[1] if len(others) > 1 else None)
    first = [rows] if rows is not None else []
    return first + [a for a in others if a not in (rows, cols)], cols


def _table_spec(grid_dir: Path, grid: dict[str, Any]) -> dict[str, Any]:
    import yaml

    from dqnlab.experiments.grid import GridFile

    spec = GridFile.model_validate(yaml.safe_load((grid_dir / "grid.yaml").read_text())).table
    row_axes, cols = table_axes(grid["axes"], spec.rows, spec.cols)
    return {"rows": " / ".join(row_axes) or "trials", "row_axes": row_axes, "cols": cols, "metric": spec.metric,
            "ref": spec.reference, "ref_label": spec.reference_label}


def _row_label(labels: dict[str, str], row_axes: list[str]) -> str:
    return "/".join(labels[a] for a in row_axes) or ALL_ROW


def _cell(group: list[dict[str, Any]], key: str, ref: float | None) -> dict[str, Any]:
    """The statistics of one cell: its trials pooled (the finished ones; the others counted)."""
    done = [r for r in group if r["status"] == "finished" and r[key] is not None]
    cell: dict[str, Any] = {"trials": len(group), "finished": len(done),
                            "failed": sum(r["status"] == "failed" for r in group), "ref": ref}
    if done:
        stats = summarize([r[key] for r in done])
        cell.update(stats, few_seeds=stats["few"])
        cell["episodes"] = sum(r["episodes"] for r in done) / len(done)
        cell["env_steps"] = sum(r["env_steps"] for r in done) / len(done)
        cell["wall_s"] = sum(r["wall_s"] for r in done) / len(done)
        returns = summarize([r["final_return"] for r in done])
        cell["return_mean"], cell["return_std"] = returns["mean"], returns["std"]
        worst = [r["final_min"] for r in done if r["final_min"] is not None]
        cell["return_worst"] = min(worst) if worst else None
    else:
        cell["n"] = 0
    return cell


def write_tables(grid_dir: str | Path) -> dict[str, Any]:
    """Write trials.csv, table.csv and table.md into a grid folder; returns the cells (for tests, reports)."""
    grid_dir = Path(grid_dir)
    grid, rows = trial_rows(grid_dir)
    _write_csv(grid_dir / "trials.csv", ["id", *grid["axes"], *TRIAL_COLUMNS[1:]],
               [[r["id"], *(r["labels"][a] for a in grid["axes"]), r["status"], r["final_score"], r["final_return"],
                 r["episodes"], r["env_steps"], r["solved_at_step"], r["wall_s"], r["stop_reason"],
                 (r["error"] or "").split("\n", 1)[0]] for r in rows])
    spec = _table_spec(grid_dir, grid)
    key = "final_score" if spec["metric"] == "score" else "final_return"
    row_of = {r["id"]: _row_label(r["labels"], spec["row_axes"]) for r in rows}
    row_labels = list(dict.fromkeys(row_of.values()))
    col_labels = list(dict.fromkeys(r["labels"][spec["cols"]] for r in rows)) if spec["cols"] else ["all"]
    cells = {(rl, cl): _cell([r for r in rows if row_of[r["id"]] == rl
                              and (spec["cols"] is None or r["labels"][spec["cols"]] == cl)],
                             key, spec["ref"].get(rl, {}).get(cl))
             for rl in row_labels for cl in col_labels}
    _write_csv(grid_dir / "table.csv",
               [spec["rows"], *(f"{cl} {spec['ref_label'] if k == 'ref' else k}" for cl in col_labels
                                for k in CELL_COLUMNS)],
               [[rl, *(cells[(rl, cl)].get(k) for cl in col_labels for k in CELL_COLUMNS)] for rl in row_labels])
    atomic_write_text(grid_dir / "table.md", _markdown(grid, spec, row_labels, col_labels, cells, rows))
    return {"spec": spec, "cells": cells, "rows": row_labels, "cols": col_labels}


def _cell_text(cell: dict[str, Any], ref_label: str) -> str:
    if "mean" not in cell:
        text = "-"
    elif cell["std"] is None:  # one seed: no spread to show
        text = f"{_fmt(cell['mean'])} (one seed)"
    else:
        text = f"{_fmt(cell['mean'])} ± {_fmt(cell['std'])}"
    if cell["ref"] is not None:
        text += f" ({ref_label}: {_fmt(cell['ref'])})"
    missing = cell["trials"] - cell["finished"]
    if cell["failed"]:
        text += f" **{cell['failed']} of {cell['trials']} failed**"
    elif missing:
        text += f" ({missing} of {cell['trials']} not run yet)"
    return text


def _markdown(grid, spec, row_labels, col_labels, cells, rows) -> str:
    what = "final score" if spec["metric"] == "score" else "final greedy return"
    out = [f"# {grid['name']}", ""]
    if grid.get("description"):
        out += [grid["description"], ""]

    def table(caption: str, key: str, text) -> None:
        """A rows x columns table of ``text(cell)`` for the cells that have ``key``."""
        out.extend([caption, "", "| " + " | ".join([spec["rows"], *col_labels]) + " |",
                    "|" + "---|" * (len(col_labels) + 1)])
        for rl in row_labels:
            texts = [text(cells[(rl, cl)]) if key in cells[(rl, cl)] or key == "n" else "-" for cl in col_labels]
            out.append("| " + " | ".join([rl, *texts]) + " |")
        out.append("")

    refs = f"; {spec['ref_label']}'s published number in brackets" if spec["ref"] else ""
    table(f"{what.capitalize()} (mean ± sample std over the seeds of each cell; the final evaluation's mean over "
          f"its episodes{refs}).", "n", lambda c: _cell_text(c, spec["ref_label"]))
    table("Interquartile mean [95% bootstrap interval] over n seeds, episodes and env steps to the stop (means):",
          "iqm", lambda c: f"{_fmt(c['iqm'])} [{_fmt(c['ci_low'])}, {_fmt(c['ci_high'])}]"
                           f"{FEW if c['few_seeds'] else ''} (n = {c['n']}); "
                           f"{c['episodes']:.0f} episodes, {c['env_steps']:,.0f} steps")
    if any(c.get("few_seeds") for c in cells.values()):
        out += [f"{FEW} fewer than {MIN_VALUES_FOR_CI} seeds: the interval says little (with 3 seeds the IQM is "
                "their mean and the interval is [min, max]); run more seeds for a confidence interval.", ""]
    if spec["metric"] == "score" and any(r["final_score"] != r["final_return"] for r in rows):
        table("Final greedy return (the environment's own reward; mean ± sample std; the worst evaluation episode "
              "of any trial in brackets):", "return_mean",
              lambda c: f"{_fmt(c['return_mean'])} ± {_fmt(c['return_std'])} (worst {_fmt(c['return_worst'])})")
    failed = [r for r in rows if r["status"] == "failed"]
    if failed:
        out += ["## Failed trials", ""]
        out += [f"- `{r['id']}` after {r['attempts']} attempts: {(r['error'] or '').split(chr(10), 1)[0]}"
                for r in failed]
    pending = [r for r in rows if r["status"] not in ("finished", "failed")]
    if pending:
        out += ["", f"{len(pending)} trial(s) not finished yet ({', '.join(r['id'] for r in pending[:5])}"
                f"{', ...' if len(pending) > 5 else ''}): run the grid again to finish them."]
    return "\n".join(out) + "\n"
