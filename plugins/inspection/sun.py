"""The Sun in Hill's frame: it stays in the x-y plane and turns at `-n` rad/s."""
from __future__ import annotations

import numpy as np

TWO_PI = 2.0 * np.pi


def wrap_angle(angle: np.ndarray) -> np.ndarray:
    """Angle (rad) wrapped to [0, 2 pi)."""
    wrapped = np.mod(angle, TWO_PI)
    return np.where(wrapped >= TWO_PI, 0.0, wrapped)


def sun_direction(angle: np.ndarray) -> np.ndarray:
    """Unit vectors from the chief's centre to the Sun, (E,) rad -> (E, 3)."""
    angle = np.asarray(angle, dtype=float)
    return np.stack([np.cos(angle), np.sin(angle), np.zeros_like(angle)], axis=-1)
