"""Robust aggregates of a few runs (Agarwal et al., "Deep RL at the Edge of the Statistical
Precipice", NeurIPS 2021): the interquartile mean and stratified bootstrap intervals.

``rliable`` implements the same estimators, but its release 1.2.0 needs ``arch < 8``, which
does not import with pandas 3, and ``arch >= 8`` breaks its bootstrap; the two estimators are
a few lines of numpy, tested against their definitions.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np


def iqm(scores: np.ndarray) -> float:
    """Interquartile mean of all finite entries: the mean after cutting the lowest and the
    highest quarter (``int(n / 4)`` values each), as rliable's ``aggregate_iqm`` does."""
    from scipy import stats

    x = np.asarray(scores, dtype=np.float64).ravel()
    x = x[np.isfinite(x)]
    if x.size == 0:
        return math.nan
    return float(stats.trim_mean(x, 0.25))


def stratified_bootstrap_ci(
    scores: np.ndarray,
    statistic: Callable[[np.ndarray], float],
    reps: int = 2000,
    level: float = 0.95,
    seed: int = 0,
) -> tuple[float, float, float]:
    """Point estimate and percentile bootstrap interval of ``statistic(scores)`` for a
    (runs, tasks) score matrix, resampling runs with replacement independently in each task
    (column), so every task keeps its weight.

    Returns ``(estimate, low, high)``; with one run there is no interval (NaN bounds).
    """
    x = np.asarray(scores, dtype=np.float64)
    if x.ndim == 1:
        x = x[:, None]
    est = float(statistic(x))
    n = x.shape[0]
    if n < 2:
        return est, math.nan, math.nan
    rng = np.random.default_rng(seed)
    cols = np.arange(x.shape[1])
    stats = np.empty(reps)
    for r in range(reps):
        idx = rng.integers(0, n, size=x.shape)  # a run index per (draw, task)
        stats[r] = statistic(x[idx, cols])
    alpha = (1.0 - level) / 2.0
    lo, hi = np.nanquantile(stats, [alpha, 1.0 - alpha])
    return est, float(lo), float(hi)


def mean_band(values: np.ndarray, axis: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Mean along ``axis`` and the half-width of its 95 % t interval (0 with one value)."""
    from scipy import stats

    x = np.asarray(values, dtype=np.float64)
    finite = np.isfinite(x)
    n = np.sum(finite, axis=axis)
    total = np.sum(np.where(finite, x, 0.0), axis=axis)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(n > 0, total / np.maximum(n, 1), np.nan)
        # the sample sd over the finite values (a slice with one value has none: band 0)
        dev = np.where(finite, x - np.expand_dims(mean, axis), 0.0)
        sd = np.sqrt(np.sum(dev**2, axis=axis) / np.maximum(n - 1, 1))
        t = np.where(n > 1, stats.t.ppf(0.975, np.maximum(n - 1, 1)), 0.0)
        half = np.where(n > 1, t * sd / np.sqrt(np.maximum(n, 1)), 0.0)
    return mean, half
