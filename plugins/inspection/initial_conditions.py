"""Random initial conditions: directions uniform in azimuth and elevation, as the paper states."""
from __future__ import annotations

import functools

import numpy as np
from numba import njit

from plugins.inspection.compiled_trig import same_bits, uniform_sample
from plugins.inspection.geometry import float64_array

DRAWS_PER_COPY = 7  # radius, azimuth, elevation, speed, azimuth, elevation, Sun angle


def direction_from_angles(azimuth: np.ndarray, elevation: np.ndarray) -> np.ndarray:
    """Unit vectors (E, 3) from azimuth in [0, 2 pi) and elevation in [-pi/2, pi/2] (rad)."""
    ce = np.cos(elevation)
    out = np.empty((*np.shape(azimuth), 3))
    out[..., 0] = ce * np.cos(azimuth)  # no strided output for sin and cos (see sun_direction)
    out[..., 1] = ce * np.sin(azimuth)
    out[..., 2] = np.sin(elevation)
    return out


def vectors_from_uniforms(u: np.ndarray, low, high) -> np.ndarray:
    """(..., 3) vectors from (..., 3) uniforms in [0, 1): magnitude ~ U[low, high] (low and high
    broadcast against u's leading axes), azimuth ~ U[0, 2 pi), elevation ~ U[-pi/2, pi/2].
    One compiled pass for the starts' (count, 2, 3) float64 draws with float64 (2,) ranges
    where that pass gives numpy's bits on this machine (`compiled_vectors_match`);
    `vectors_from_uniforms_reference` otherwise."""
    if (float64_array(u, (None, 2, 3)) and float64_array(low, (2,)) and float64_array(high, (2,))
            and compiled_vectors_match()):
        out = np.empty(u.shape)
        _vectors(u, low, high, out)
        return out
    return vectors_from_uniforms_reference(u, low, high)


@functools.cache
def compiled_vectors_match() -> bool:
    """Whether the compiled pass equals `vectors_from_uniforms_reference` on the fixed
    `compiled_trig.uniform_sample` with the experiments' kind of ranges, bit for bit (checked
    once per process)."""
    u, low, high = uniform_sample(), np.array([50.0, 0.0]), np.array([100.0, 0.3])
    out = np.empty(u.shape)
    _vectors(u, low, high, out)
    return same_bits(out, vectors_from_uniforms_reference(u, low, high))


def vectors_from_uniforms_reference(u: np.ndarray, low, high) -> np.ndarray:
    """`vectors_from_uniforms` in numpy."""
    magnitude = low + (high - low) * u[..., 0]
    return magnitude[..., None] * direction_from_angles(2.0 * np.pi * u[..., 1], np.pi * (u[..., 2] - 0.5))


@njit(cache=True, nogil=True)
def _vectors(u, low, high, out):  # pragma: no cover - compiled
    """The reference's arithmetic, element by element (the same operations in the same order)."""
    two_pi = 2.0 * np.pi
    for i in range(u.shape[0]):
        for j in range(2):
            magnitude = low[j] + (high[j] - low[j]) * u[i, j, 0]
            azimuth, elevation = two_pi * u[i, j, 1], np.pi * (u[i, j, 2] - 0.5)
            ce = np.cos(elevation)
            out[i, j, 0] = magnitude * (ce * np.cos(azimuth))
            out[i, j, 1] = magnitude * (ce * np.sin(azimuth))
            out[i, j, 2] = magnitude * np.sin(elevation)


def sample_initial_conditions(rng: np.random.Generator, count: int, radius, speed, sun_angle):
    """Positions (count, 3) m, velocities (count, 3) m/s and Sun angles (count,) rad.

    Each copy takes its own consecutive block of draws, so copy i starts the same whatever the
    number of copies: the first k starts of a seeded batch are the starts of a batch of k.
    Position and velocity are drawn in one (count, 2, 3) pass (the same arithmetic per element).
    """
    u = rng.random((count, DRAWS_PER_COPY))
    low, high = np.array([radius[0], speed[0]], dtype=float), np.array([radius[1], speed[1]], dtype=float)
    vectors = vectors_from_uniforms(u[:, 0:6].reshape(count, 2, 3), low, high)
    sun = sun_angle[0] + (sun_angle[1] - sun_angle[0]) * u[:, 6]
    return vectors[:, 0], vectors[:, 1], sun
