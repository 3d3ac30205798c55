"""``report.html`` for a run folder or a grid folder: one self-contained file that opens offline.

Every image is embedded as a base64 ``data:`` URI, the CSS and the one script are inline; nothing is fetched.

- A run folder (it has ``config.yaml``): the run's name and description, a table of ``summary.json``, the training
  curve and the evaluations, the panels of the metrics families (``dqnlab.envs.metrics``) where the run folder has
  their data (study 002's MountainCar figures, study 001's actions and distance, QWOP's greedy distance, crowd
  navigation's ends, study 000's figures where ``values.csv`` exists), the resolved config, and
  ``recording.gif`` / ``recording.mp4`` if there.
- A grid folder (it has ``grid.json``): the grid's table (``table.csv``), its failures with their errors, per cell
  of the (rows, cols) axes a training band and the evaluations of its finished trials (the other axes, seeds,
  pooled), and the trials with links to their own reports where those exist.
- A population folder (it has ``population.json``): the pooled summary over the members (the IQM of the final
  evaluations with its bootstrap interval, how many reached the stop threshold and the env steps to it), every
  member's training curve and evaluations overlaid with the median over the members and its interquartile band,
  the members that failed with their errors, a row per member (the settings in which members differ, status,
  env steps, final and best evaluation, solved at, wall time) with links to their own reports where those exist.
- A tune folder (it has ``tune.json``, from ``dqnlab tune``): the best trial and best.yaml, the optimisation
  history, the parameter importances, a slice per parameter, and the trials (``report.tune``).

The inline script sets ``document.body.dataset.images = "<loaded>/<total>"`` once the page's ``load`` event fires,
counting the ``img`` elements that decoded (``complete`` and ``naturalWidth > 0``): a headless browser can check
that every figure shows.
"""

from __future__ import annotations

import csv
import io
import re
from collections.abc import Callable
from html import escape
from pathlib import Path
from typing import Any

import yaml

from dqnlab.envs.metrics import Panel, report_panels
from dqnlab.errors import RunFolderError
from dqnlab.io import atomic_write_text
from dqnlab.population.folder import MANIFEST
from dqnlab.report import plots
from dqnlab.report.page import (
    REPORT_NAME,
    cell,
    data_uri,
    failures,
    figure,
    heading,
    page,
    read_json,
    report_link,
    status_cell,
    table,
    tally,
    text_cell,
)
from dqnlab.report.population import population_body
from dqnlab.report.tune import is_tune_folder, tune_body

PLOTS_DIR = "plots"
FAILED_STATUSES = ("failed", "interrupted")


# ---------------------------------------------------------------- a grid's table files


def _csv_table(path: Path) -> str | None:
    """``table.csv`` as an HTML table, whatever its columns; None when missing or empty."""
    try:
        rows = list(csv.reader(io.StringIO(path.read_text())))
    except (OSError, csv.Error):
        return None
    rows = [r for r in rows if r]
    if not rows:
        return None
    header, body = rows[0], rows[1:]
    width = max(len(header), *(len(r) for r in body)) if body else len(header)
    header = header + [""] * (width - len(header))
    return table(header, [[text_cell(c) for c in r + [""] * (width - len(r))] for r in body])


def _markdown_body(text: str) -> str:
    """table.md as HTML: its pipe tables as tables, its other lines as paragraphs (headings left to the page,
    ``**bold**`` and backticks shown plainly)."""
    out: list[str] = []
    block: list[list[str]] = []

    def flush() -> None:
        if block:
            header, *body = block
            out.append(table(header, [[text_cell(c) for c in r] for r in body]))
            block.clear()

    for line in text.splitlines():
        line = line.strip()
        if line.startswith("|"):
            cells = [c.strip().replace("**", "") for c in line.strip("|").split("|")]
            if not all(set(c) <= set("-: ") for c in cells):
                block.append(cells)
            continue
        flush()
        if line and not line.startswith("# "):
            tag = "h3" if line.startswith("## ") else "p"
            out.append(f"<{tag}>{escape(line.lstrip('#- ').replace('**', '').replace('`', ''))}</{tag}>")
    flush()
    return "\n".join(out)


# ---------------------------------------------------------------- a run


def _panel_figures(panel: Panel, run_dir: Path, tmp: Path) -> str:
    """A metrics family's panel drawn: one figure, or several in a row (``caption`` by file name)."""
    draw = getattr(plots, panel.plot)
    if isinstance(panel.caption, str):
        return figure(draw(run_dir, tmp / f"{panel.plot}.png"), panel.caption)
    pngs = draw(run_dir, tmp / panel.plot)
    return f'<div class="figures">{"".join(figure(p, panel.caption[p.name]) for p in pngs)}</div>'


