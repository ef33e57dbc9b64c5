"""What the inspection plugins read from the simulator they run on, declared once.

Assembly checks a simulator against these before building a camera, a cluster sensor, a crash
check or the RTA filter (`Plugin.simulator_interface`), so a simulator without a chief (or
without an exact linear step) is one clear error naming the plugin, not an AttributeError at
the first step.
"""
from __future__ import annotations

from typing import Protocol

import numpy as np


class SphericalChief(Protocol):
    """A spherical chief at the origin with inspection points on its surface, lit by a distant Sun."""

    points: np.ndarray  # (N, 3) inspection points on the chief's surface, m
    chief_radius: float  # m
    sun_distance: float  # m, the length of the shadow rays cast toward the Sun


class GuardedPlant(SphericalChief, Protocol):
    """A chief, and the simulator's own exact one-step prediction `x' = state_matrix x + input_matrix u`
    of the deputy state [p, v] (m, m/s) under a force u (N) held over the step."""

    state_matrix: np.ndarray  # (6, 6)
    input_matrix: np.ndarray  # (6, 3)
    mean_motion: float  # n of the chief's orbit, rad/s (the reference's speed limit grows by 2n per m)
