"""One grid trial, as a worker runs it: a plain top-level function of plain data (so any backend can ship it to
another process or machine), whose results land in the trial's run folder.

A trial that finishes leaves ``done.json`` (its summary, config fingerprint and attempts) and is never run again.
A trial folder with a checkpoint but no ``done.json`` was interrupted or failed: the next attempt resumes it from
its last good checkpoint (a damaged one: from scratch).
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

from dqnlab.config import validate
from dqnlab.io import atomic_write_json
from dqnlab.training import checkpoint as ckpt
from dqnlab.training.run import resume, run

DONE = "done.json"
FAILED = "failed.json"


def read_done(run_dir: Path) -> dict[str, Any] | None:
    """The record of a finished trial, or None (absent or unreadable: then it is not finished)."""
    try:
        done = json.loads((run_dir / DONE).read_text())
    except (OSError, ValueError):
        return None
    return done if isinstance(done, dict) and done.get("status") == "finished" else None


def run_trial(spec: dict[str, Any]) -> dict[str, Any]:
    """``spec``: {"id", "config" (a RunConfig as JSON data), "config_sha", "run_dir", "attempt"}. Returns
    {"id", "status": "finished" | "interrupted", "summary", "wall_s"}; an error raises, for the grid to retry."""
    run_dir = Path(spec["run_dir"])
    done = read_done(run_dir)
    if done is not None:
        return done
    cfg = validate(spec["config"])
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
        (run_dir / FAILED).unlink(missing_ok=True)
    return record
