"""Random initial conditions: directions uniform in azimuth and elevation, as the paper states."""
from __future__ import annotations

import numpy as np


def direction_from_angles(azimuth: np.ndarray, elevation: np.ndarray) -> np.ndarray:
    """Unit vectors (E, 3) from azimuth in [0, 2 pi) and elevation in [-pi/2, pi/2] (rad)."""
    ce = np.cos(elevation)
    return np.stack([ce * np.cos(azimuth), ce * np.sin(azimuth), np.sin(elevation)], axis=-1)


def sample_vectors(rng: np.random.Generator, count: int, low: float, high: float) -> np.ndarray:
    """(count, 3) vectors of magnitude ~ U[low, high], azimuth ~ U[0, 2 pi), elevation ~ U[-pi/2, pi/2]."""
    magnitude = rng.uniform(low, high, size=count)
    azimuth = rng.uniform(0.0, 2.0 * np.pi, size=count)
    elevation = rng.uniform(-np.pi / 2.0, np.pi / 2.0, size=count)
    return magnitude[:, None] * direction_from_angles(azimuth, elevation)
