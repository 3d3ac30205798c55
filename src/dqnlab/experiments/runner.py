"""Run a grid: every trial not yet finished, on a backend, each failed trial once more, then the table.

The grid folder::

    grid.yaml      the grid file as given
    grid.json      every trial: id, labels, run folder, status (finished / running / failed / interrupted /
                   pending, as ``trial.trial_status`` reads it from the files), error; and every invocation
                   ("runs"): when, backend, workers, trials run, wall seconds
    running/       <trial id>.json while a worker runs that trial (its process id and host, its population)
    trials/<id>/   an ordinary run folder per trial, with done.json once it has finished (failed.json if not)
    populations/<name>/population.json   trials trained together as one population (``fuse="auto"``, see
                   ``experiments.fuse``); its members' run folders are the trials' folders
    trials.csv     one row per trial: labels, status, final score and return, episodes, env steps, wall time
    table.md       the results laid out as the grid's table (002's Table 1), with published numbers beside
    table.csv      the same numbers, one row per table row

Reports read these files, never live objects: ``dqnlab report DIR`` works on a grid folder at any time.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from dqnlab.config import ConfigError
from dqnlab.errors import RunFolderError
from dqnlab.experiments.grid import Grid, config_sha
from dqnlab.io import atomic_write_json, atomic_write_text
from dqnlab.lock import empty_but_lock, holds_files, locked

MAX_ATTEMPTS = 2  # a trial that fails is retried once, then reported as failed


@dataclass
class TrialState:
    id: str
    labels: dict[str, str]
    run_dir: str  # relative to the grid folder
    config_sha: str
    status: str = "pending"  # always as ``trial_status`` reads it from the files
    error: str | None = None
    attempts: int = 0
    skipped: bool = False  # finished before this invocation
    tries: int = 0  # attempts in this invocation (a trial that fails is retried once per invocation)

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


@dataclass
class GridProgress:
    """Where a grid stands while it runs: trials done (finished or failed), running (id, env steps so far, total
    steps), and left (neither)."""

    finished: int
    failed: int
    running: list[tuple[str, int | None, int]]
    left: int
    total: int

    @property
    def done(self) -> int:
        return self.finished + self.failed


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
    from dqnlab.experiments.trial import read_failure, trial_status

    if overwrite and out_dir.exists():
        if not (out_dir / "grid.yaml").exists() and holds_files(out_dir):
            raise RunFolderError(f"{out_dir} is not a grid folder (no grid.yaml); refusing to delete it")
        empty_but_lock(out_dir)
    if holds_files(out_dir) and not (out_dir / "grid.yaml").exists():
        raise RunFolderError(f"{out_dir} holds files but is not a grid folder (no grid.yaml); pick another --out")
    states, changed = [], []
    for trial in grid.trials:
        state = TrialState(trial.id, trial.labels, trial.folder, trial.config_sha)
        run_dir = out_dir / trial.folder
        stored = _stored_sha(run_dir)
        if stored is not None and stored != trial.config_sha:
            changed.append(trial.id)
        state.status = trial_status(out_dir, trial.id, trial.folder)
        state.skipped = state.status == "finished"
        if state.status == "failed":
            state.error, state.attempts = read_failure(run_dir)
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
    """grid.json. Its rows / cols are the table's (the report groups its figures by them): the first row axis
    and the column axis, as ``table_axes`` lays them out."""
    from dqnlab.experiments.table import table_axes

    row_axes, cols = table_axes(grid.axes, grid.table.rows, grid.table.cols)
    atomic_write_json(out_dir / "grid.json", {
        "name": grid.name, "description": grid.description, "source": grid.source, "axes": grid.axes,
        "rows": row_axes[0] if row_axes else None, "cols": cols, "runs": runs,
        "trials": [s.as_json() for s in states]})


def workers_of(backend: Any) -> int:
    """How many tasks a backend runs at once (Ray without a count: this machine's CPUs)."""
    return int(getattr(backend, "workers", None) or os.cpu_count() or 1)


def _previous_runs(out_dir: Path) -> list[dict[str, Any]]:
    """The invocations recorded so far (when, which backend, how many workers, how long, how many trials)."""
    try:
        runs = json.loads((out_dir / "grid.json").read_text()).get("runs", [])
    except (OSError, ValueError, AttributeError):
        return []
    return runs if isinstance(runs, list) else []


def refresh_statuses(out_dir: Path, states: list[TrialState]) -> bool:
    """Read every unfinished trial's state from its files again (see ``trial_status``); whether any changed."""
    from dqnlab.experiments.trial import trial_status

    changed = False
    for s in states:
        if not s.skipped:
            status = trial_status(out_dir, s.id, s.run_dir)
            changed |= status != s.status
            s.status = status
    return changed


def progress_of(out_dir: Path, states: list[TrialState], total_steps: dict[str, int]) -> GridProgress:
    """The grid's progress from its states, with the env steps of each running trial read from its folder."""
    from dqnlab.experiments.trial import trial_steps

    running = [(s.id, trial_steps(out_dir / s.run_dir), total_steps[s.id]) for s in states if s.status == "running"]
    finished = sum(s.status == "finished" for s in states)
    failed = sum(s.status == "failed" for s in states)
    return GridProgress(finished, failed, running, len(states) - finished - failed - len(running), len(states))


def progress_text(p: GridProgress, shown: int = 4) -> str:
    """One line: ``3/9 done, 2 running (s0 1,200/15,000 steps, s1 -/15,000 steps), 4 left``."""
    running = [f"{tid} {'-' if steps is None else format(steps, ',')}/{total:,} steps"
               for tid, steps, total in p.running[:shown]]
    if len(p.running) > shown:
        running.append(f"{len(p.running) - shown} more")
    failed = f" ({p.failed} failed)" if p.failed else ""
    return (f"{p.done}/{p.total} done{failed}, {len(p.running)} running"
            f"{' (' + ', '.join(running) + ')' if running else ''}, {p.left} left")


def _trial_spec(grid: Grid, out: Path, s: TrialState) -> dict[str, Any]:
    from dqnlab.experiments.trial import marker_path

    config = next(t.config for t in grid.trials if t.id == s.id)
    return {"id": s.id, "config": config.model_dump(mode="json"), "config_sha": s.config_sha,
            "run_dir": str(out / s.run_dir), "attempt": s.attempts, "marker": str(marker_path(out, s.id))}


def _task_spec(grid: Grid, out: Path, task: Any) -> dict[str, Any]:
    """A trial's spec (``run_trial``), or a population's (``run_population_task``)."""
    specs = [_trial_spec(grid, out, s) for s in task.states]
    if task.population is None:
        return specs[0]
    return {"population": task.population, "dir": str(out / task.population), "members": specs}


def _member_outcomes(task: Any, outcome: Any) -> list[Any]:
    """One Outcome per trial of ``task``: a population's value holds a record per member (with "error" where
    it failed); an error of the whole population is each member's."""
    from dqnlab.experiments.backends import Outcome

    if task.population is None:
        return [outcome]
    if not outcome.ok:
        return [outcome] * len(task.states)
    records = {r["id"]: r for r in outcome.value["members"]}
    out = []
    for s in task.states:
        r = records.get(s.id)
        if r is None:
            out.append(Outcome(error=f"population {task.population} returned no record of this trial"))
        else:
            out.append(Outcome(error=r["error"]) if "error" in r else Outcome(value=r))
    return out


def _take_outcome(out: Path, s: TrialState, outcome: Any, stopping: bool, notify: Callable) -> bool:
    """Record how one attempt of a trial ended; True if it is to be tried again in this invocation."""
    from dqnlab.experiments.trial import FAILED, marker_path

    marker_path(out, s.id).unlink(missing_ok=True)  # a worker that was killed could not remove it
    if outcome.ok and outcome.value["status"] == "finished":
        s.error = None
        notify("finished", s, outcome.value)
        return False
    if outcome.ok or outcome.interrupted:  # stopped by a signal (after a checkpoint): the next invocation resumes
        notify("interrupted", s, outcome.value)
        return False
    s.error = outcome.error
    run_dir = out / s.run_dir
    run_dir.mkdir(parents=True, exist_ok=True)
    atomic_write_json(run_dir / FAILED, {"id": s.id, "error": s.error, "attempts": s.attempts})
    if s.tries < MAX_ATTEMPTS and not stopping:
        notify("retry", s, None)
        return True
    notify("failed", s, None)
    return False


def run_grid(grid: Grid, out_dir: str | Path | None = None, backend: Any = None, *, overwrite: bool = False,
             on_event: Callable[[str, TrialState, dict[str, Any] | None], None] | None = None,
             on_progress: Callable[[GridProgress], None] | None = None,
             progress_every_s: float = 1.0, fuse: str = "auto", max_members: int = 64) -> GridResult:
    """Run what is left of ``grid`` into ``out_dir`` (default runs/<name>) on ``backend`` (default: a local pool
    of as many workers as CPUs), then write trials.csv and the table. ``on_event(kind, trial, record)`` hears
    of each trial as it starts a round ("start"), ends ("finished" / "retry" / "failed" / "interrupted"), or
    was finished already ("skipped"). ``on_progress(progress)`` hears every ``progress_every_s`` seconds while
    trials run (and grid.json is rewritten then if a trial's state changed). The grid folder is locked while it
    runs (a second ``compare`` into it is refused); each trial locks its own run folder.

    ``fuse="auto"``: the trials that can share a population train together, one population a task, at most
    ``max_members`` trials each (``experiments.fuse`` has the rule); ``"off"``: every trial in a task of its
    own. Either way events, retries and grid.json go trial by trial."""
    from dqnlab.experiments.fuse import check_fuse

    check_fuse(fuse, max_members)
    out = (Path(out_dir) if out_dir is not None else Path("runs") / grid.name).absolute()  # workers may be elsewhere
    with locked(out, "grid folder"):
        return _run_grid(grid, out, backend, overwrite, on_event, on_progress, progress_every_s, fuse, max_members)


def _run_grid(grid: Grid, out: Path, backend: Any, overwrite: bool,
              on_event: Callable[[str, TrialState, dict[str, Any] | None], None] | None,
              on_progress: Callable[[GridProgress], None] | None, progress_every_s: float, fuse: str,
              max_members: int) -> GridResult:
    from dqnlab.experiments.backends import LocalBackend
    from dqnlab.experiments.fuse import plan
    from dqnlab.experiments.table import write_tables
    from dqnlab.experiments.trial import run_task

    t0 = time.perf_counter()
    backend = backend or LocalBackend()
    states = prepare(grid, out, overwrite)
    runs = _previous_runs(out)
    this_run = {"started": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "backend": getattr(backend, "name", "?"),
                "workers": getattr(backend, "workers", None), "fuse": fuse, "populations": 0, "trials_run": 0,
                "wall_s": None}
    runs.append(this_run)
    total_steps = {t.id: t.config.train.total_steps for t in grid.trials}
    notify = on_event or (lambda kind, trial, record: None)
    for s in states:
        if s.skipped:
            notify("skipped", s, None)
    write_state(grid, out, states, runs)

    def tick() -> None:
        if refresh_statuses(out, states):
            write_state(grid, out, states, runs)
        if on_progress is not None:
            on_progress(progress_of(out, states, total_steps))

    todo = [s for s in states if s.status != "finished"]
    first = True
    while todo and not backend.stop_requested:
        for s in todo:
            s.tries += 1
            s.attempts = s.tries
            notify("start", s, None)
        tasks = plan(grid, out, todo, workers_of(backend), fuse if first else "off", max_members)
        if first:
            this_run["populations"] = sum(t.population is not None for t in tasks)
        first = False
        retry = []
        specs = [_task_spec(grid, out, t) for t in tasks]
        for index, outcome in backend.map(run_task, specs, tick=tick, tick_s=progress_every_s):
            for s, member in zip(tasks[index].states, _member_outcomes(tasks[index], outcome), strict=True):
                this_run["trials_run"] += 1
                if _take_outcome(out, s, member, backend.stop_requested, notify):
                    retry.append(s)
            refresh_statuses(out, states)
            write_state(grid, out, states, runs)
            if on_progress is not None:
                on_progress(progress_of(out, states, total_steps))
        todo = retry
    refresh_statuses(out, states)
    this_run["wall_s"] = round(time.perf_counter() - t0, 3)
    write_state(grid, out, states, runs)
    write_tables(out)
    counts: dict[str, int] = {}
    for s in states:
        counts[s.status] = counts.get(s.status, 0) + 1
    return GridResult(out, states, time.perf_counter() - t0, interrupted=backend.stop_requested, counts=counts)
