"""Summary statistics for a handful of runs (seeds): interquartile mean, percentile bootstrap intervals.

NumPy only. ``iqm`` follows rliable (Agarwal et al. 2021): the mean of the middle 50% of the values, as
``scipy.stats.trim_mean(x, 0.25)`` computes it: sort, cut ``int(0.25 * n)`` values off each end, average the rest.
So 1 to 3 values keep them all (the plain mean), 4 values average the middle 2, 5 the middle 3.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

import numpy as np

Statistic = Callable[[np.ndarray], float]


def _values(values: Iterable[float] | np.ndarray) -> np.ndarray:
    """A 1-D float array of finite values; ValueError for none or for NaN / inf (say which)."""
    x = np.asarray(list(values) if not isinstance(values, np.ndarray) else values, dtype=np.float64).ravel()
    if x.size == 0:
        raise ValueError("no values to summarize")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"values must be finite, got {x[~np.isfinite(x)][:3].tolist()}")
    return x


def iqm(values: Iterable[float] | np.ndarray) -> float:
    """Interquartile mean: the mean after cutting ``int(n / 4)`` values off each end of the sorted values."""
    x = np.sort(_values(values))
    cut = int(0.25 * x.size)
    return float(x[cut:x.size - cut].mean())


def bootstrap_ci(values: Iterable[float] | np.ndarray, statistic: Statistic = iqm, n_boot: int = 2000,
                 confidence: float = 0.95, seed: int = 0) -> tuple[float, float]:
    """Percentile bootstrap interval of ``statistic``: resample the values with replacement ``n_boot`` times,
    take the ``(1 - confidence) / 2`` and ``(1 + confidence) / 2`` quantiles of the resampled statistics.
    Deterministic for a given ``seed``; one value gives (value, value)."""
    x = _values(values)
    if n_boot < 1:
        raise ValueError(f"n_boot must be >= 1, got {n_boot}")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence}")
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, x.size, size=(n_boot, x.size))
    stats = np.array([statistic(x[row]) for row in idx], dtype=np.float64)
    alpha = (1.0 - confidence) / 2.0
    low, high = np.quantile(stats, [alpha, 1.0 - alpha])
    return float(low), float(high)


def summarize(values: Iterable[float] | np.ndarray, n_boot: int = 2000, confidence: float = 0.95,
              seed: int = 0) -> dict[str, Any]:
    """mean, std (population, ddof=0), iqm, ci_low / ci_high (the bootstrap interval of the IQM) and n."""
    x = _values(values)
    low, high = bootstrap_ci(x, iqm, n_boot=n_boot, confidence=confidence, seed=seed)
    return {"mean": float(x.mean()), "std": float(x.std(ddof=0)), "iqm": iqm(x), "ci_low": low, "ci_high": high,
            "n": int(x.size)}


__all__ = ["iqm", "bootstrap_ci", "summarize"]
