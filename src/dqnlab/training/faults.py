"""A run's faults in words: an environment that raised, a loss that diverged, a write that failed. Each message
says what happened, at which env step, and where the last good checkpoint is."""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from pathlib import Path

from dqnlab.errors import RunStopped
from dqnlab.training import checkpoint as ckpt


def last_good(ckpt_dir: Path) -> str:
    latest = ckpt.latest_name(ckpt_dir)
    if latest is None:
        return "No checkpoint was written before it."
    return f"The last good checkpoint is {ckpt_dir / latest}."


def environment_fault(run_dir: Path, where: str, step: int, err: Exception, save: Callable[[], object]
                      ) -> RunStopped:
    """Checkpoint the last good state with ``save`` (nothing of the failed step was stored) and describe it."""
    ckpt_dir = run_dir / "checkpoints"
    try:
        save()
        saved = (f"A checkpoint of the last good state is in {ckpt_dir}; fix the environment and "
                 f"`dqnlab resume {run_dir}` continues from it.")
    except OSError as write_err:
        saved = f"Writing a checkpoint failed too ({write_err}). {last_good(ckpt_dir)}"
    return RunStopped(f"the environment raised in {where} at env step {step}: {type(err).__name__}: {err}. {saved}")


def diverged(run_dir: Path, loss: float, step: int, updates: int, advice: str) -> RunStopped:
    return RunStopped(f"the run diverged: the loss became {loss} at env step {step} (gradient step {updates}); "
                      f"nothing was saved after it. {last_good(run_dir / 'checkpoints')} To go on, {advice}.")


@contextlib.contextmanager
def write_guard(run_dir: Path, step: Callable[[], int]) -> Iterator[None]:
    """A failed write (full disk, read-only folder) stops the run in words; the previous checkpoint stays."""
    try:
        yield
    except OSError as err:
        what = err.filename or "a run file"
        raise RunStopped(f"could not write {what}: {err.strerror or err} (at env step {step()}). "
                         f"{last_good(run_dir / 'checkpoints')} It is intact; free space or fix permissions, then "
                         f"`dqnlab resume {run_dir}`.") from err
