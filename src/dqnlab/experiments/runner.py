"""Run a grid: every trial not yet finished, on a backend, each failed trial once more, then the table.

The grid folder::

    grid.yaml      the grid file as given
    grid.json      every trial: id, labels, run folder, status (finished / failed / interrupted / pending), error;
                   and every invocation ("runs"): when, backend, workers, trials run, wall seconds
    trials/<id>/   an ordinary run folder per trial, with done.json once it has finished (failed.json if not)
    trials.csv     one row per trial: labels, status, final score and return, episodes, env steps, wall time
    table.md       the results laid out as the grid's table (002's Table 1), with published numbers beside
    table.csv      the same numbers, one row per table row

Reports read these files, never live objects: ``dqnlab report DIR`` works on a grid folder at any time.
"""

from __future__ import annotations

import json
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from dqnlab.config import ConfigError
from dqnlab.errors import RunFolderError
from dqnlab.experiments.grid import Grid, config_sha
from dqnlab.io import atomic_write_json, atomic_write_text

MAX_ATTEMPTS = 2  # a trial that fails is retried once, then reported as failed


@dataclass
class TrialState:
    id: str
    labels: dict[str, str]
    run_dir: str  # relative to the grid folder
    config_sha: str
    status: str = "pending"
    error: str | None = None
    attempts: int = 0
    skipped: bool = False  # finished before this invocation

    def as_json(self) -> dict[str, Any]:
        return {"id": self.id, "labels": self.labels, "run_dir": self.run_dir, "status": self.status,
                "error": self.error, "attempts": self.attempts, "config_sha": self.config_sha}


@dataclass
class GridResult:
    out_dir: Path
    trials: list[TrialState]
    wall_s: float
    interrupted: bool = False
    counts: dict[str, int] = field(default_factory=dict)


def _stored_sha(run_dir: Path) -> str | None:
    from dqnlab.training.evaluate import read_run_config

    if not (run_dir / "config.yaml").is_file():
        return None
    try:
        return config_sha(read_run_config(run_dir))
    except (ConfigError, OSError):
        return "unreadable"


def prepare(grid: Grid, out_dir: Path, overwrite: bool) -> list[TrialState]:
    """The grid folder and every trial's state; refuses (RunFolderError) a folder whose trials ran with other
    configs, unless ``overwrite`` starts the grid afresh."""
    from dqnlab.experiments.trial import read_done

    if overwrite and out_dir.exists():
        if not (out_dir / "grid.yaml").exists() and any(out_dir.iterdir()):
            raise RunFolderError(f"{out_dir} is not a grid folder (no grid.yaml); refusing to delete it")
        shutil.rmtree(out_dir)
    if out_dir.exists() and any(out_dir.iterdir()) and not (out_dir / "grid.yaml").exists():
        raise RunFolderError(f"{out_dir} holds files but is not a grid folder (no grid.yaml); pick another --out")
    states, changed = [], []
    for trial in grid.trials:
        state = TrialState(trial.id, trial.labels, trial.folder, trial.config_sha)
        run_dir = out_dir / trial.folder
        stored = _stored_sha(run_dir)
        if stored is not None and stored != trial.config_sha:
            changed.append(trial.id)
        elif read_done(run_dir) is not None:
            state.status, state.skipped = "finished", True
        states.append(state)
    if changed:
        shown = ", ".join(changed[:3]) + (f" and {len(changed) - 3} more" if len(changed) > 3 else "")
        raise RunFolderError(
            f"{out_dir}: {len(changed)} trial(s) ran with a config other than the grid's now ({shown}); "
            "pass --overwrite to start the grid afresh, or pick another --out")
    out_dir.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out_dir / "grid.yaml", grid.text)
    return states