def _run_body(run_dir: Path, tmp: Path, window: int) -> tuple[str, str]:
    config_text = (run_dir / "config.yaml").read_text() if (run_dir / "config.yaml").exists() else ""
    try:
        config = yaml.safe_load(config_text) or {}
    except yaml.YAMLError:
        config = {}
    config = config if isinstance(config, dict) else {}
    summary = read_json(run_dir / "summary.json")
    summary = summary if isinstance(summary, dict) else {}
    name = str(config.get("name") or summary.get("name") or run_dir.name)
    description = str(config.get("description") or "")
    parts = heading(name, description, f"run folder: <code>{escape(str(run_dir))}</code>")

    parts.append("<h2>Summary</h2>")
    if summary:
        parts.append(table(["field", "value"], [[f"<td>{escape(str(k))}</td>", cell(v)] for k, v in
                                                  summary.items()]))
    else:
        parts.append('<p class="note">no summary.json (the run has not written one yet)</p>')

    figures = [
        figure(plots.training_curve(run_dir, tmp / "training.png", window=window),
                f"score (or return) per training episode and its trailing mean over {window} episodes"),
        figure(plots.eval_curve([run_dir], tmp / "evals.png"), "greedy evaluation mean against env steps"),
    ]
    parts.append("<h2>Training</h2>")
    parts.append(f'<div class="figures">{"".join(figures)}</div>')

    for panel in report_panels():  # each metrics family's panels, where the run folder has their data
        if plots.has_data(run_dir, panel.file, panel.column):
            parts.append(f"<h2>{escape(panel.title)}</h2>")
            parts.append(_panel_figures(panel, run_dir, tmp))

    gif, mp4 = run_dir / "recording.gif", run_dir / "recording.mp4"
    if gif.exists() or mp4.exists():
        parts.append("<h2>Recording</h2>")
        if gif.exists():
            parts.append(f'<figure><img class="recording" alt="recording" src="{data_uri(gif, "image/gif")}">'
                         "<figcaption>recording.gif</figcaption></figure>")
        if mp4.exists():
            parts.append(f'<figure><video controls muted loop src="{data_uri(mp4, "video/mp4")}"></video>'
                         "<figcaption>recording.mp4</figcaption></figure>")

    parts.append("<h2>Resolved config</h2>")
    parts.append(f"<pre>{escape(config_text) if config_text else 'no config.yaml'}</pre>")
    return name, "\n".join(parts)


# ---------------------------------------------------------------- a grid


def _trial_dir(grid_dir: Path, trial: dict[str, Any]) -> Path | None:
    rel = trial.get("run_dir")
    return grid_dir / str(rel) if rel else None


