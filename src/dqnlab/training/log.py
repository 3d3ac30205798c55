"""The run's records: CSV files appended a line at a time, and the live progress line."""

from __future__ import annotations

import csv
import io
import sys
import time
from pathlib import Path
from typing import Any, TextIO

from dqnlab.io import atomic_write_text

VALUES_COLUMNS = ["episode", "t", "q_taken", "return"]
# metrics.csv and evals.csv have the columns of the run's metrics families: dqnlab.envs.metrics.metrics_columns
# and evals_columns


def _fmt(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def _header(path: Path) -> list[str] | None:
    """The column names of an existing CSV's first line; None when the file is missing, empty or its first line
    is torn."""
    try:
        with open(path, newline="") as fh:
            first = fh.readline()
    except FileNotFoundError:
        return None
    return first.rstrip("\r\n").split(",") if first.endswith("\n") else None


class CsvLog:
    """Append-only CSV; each row is flushed as it is written, so a crash loses at most the line in flight.

    ``columns``: the columns the run declares. A file already on disk (a resumed run, a run folder of an older
    version) keeps its own header, and its rows continue under it: a declared column it lacks is left out. A
    key of a row that is not a declared column is a mistake: with ``strict`` (the default) it raises ValueError
    naming the key and the columns; otherwise it is dropped."""

    def __init__(self, path: Path, columns: list[str], strict: bool = True):
        self.path = path
        self.declared = list(columns)
        self.strict = strict
        header = _header(path)
        self.columns = header if header is not None else self.declared
        if header is None:
            with open(path, "w", newline="") as fh:  # new, or a header torn by a crash before any row
                fh.write(",".join(self.columns) + "\n")
        self._fh: TextIO = open(path, "a", newline="")
        self._known = set(self.declared) | set(self.columns)

    def write(self, row: dict[str, Any]) -> None:
        if self.strict:
            unknown = [k for k in row if k not in self._known]
            if unknown:
                raise ValueError(f"{self.path.name}: no column for {', '.join(map(repr, unknown))}; its columns "
                                 f"are {', '.join(self.declared)}")
        self._fh.write(",".join(_fmt(row.get(c)) for c in self.columns) + "\n")
        self._fh.flush()

    def close(self) -> None:
        self._fh.close()


def read_csv(path: Path) -> list[dict[str, str]]:
    """Rows of a run's CSV; a torn last line (a crash mid-write) is left out."""
    if not path.exists():
        return []
    text = path.read_text()
    lines = text.splitlines(keepends=True)
    if lines and not lines[-1].endswith("\n"):
        lines = lines[:-1]
    if not lines:
        return []
    reader = csv.DictReader(io.StringIO("".join(lines)))
    n = len(reader.fieldnames or [])
    return [row for row in reader if len(row) == n and None not in row.values()]


def truncate_csv(path: Path, columns: list[str], keep: Any) -> None:
    """Rewrite ``path`` with only the rows for which ``keep(row)`` is true (used on resume, so the records
    continue from the checkpoint and the rows of the lost stretch do not appear twice). The file keeps its own
    header; ``columns`` are for a file that has none yet."""
    columns = _header(path) or columns
    rows = [r for r in read_csv(path) if keep(r)]
    out = io.StringIO()
    out.write(",".join(columns) + "\n")
    for r in rows:
        out.write(",".join(r.get(c, "") for c in columns) + "\n")
    atomic_write_text(path, out.getvalue())


class Progress:
    """One live line: steps, steps/s, episodes, recent return, epsilon, loss. Rewritten in place on a terminal,
    printed every ``every_s`` seconds otherwise."""

    def __init__(self, total_steps: int, enabled: bool = True, stream: TextIO | None = None):
        self.total = total_steps
        self.enabled = enabled
        self.stream = stream or sys.stderr
        self.tty = self.stream.isatty()
        self.every_s = 0.25 if self.tty else 10.0
        self._last = 0.0
        self._t0 = time.perf_counter()
        self._s0: int | None = None

    def update(self, step: int, episodes: int, returns: list[float], epsilon: float,
               loss: float | None, extra: str = "", force: bool = False) -> None:
        """``returns``: the training returns so far; the line shows the mean of the last 20."""
        if not self.enabled:
            return
        now = time.perf_counter()
        if self._s0 is None:
            self._s0, self._t0 = step, now
        if not force and now - self._last < self.every_s:
            return
        self._last = now
        rate = (step - self._s0) / max(now - self._t0, 1e-9)
        ret = f"{sum(returns[-20:]) / len(returns[-20:]):.1f}" if returns else "-"
        lss = "-" if loss is None else f"{loss:.4f}"
        line = (f"step {step}/{self.total}  {rate:,.0f} steps/s  episodes {episodes}  return {ret}  "
                f"eps {epsilon:.3f}  loss {lss}{extra}")
        if self.tty:
            self.stream.write("\r\033[K" + line)
        else:
            self.stream.write(line + "\n")
        self.stream.flush()

    def message(self, text: str) -> None:
        if not self.enabled:
            return
        if self.tty:
            self.stream.write("\r\033[K")
        self.stream.write(text + "\n")
        self.stream.flush()

    def close(self) -> None:
        if self.enabled and self.tty:
            self.stream.write("\n")
            self.stream.flush()
