"""One grid trial, as a worker runs it: a plain top-level function of plain data (so any backend can ship it to
another process or machine), whose results land in the trial's run folder.

A trial that finishes leaves ``done.json`` (its summary, config fingerprint and attempts) and is never run again.
A trial folder with a checkpoint but no ``done.json`` was interrupted or failed: the next attempt resumes it from
its last good checkpoint (a damaged one: from scratch). While a worker runs a trial, ``running/<id>.json`` in the
grid folder names its process; ``trial_status`` reads these files, and is the one place a trial's state is decided
(``grid.json`` and ``dqnlab compare --list`` both use it).

``run_population_task`` runs several trials as one population (``experiments.fuse`` says which) and leaves the
same files in each trial's folder; ``run_task`` is what a backend runs: either of the two, as its spec says.
"""

from __future__ import annotations

import csv
import json
import os
import socket
import time
from pathlib import Path
from typing import Any

from dqnlab.config import RunConfig, validate
from dqnlab.io import atomic_write_json
from dqnlab.population.run import is_population, resume_population, train_population
from dqnlab.training import checkpoint as ckpt
from dqnlab.training.run import resume, run

DONE = "done.json"
FAILED = "failed.json"
RUNNING_DIR = "running"  # in the grid folder: <trial id>.json while a worker runs that trial
STATUSES = ("finished", "running", "failed", "interrupted", "pending")


def read_done(run_dir: Path) -> dict[str, Any] | None:
    """The record of a finished trial, or None (absent or unreadable: then it is not finished)."""
    try:
        done = json.loads((run_dir / DONE).read_text())
    except (OSError, ValueError):
        return None
    return done if isinstance(done, dict) and done.get("status") == "finished" else None


def marker_path(grid_dir: Path, trial_id: str) -> Path:
    """Where a worker says that it runs ``trial_id``: ``running/<id>.json`` in the grid folder (not in the run
    folder, which a fresh start replaces)."""
    return grid_dir / RUNNING_DIR / f"{trial_id}.json"


def _alive(marker: dict[str, Any]) -> bool:
    """Whether the process a marker names still runs (a marker from another machine is taken at its word)."""
    if marker.get("host") != socket.gethostname():
        return True
    try:
        os.kill(int(marker["pid"]), 0)
    except PermissionError:
        return True
    except (KeyError, TypeError, ValueError, OSError):
        return False
    return True


def running_marker(grid_dir: Path, trial_id: str) -> dict[str, Any] | None:
    """The marker of a worker running ``trial_id`` now, or None (absent, unreadable, or its process is gone)."""
    try:
        marker = json.loads(marker_path(grid_dir, trial_id).read_text())
    except (OSError, ValueError):
        return None
    return marker if isinstance(marker, dict) and _alive(marker) else None


def trial_status(grid_dir: Path, trial_id: str, run_dir: str | Path) -> str:
    """A trial's state from its files, one of ``STATUSES``: finished (``done.json``), running (a live worker's
    marker), failed (``failed.json``: its last attempt failed), interrupted (started: a checkpoint or a config,
    so the next run resumes it), pending (never started)."""
    folder = grid_dir / run_dir
    if read_done(folder) is not None:
        return "finished"
    if running_marker(grid_dir, trial_id) is not None:
        return "running"
    if (folder / FAILED).is_file():
        return "failed"
    if ckpt.has_checkpoint(folder / "checkpoints") or (folder / "config.yaml").is_file():
        return "interrupted"
    return "pending"


def read_failure(run_dir: Path) -> tuple[str | None, int]:
    """The error and attempts ``failed.json`` records, or (None, 0)."""
    try:
        failed = json.loads((run_dir / FAILED).read_text())
        return str(failed.get("error")), int(failed.get("attempts", 0))
    except (OSError, ValueError, AttributeError, TypeError):
        return None, 0


def _last_csv_value(path: Path, column: str) -> str | None:
    """``column`` of the last complete row of a CSV file, reading only its first line and its last 4 kB."""
    try:
        with path.open("rb") as f:
            header = next(csv.reader([f.readline().decode("utf-8", "replace")]), [])
            f.seek(0, os.SEEK_END)
            f.seek(max(0, f.tell() - 4096))
            lines = f.read().decode("utf-8", "replace").splitlines()
    except OSError:
        return None
    if column not in header:
        return None
    for row in csv.reader(reversed(lines[1:])):  # the first line read may be cut
        if len(row) == len(header) and row != header:
            return row[header.index(column)]
    return None


def trial_steps(run_dir: Path) -> int | None:
    """How far a trial has come, in env steps: the later of its last episode (``metrics.csv``) and its last
    checkpoint's summary; None before either exists."""
    steps = []
    last = _last_csv_value(run_dir / "metrics.csv", "step")
    if last is not None and last.isdigit():
        steps.append(int(last))
    try:
        steps.append(int(json.loads((run_dir / "summary.json").read_text())["env_steps"]))
    except (OSError, ValueError, KeyError, TypeError):
        pass
    return max(steps) if steps else None


