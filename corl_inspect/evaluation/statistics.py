"""Interquartile mean with stratified-bootstrap 95 % confidence intervals (Agarwal et al. 2021),
through the `rliable` library.

Scores are a matrix (seeds, episodes): every seed is evaluated on the same initial conditions,
so each episode column is a stratum and the bootstrap resamples seeds within each column.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from rliable import library as rly
from rliable import metrics


@dataclass(frozen=True)
class Estimate:
    value: float
    low: float
    high: float

    def scaled(self, factor: float) -> "Estimate":
        lo, hi = sorted((self.low * factor, self.high * factor))
        return Estimate(self.value * factor, lo, hi)

    def text(self, digits: int = 4) -> str:
        return f"{self.value:.{digits}g} [{self.low:.{digits}g}, {self.high:.{digits}g}]"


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
    saved = np.random.get_state()
    np.random.seed(seed)
    try:
        point, interval = rly.get_interval_estimates(
            {"scores": matrix}, lambda x: np.array([metrics.aggregate_iqm(x)]), reps=reps,
            confidence_interval_size=confidence)
    finally:
        np.random.set_state(saved)
    return Estimate(float(point["scores"][0]), float(interval["scores"][0, 0]), float(interval["scores"][1, 0]))
