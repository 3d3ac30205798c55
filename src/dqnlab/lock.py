"""One writer per run folder (and per grid folder): an exclusive advisory lock on ``FOLDER/.lock``.

A training, a resume or a grid takes the lock for as long as it writes; a second writer gets a ``RunFolderError``
naming the process that holds it. The lock is ``fcntl.flock`` on an open file, so the kernel releases it when its
process dies however it dies: a lock file left by a killed process is simply locked again by the next writer. The
file holds JSON (pid, host, command, started) so that the refusal can say who writes. Readers (``eval``,
``report``, ``record``) never take it; ``holder`` tells them whether a writer is still at work.

flock locks are not reliable on every network file system (NFS before Linux 2.6.12 emulates them with byte-range
locks); on a local disk they are exact.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import shutil
import socket
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from dqnlab.errors import RunFolderError

LOCK_NAME = ".lock"


def _describe(info: dict[str, Any] | None) -> str:
    if not info:
        return "another process (it has not written its name yet)"
    return (f"process {info.get('pid', '?')} on {info.get('host', '?')} "
            f"(`{info.get('command', '?')}`, since {info.get('started', '?')})")


def _read(fd: int) -> dict[str, Any] | None:
    try:
        os.lseek(fd, 0, os.SEEK_SET)
        info = json.loads(os.read(fd, 65536).decode() or "null")
    except (OSError, ValueError, UnicodeDecodeError):
        return None
    return info if isinstance(info, dict) else None


def holder(folder: str | Path) -> dict[str, Any] | None:
    """The writer that holds ``folder``'s lock now ({pid, host, command, started}; {} if it has not said), or
    None if no process writes there. Takes nothing and creates nothing."""
    path = Path(folder) / LOCK_NAME
    try:
        fd = os.open(path, os.O_RDONLY | os.O_CLOEXEC)
    except OSError:
        return None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            return _read(fd) or {}
        fcntl.flock(fd, fcntl.LOCK_UN)
        return None
    finally:
        os.close(fd)


def still_training_note(folder: str | Path) -> str | None:
    """A line for readers of a folder a writer still holds ("still training..."), or None."""
    info = holder(folder)
    if info is None:
        return None
    return f"note: {folder} is still being written by {_describe(info)}; what is read now is a snapshot"


def holds_files(folder: Path) -> bool:
    """Whether ``folder`` exists and holds anything besides its lock file."""
    return folder.exists() and any(p.name != LOCK_NAME for p in folder.iterdir())


def empty_but_lock(folder: Path) -> None:
    """Delete everything in ``folder`` except the lock file, which the writer calling this holds."""
    for p in folder.iterdir():
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p)
        elif p.name != LOCK_NAME:
            p.unlink()


@contextlib.contextmanager
def locked(folder: str | Path, what: str = "run folder") -> Iterator[Path]:
    """Hold ``folder``'s lock (creating the folder) for the ``with`` block; RunFolderError if another process
    holds it. The lock file is removed on the way out."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / LOCK_NAME
    tries = 0
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            info = _read(fd)
            os.close(fd)
            tries += 1
            if tries < 5:  # a reader's ``holder`` check holds it for a moment
                time.sleep(0.05)
                continue
            raise RunFolderError(
                f"{folder}: this {what} is being written by {_describe(info)}; wait for it to end or stop it "
                f"(kill {info.get('pid') if info else 'PID'}) first. A lock left by a process that died is "
                "taken over by itself.") from None
        except BaseException:
            os.close(fd)
            raise
        try:  # the file we locked may have been removed by the writer before us, as it left: lock the new one
            same = os.fstat(fd).st_ino == os.stat(path).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    try:
        info = {"pid": os.getpid(), "host": socket.gethostname(), "command": " ".join(sys.argv) or "python",
                "started": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
        os.ftruncate(fd, 0)
        os.pwrite(fd, json.dumps(info).encode(), 0)
        yield path
    finally:
        with contextlib.suppress(OSError):
            path.unlink()
        os.close(fd)


__all__ = ["LOCK_NAME", "empty_but_lock", "holder", "holds_files", "locked", "still_training_note"]
