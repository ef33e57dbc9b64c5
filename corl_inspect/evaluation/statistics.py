"""Interquartile mean with stratified-bootstrap 95 % confidence intervals (Agarwal et al. 2021),
through the `rliable` library.

Scores are a matrix (seeds, episodes): every seed is evaluated on the same initial conditions,
so each episode column is a stratum and the bootstrap resamples seeds within each column.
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


def iqm_interval(scores: np.ndarray, reps: int = 10_000, seed: int = 0, confidence: float = 0.95) -> Estimate:
    """IQM of a (seeds, episodes) matrix with its stratified-bootstrap percentile interval;
    the same `seed` gives the same interval.

    rliable 1.2 draws its resampling indices from numpy's global legacy generator (its
    `random_state` argument does not reach them), so that generator is seeded here and put
    back as it was afterwards.
    """
    matrix = np.asarray(scores, dtype=float)
    if matrix.ndim != 2 or matrix.size == 0:
        raise ValueError(f"scores must be a non-empty (seeds, episodes) matrix, got shape {matrix.shape}")
    point, interval = _seeded(lambda: rly.get_interval_estimates(
        {"scores": matrix}, lambda x: np.array([metrics.aggregate_iqm(x)]), reps=reps,
        confidence_interval_size=confidence), seed)
    return Estimate(float(point["scores"][0]), float(interval["scores"][0, 0]), float(interval["scores"][1, 0]))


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