def run_trial(spec: dict[str, Any]) -> dict[str, Any]:
    """``spec``: {"id", "config" (a RunConfig as JSON data), "config_sha", "run_dir", "attempt"} and optionally
    "marker" (where to say that this process runs it, see ``marker_path``). Returns {"id", "status": "finished" |
    "interrupted", "summary", "wall_s"}; an error raises, for the grid to retry."""
    run_dir = Path(spec["run_dir"])
    done = read_done(run_dir)
    if done is not None:
        return done
    cfg = validate(spec["config"])
    marker = _mark(spec)
    try:
        return _run(spec, cfg, run_dir)
    finally:
        if marker is not None:
            marker.unlink(missing_ok=True)


def _mark(spec: dict[str, Any], population: str | None = None) -> Path | None:
    """Write the trial's running marker, if its spec names one; its path."""
    marker = Path(spec["marker"]) if spec.get("marker") else None
    if marker is not None:
        marker.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_json(marker, {"id": spec["id"], "pid": os.getpid(), "host": socket.gethostname(),
                                   "attempt": spec.get("attempt", 1), "started": time.time(),
                                   **({"population": population} if population else {})})
    return marker


def _run(spec: dict[str, Any], cfg: RunConfig, run_dir: Path) -> dict[str, Any]:
    (run_dir / FAILED).unlink(missing_ok=True)  # tried again: its state is this attempt's
    t0 = time.perf_counter()
    if ckpt.has_checkpoint(run_dir / "checkpoints"):
        try:
            result = resume(run_dir, progress=False)
        except ckpt.CheckpointError:
            result = run(cfg, run_dir, progress=False, overwrite=True)
    else:
        run_dir.parent.mkdir(parents=True, exist_ok=True)
        result = run(cfg, run_dir, progress=False, overwrite=True)
    summary = result.summary
    record = {"id": spec["id"], "status": summary["status"], "summary": summary,
              "config_sha": spec["config_sha"], "attempt": spec.get("attempt", 1),
              "wall_s": round(time.perf_counter() - t0, 3)}
    if summary["status"] == "finished":
        atomic_write_json(run_dir / DONE, record)
    return record


def run_task(spec: dict[str, Any]) -> dict[str, Any]:
    """What a grid's backend runs: a population (a spec with "members", see ``run_population_task``) or one
    trial (``run_trial``)."""
    return run_population_task(spec) if "members" in spec else run_trial(spec)


def run_population_task(spec: dict[str, Any]) -> dict[str, Any]:
    """``spec``: {"population" (its folder's name in the grid folder), "dir" (that folder), "members" (a
    ``run_trial`` spec per trial)}. Trains the members as one population into "dir" (population.json there),
    each into its trial's own run folder; resumes the population if "dir" holds one already. Leaves each
    finished member's ``done.json`` (the record ``run_trial`` returns) and each failed member's ``failed.json``.
    Returns {"population", "members": [a record per member: as ``run_trial``'s, or with "error" if it
    failed]}; an error of the population as a whole raises, for the grid to retry its trials one by one."""
    folder, members = Path(spec["dir"]), spec["members"]
    markers = [_mark(m, spec["population"]) for m in members]
    try:
        t0 = time.perf_counter()
        for m in members:
            (Path(m["run_dir"]) / FAILED).unlink(missing_ok=True)
        if is_population(folder):
            result = resume_population(folder, progress=False)
        else:
            result = train_population([validate(m["config"]) for m in members], folder,
                                      dirs=[m["run_dir"] for m in members], progress=False, overwrite=True)
        wall_s = round(time.perf_counter() - t0, 3)
        rows = {os.path.normpath(r["dir"]): r for r in result.members}
        return {"population": spec["population"],
                "members": [_member_record(m, rows.get(os.path.normpath(m["run_dir"])), spec["population"], wall_s)
                            for m in members]}
    finally:
        for marker in markers:
            if marker is not None:
                marker.unlink(missing_ok=True)


def _member_record(m: dict[str, Any], row: dict[str, Any] | None, population: str, wall_s: float
                   ) -> dict[str, Any]:
    """A member's record, as ``run_trial`` gives a trial's; its done.json or failed.json written."""
    run_dir = Path(m["run_dir"])
    status = row["status"] if row is not None else "missing"
    record = {"id": m["id"], "status": status, "summary": (row or {}).get("summary") or {},
              "config_sha": m["config_sha"], "attempt": m.get("attempt", 1), "wall_s": wall_s,
              "population": population}
    if status == "finished":
        atomic_write_json(run_dir / DONE, record)
    elif status != "interrupted":
        why = (row or {}).get("error") or (f"it ended {status}" if row is not None else
                                           "its population did not train it")
        record["error"] = f"dqnlab.errors.RunStopped: {why} (a member of {population})"
        atomic_write_json(run_dir / FAILED, {"id": m["id"], "error": record["error"],
                                             "attempts": m.get("attempt", 1)})
    return record