def write_state(grid: Grid, out_dir: Path, states: list[TrialState], runs: list[dict[str, Any]]) -> None:
    atomic_write_json(out_dir / "grid.json", {
        "name": grid.name, "description": grid.description, "source": grid.source, "axes": grid.axes,
        "rows": grid.table.rows, "cols": grid.table.cols, "runs": runs, "trials": [s.as_json() for s in states]})


def _previous_runs(out_dir: Path) -> list[dict[str, Any]]:
    """The invocations recorded so far (when, which backend, how many workers, how long, how many trials)."""
    try:
        runs = json.loads((out_dir / "grid.json").read_text()).get("runs", [])
    except (OSError, ValueError, AttributeError):
        return []
    return runs if isinstance(runs, list) else []


def run_grid(grid: Grid, out_dir: str | Path | None = None, backend: Any = None, *, overwrite: bool = False,
             on_event: Callable[[str, TrialState, dict[str, Any] | None], None] | None = None) -> GridResult:
    """Run what is left of ``grid`` into ``out_dir`` (default runs/<name>) on ``backend`` (default: a local pool
    of as many workers as CPUs), then write trials.csv and the table. ``on_event(kind, trial, record)`` hears
    of each trial as it starts a round ("start"), ends ("finished" / "retry" / "failed" / "interrupted"), or
    was finished already ("skipped")."""
    from dqnlab.experiments.backends import LocalBackend
    from dqnlab.experiments.table import write_tables
    from dqnlab.experiments.trial import FAILED, run_trial

    t0 = time.perf_counter()
    out = (Path(out_dir) if out_dir is not None else Path("runs") / grid.name).absolute()  # workers may be elsewhere
    backend = backend or LocalBackend()
    states = prepare(grid, out, overwrite)
    runs = _previous_runs(out)
    this_run = {"started": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "backend": getattr(backend, "name", "?"),
                "workers": getattr(backend, "workers", None), "trials_run": 0, "wall_s": None}
    runs.append(this_run)
    by_id = {t.id: t for t in grid.trials}
    notify = on_event or (lambda kind, trial, record: None)
    for s in states:
        if s.skipped:
            notify("skipped", s, None)
    write_state(grid, out, states, runs)
    todo = [s for s in states if s.status != "finished"]
    while todo and not backend.stop_requested:
        specs = []
        for s in todo:
            s.attempts += 1
            specs.append({"id": s.id, "config": by_id[s.id].config.model_dump(mode="json"),
                          "config_sha": s.config_sha, "run_dir": str(out / s.run_dir), "attempt": s.attempts})
            notify("start", s, None)
        retry = []
        for index, outcome in backend.map(run_trial, specs):
            s = todo[index]
            this_run["trials_run"] += 1
            if outcome.ok and outcome.value["status"] == "finished":
                s.status, s.error = "finished", None
                notify("finished", s, outcome.value)
            elif outcome.ok:  # stopped by Ctrl-C / SIGTERM after a checkpoint: the next invocation resumes it
                s.status = "interrupted"
                notify("interrupted", s, outcome.value)
            elif s.attempts < MAX_ATTEMPTS and not backend.stop_requested:
                s.status, s.error = "retrying", outcome.error
                retry.append(s)
                notify("retry", s, None)
            else:
                s.status, s.error = "failed", outcome.error
                run_dir = out / s.run_dir
                run_dir.mkdir(parents=True, exist_ok=True)
                atomic_write_json(run_dir / FAILED, {"id": s.id, "error": s.error, "attempts": s.attempts})
                notify("failed", s, None)
            write_state(grid, out, states, runs)
        todo = retry
    for s in states:
        if s.status == "retrying":  # stopped before the retry ran
            s.status = "interrupted"
    this_run["wall_s"] = round(time.perf_counter() - t0, 3)
    write_state(grid, out, states, runs)
    write_tables(out)
    counts: dict[str, int] = {}
    for s in states:
        counts[s.status] = counts.get(s.status, 0) + 1
    return GridResult(out, states, time.perf_counter() - t0, interrupted=backend.stop_requested, counts=counts)
