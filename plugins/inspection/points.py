"""Inspection points on a sphere: Deserno's equal-area construction."""
from __future__ import annotations

import numpy as np


def deserno_points(requested: int, radius: float) -> np.ndarray:
    """Points (K, 3) in m spread evenly over a sphere of `radius` m.

    The area per point `4 pi / requested` is taken on the unit sphere, so the layout does not
    depend on the radius; the count K is near, not equal to, `requested` (100 gives 99).
    """
    if requested < 1:
        raise ValueError(f"requested must be at least 1, got {requested}")
    area = 4.0 * np.pi / requested
    d = np.sqrt(area)
    m_theta = int(round(np.pi / d))
    d_theta = np.pi / m_theta
    d_phi = area / d_theta
    rings = []
    for m in range(m_theta):  # a loop over rings, at set-up only
        theta = np.pi * (m + 0.5) / m_theta
        m_phi = int(round(2.0 * np.pi * np.sin(theta) / d_phi))
        phi = 2.0 * np.pi * np.arange(m_phi) / max(m_phi, 1)
        ring = np.stack(
            [np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.full(m_phi, np.cos(theta))],
            axis=-1,
        )
        rings.append(ring)
    return radius * np.concatenate(rings, axis=0)
