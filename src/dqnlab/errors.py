"""The errors a user sees, in words (light to import: the CLI catches them without loading torch)."""

from __future__ import annotations

from dqnlab.config import ConfigError

__all__ = ["ConfigError", "RunFolderError", "RunStopped"]


class RunFolderError(RuntimeError):
    """The run folder cannot be used as asked (exists already, not a run...). Meant for the user."""


class RunStopped(RuntimeError):
    """A run stopped on a fault (divergence, an environment error, a failed write); the message says what, at
    which step, and which checkpoint is left to resume from. Meant for the user."""
