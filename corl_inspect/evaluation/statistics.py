"""Interquartile mean with stratified-bootstrap 95 % confidence intervals (Agarwal et al. 2021),
the numbers of the `rliable` library.

Scores are a matrix (seeds, episodes): every seed is evaluated on the same initial conditions,
so each episode column is a stratum and the bootstrap resamples seeds within each column.
`iqm_interval` computes rliable's `get_interval_estimates` (percentile method) with all
resamples at once instead of one Python call each: the same random draws in the same order and
the same arithmetic, so the same numbers to the last bit (tests/test_statistics.py holds it to
rliable), about 8x faster for 10 seeds x 100 episodes.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from rliable import library as rly
from scipy import stats
from rliable import metrics


@dataclass(frozen=True)
class Estimate:
    value: float
    low: float
    high: float

    def scaled(self, factor: float) -> "Estimate":
        lo, hi = sorted((self.low * factor, self.high * factor))
        return Estimate(self.value * factor, lo, hi)


def iqm(scores: np.ndarray) -> float:
    """Mean of the middle 50 % of all scores (rliable's definition)."""
    return float(metrics.aggregate_iqm(np.asarray(scores, dtype=float)))


def iqm_interval(scores: np.ndarray, reps: int = 10_000, seed: int = 0, confidence: float = 0.95,
                 chunk: int = 1000) -> Estimate:
    """IQM of a (seeds, episodes) matrix with its stratified-bootstrap percentile interval;
    the same `seed` gives the same interval.

    As rliable 1.2 does it: each resample draws, for every cell, a seed from numpy's global
    legacy generator (`np.random.choice`, seeded here and put back afterwards; rliable's
    `random_state` argument does not reach its draws), takes that seed's score in the cell's
    episode column, and computes the 25 % trimmed mean of the whole resample; the interval is
    numpy's percentiles of those means, as arch computes them. The draws for `chunk` resamples
    come from one call (the legacy generator's stream does not depend on how it is split).
    """
    matrix = np.asarray(scores, dtype=float)
    if matrix.ndim != 2 or matrix.size == 0:
        raise ValueError(f"scores must be a non-empty (seeds, episodes) matrix, got shape {matrix.shape}")
    seeds, columns = matrix.shape
    n = matrix.size
    low_cut = int(0.25 * n)  # scipy.stats.trim_mean's cut
    high_cut = n - low_cut
    means = np.empty(reps)

    def resample_means():
        for start in range(0, reps, chunk):
            count = min(chunk, reps - start)
            rows = np.random.choice(seeds, (count, seeds, columns), replace=True)
            resamples = matrix[rows, np.arange(columns)].reshape(count, n)
            means[start:start + count] = np.partition(resamples, (low_cut, high_cut - 1), axis=1)[
                :, low_cut:high_cut].mean(axis=1)

    _seeded(resample_means, seed)
    alpha = (1.0 - confidence) / 2
    low, high = np.percentile(means, [100 * alpha, 100 * (1.0 - alpha)])
    return Estimate(iqm(matrix), float(low), float(high))


def curve_intervals(values: np.ndarray, reps: int = 1000, seed: int = 0, confidence: float = 0.95):
    """IQM over seeds at each point of a (seeds, points) matrix of curves, with 95 % bootstrap
    intervals from one bootstrap over seeds for all points (rliable's recipe for curves).
    Returns (iqm, low, high), each (points,)."""
    scores = np.asarray(values, dtype=float)[:, None, :]  # (seeds, one task, points)
    # rliable's IQM is the 25 % trimmed mean of the scores; over the seed axis it is computed for
    # every point in one call (the same numbers as aggregate_iqm point by point, much faster)
    func = lambda x: stats.trim_mean(x[:, 0, :], 0.25, axis=0)  # noqa: E731
    point, interval = _seeded(lambda: rly.get_interval_estimates(
        {"c": scores}, func, reps=reps, confidence_interval_size=confidence), seed)
    return point["c"], interval["c"][0], interval["c"][1]


def _seeded(compute, seed: int):
    saved = np.random.get_state()
    np.random.seed(seed)
    try:
        return compute()
    finally:
        np.random.set_state(saved)