def _grid_body(grid_dir: Path, tmp: Path, window: int, trial_reports: bool) -> tuple[str, str]:
    spec = read_json(grid_dir / "grid.json")
    if not isinstance(spec, dict):
        raise RunFolderError(f"{grid_dir / 'grid.json'} is not a readable JSON object")
    name = str(spec.get("name") or grid_dir.name)
    description = str(spec.get("description") or "")
    axes = [str(a) for a in spec.get("axes") or []]
    row_axis, col_axis = spec.get("rows"), spec.get("cols")
    trials = [t for t in spec.get("trials") or [] if isinstance(t, dict)]
    for t in trials:
        t["labels"] = t.get("labels") if isinstance(t.get("labels"), dict) else {}

    counts = tally([str(t.get("status")) for t in trials])
    parts = heading(name, description, f"grid folder: <code>{escape(str(grid_dir))}</code>; axes: "
                    f"{escape(', '.join(axes) or '-')}; {len(trials)} trials: {escape(counts)}")

    parts.append("<h2>Results</h2>")
    numbers = _csv_table(grid_dir / "table.csv")
    if (grid_dir / "table.md").exists():
        parts.append(_markdown_body((grid_dir / "table.md").read_text()))
        if numbers is not None:
            parts.append(f"<details><summary>every number (table.csv)</summary>{numbers}</details>")
    elif numbers is not None:
        parts.append(numbers)
    else:
        parts.append('<p class="note">no table yet</p>')

    parts += failures([(str(t.get("status")), str(t.get("id")), t.get("error")) for t in trials
                        if t.get("status") in FAILED_STATUSES])

    # one group per (rows, cols) cell, in the order the trials come; the other axes (seeds) pooled
    groups: dict[tuple[str | None, str | None], list[dict[str, Any]]] = {}
    for t in trials:
        key = (t["labels"].get(row_axis) if row_axis else None, t["labels"].get(col_axis) if col_axis else None)
        groups.setdefault(key, []).append(t)
    pooled = [a for a in axes if a not in (row_axis, col_axis)]

    def group_label(key: tuple[str | None, str | None]) -> str:
        named = [f"{a} = {v}" for a, v in zip((row_axis, col_axis), key, strict=True) if a]
        return ", ".join(named) or "all trials"

    parts.append("<h2>Training by cell</h2>")
    parts.append(f'<p class="note">finished trials only; pooled over: {escape(", ".join(pooled) or "-")}</p>')
    band_groups: dict[str, list[Path]] = {}
    for i, (key, members) in enumerate(groups.items()):
        label = group_label(key)
        done = [(t, d) for t in members if t.get("status") == "finished"
                and (d := _trial_dir(grid_dir, t)) is not None and d.is_dir()]
        dirs = [d for _, d in done]
        parts.append(f"<h3>{escape(label)}</h3>")
        parts.append(f'<p class="note">{len(dirs)} finished of {len(members)} trials</p>')
        if not dirs:
            continue
        band_groups[label] = dirs
        seeds = [", ".join(f"{a}={t['labels'].get(a)}" for a in pooled) or str(t.get("id")) for t, _ in done]
        slug = re.sub(r"[^A-Za-z0-9._-]+", "_", label).strip("_") or str(i)
        band = plots.training_band(dirs, tmp / f"training_{slug}.png", label=label, window=window, title=label)
        ev = plots.eval_curve(dirs, tmp / f"evals_{slug}.png", labels=seeds, title=f"{label}: greedy evaluations")
        band_caption = f"{label}: mean over trials of the trailing mean ({window} episodes), min-max band over trials"
        ev_caption = f"{label}: greedy evaluation mean against env steps, one line per trial"
        parts.append(f'<div class="figures">{figure(band, band_caption)}{figure(ev, ev_caption)}</div>')
    if len(band_groups) > 1:
        parts.append("<h2>All cells</h2>")
        parts.append(figure(plots.group_band(band_groups, tmp / "band_all.png", window=window, title=name),
                             "every cell's mean training curve, min-max band over its trials"))

    parts.append("<h2>Trials</h2>")
    rows = []
    for t in trials:
        link = report_link(grid_dir, t.get("run_dir"), _writer(window) if trial_reports else None)
        rows.append([f"<td>{escape(str(t.get('id')))}</td>",
                     *(f"<td>{escape(str(t['labels'].get(a, '')))}</td>" for a in axes),
                     status_cell(str(t.get("status"))), link])
    parts.append(table(["id", *axes, "status", "report"], rows) if trials else '<p class="note">no trials</p>')
    return name, "\n".join(parts)


# ---------------------------------------------------------------- entry point


def _writer(window: int) -> Callable[[Path], Path]:
    """What writes a trial's or a member's own report, for the page that links it."""
    return lambda run_dir: write_report(run_dir, window=window)


def write_report(path: str | Path, *, window: int = 20, trial_reports: bool = False) -> Path:
    """Write ``report.html`` into ``path``, a tune folder (``tune.json``), a grid folder (``grid.json``), a
    population folder (``population.json``) or a run folder (``config.yaml``), and return its path.
    ``trial_reports``: for a grid or a population, write each trial's (member's) own report first, so the page
    links them."""
    folder = Path(path)
    plots_dir = folder / PLOTS_DIR  # the PNGs stay beside the page, for papers and slides; the page embeds them
    if is_tune_folder(folder):
        title, body = tune_body(folder, plots_dir)
    elif (folder / "grid.json").exists():
        title, body = _grid_body(folder, plots_dir, window, trial_reports)
    elif (folder / MANIFEST).exists():
        title, body = population_body(folder, plots_dir, window, _writer(window) if trial_reports else None)
    elif (folder / "config.yaml").exists():
        title, body = _run_body(folder, plots_dir, window)
    else:
        raise RunFolderError(f"{folder} is neither a run folder (no config.yaml), a grid folder (no grid.json), "
                             f"a population folder (no {MANIFEST}) nor a tune folder (no tune.json)")
    out = folder / REPORT_NAME
    atomic_write_text(out, page(title, body))
    return out


__all__ = ["write_report", "REPORT_NAME"]
