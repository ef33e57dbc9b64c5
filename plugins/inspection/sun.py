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
    out = np.empty((*angle.shape, 3))
    out[..., 0] = np.cos(angle)  # contiguous results, copied: numpy's vector sin and cos serve
    out[..., 1] = np.sin(angle)  # contiguous arrays only, and strided output could round otherwise
    out[..., 2] = 0.0
    return out
