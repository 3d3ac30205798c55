"""Checks of the constructor arguments and actions of dqnlab's own environments (CrowdNav, QWOP): each refuses a
bad value with a ValueError that names the argument, the value and what is allowed.

Integer arguments take Python or NumPy integers only: a bool, a string or any float is refused, an integral one
(``9.0``) included, as ``range`` and NumPy's shapes refuse it (write ``9``). Real arguments take Python or NumPy
integers and floats, never a bool or a string, and must be finite (NaN and infinities are refused). Flags take a
bool (Python's or NumPy's) only.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from gymnasium import spaces


def integer(name: str, value: Any, low: int | None = None, high: int | None = None) -> int:
    """``value`` as an int, if it is one in [low, high] (either end open when None)."""
    ok = isinstance(value, int | np.integer) and not isinstance(value, bool | np.bool_)
    if not ok or (low is not None and value < low) or (high is not None and value > high):
        raise ValueError(f"{name} = {value!r}: must be an integer {_range(low, high)}".rstrip()
                         + (f" ({value!r} is a {type(value).__name__})" if not ok else ""))
    return int(value)


def real(name: str, value: Any, low: float | None = None, high: float | None = None, *,
         low_open: bool = False) -> float:
    """``value`` as a finite float in [low, high] ((low, high] with ``low_open``; either end open when None)."""
    ok = isinstance(value, int | float | np.integer | np.floating) and not isinstance(value, bool | np.bool_)
    v = float(value) if ok else math.nan
    if (not ok or not math.isfinite(v) or (low is not None and (v <= low if low_open else v < low))
            or (high is not None and v > high)):
        raise ValueError(f"{name} = {value!r}: must be a finite number {_range(low, high, low_open)}".rstrip())
    return v


def flag(name: str, value: Any) -> bool:
    """``value`` as a bool, if it is one."""
    if not isinstance(value, bool | np.bool_):
        raise ValueError(f"{name} = {value!r}: must be True or False")
    return bool(value)


def _range(low: float | None, high: float | None, low_open: bool = False) -> str:
    if low is None and high is None:
        return ""
    if high is None:
        return f"above {low}" if low_open else f"at least {low}"
    if low is None:
        return f"at most {high}"
    return f"in ({low}, {high}]" if low_open else f"from {low} to {high}"


def discrete_action(space: spaces.Discrete, action: Any) -> int:
    """``action`` as an int if ``space.contains`` it (an int or a NumPy integer in range; not a float, a string,
    NaN), else a ValueError naming it and the range."""
    if not space.contains(action):
        raise ValueError(f"action = {action!r}: not in the action space {space}, which holds the integers "
                         f"{space.start} to {space.start + space.n - 1}")
    return int(action)


def vector_actions(space: spaces.MultiDiscrete, actions: Any, num_envs: int) -> np.ndarray:
    """``actions`` as an int64 array of shape ``(num_envs,)`` if ``space`` (a batch of Discrete spaces) contains
    them, else a ValueError naming them, the shape and the range."""
    arr = np.asarray(actions) if not isinstance(actions, np.ndarray) else actions
    if arr.dtype == object or not space.contains(arr):
        n = int(space.nvec.flat[0]) if space.nvec.size else 0
        start = int(space.start.flat[0]) if space.start.size else 0
        raise ValueError(f"actions = {actions!r}: must be {num_envs} integers (shape ({num_envs},)), each from "
                         f"{start} to {start + n - 1}")
    return arr.astype(np.int64, copy=False)


def size(name: str, value: Any, least: int) -> tuple[int, int]:
    """An image size: an int (a square) or (height, width), each an integer of at least ``least``."""
    pair = (value, value) if isinstance(value, int | np.integer) and not isinstance(value, bool | np.bool_) else value
    ok = isinstance(pair, tuple | list) and len(pair) == 2 and all(
        isinstance(v, int | np.integer) and not isinstance(v, bool | np.bool_) and v >= least for v in pair)
    if not ok:
        raise ValueError(f"{name} = {value!r}: must be an int or (height, width), each an integer of at least "
                         f"{least}")
    return int(pair[0]), int(pair[1])
