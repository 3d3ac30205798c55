"""Summary statistics for a handful of runs (seeds): interquartile mean, percentile bootstrap intervals.

NumPy only. ``iqm`` follows rliable (Agarwal et al. 2021): the mean of the middle 50% of the values, as
``scipy.stats.trim_mean(x, 0.25)`` computes it: sort, cut ``int(0.25 * n)`` values off each end, average the rest.
So 1 to 3 values keep them all (the plain mean), 4 values average the middle 2, 5 the middle 3.

Few seeds say little: with 3 values the IQM is their mean and its 95% bootstrap interval is [min, max] (each
value resampled three times has probability 1/27 > 2.5%), so ``summarize`` flags (``few``) every summary of fewer
than ``MIN_VALUES_FOR_CI`` values, for tables to mark. The std is the sample std (ddof=1): the seeds are a sample
of what the config does, not all of it.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

import numpy as np

Statistic = Callable[[np.ndarray], float]

MIN_VALUES_FOR_CI = 5  # fewer values than this: the interval is marked as a range of a few seeds, not a CI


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


def sample_std(values: Iterable[float] | np.ndarray) -> float | None:
    """The sample standard deviation (ddof=1, the square root of the unbiased variance); None for one value,
    whose spread is unknown (not 0)."""
    x = _values(values)
    return float(x.std(ddof=1)) if x.size > 1 else None


def summarize(values: Iterable[float] | np.ndarray, n_boot: int = 2000, confidence: float = 0.95,
              seed: int = 0) -> dict[str, Any]:
    """mean, std (sample, ddof=1; None for one value), iqm, ci_low / ci_high (the bootstrap interval of the IQM),
    n, and few (n < ``MIN_VALUES_FOR_CI``: the interval is little more than the range of the values)."""
    x = _values(values)
    low, high = bootstrap_ci(x, iqm, n_boot=n_boot, confidence=confidence, seed=seed)
    return {"mean": float(x.mean()), "std": sample_std(x), "iqm": iqm(x), "ci_low": low, "ci_high": high,
            "n": int(x.size), "few": bool(x.size < MIN_VALUES_FOR_CI)}


__all__ = ["MIN_VALUES_FOR_CI", "iqm", "bootstrap_ci", "sample_std", "summarize"]
