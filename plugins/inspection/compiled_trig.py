"""The check that lets a compiled pass with cosines or sines stand in for its numpy statement.

The compiled passes that take a cosine or a sine (the Sun direction, the starts' directions, the
simulator's clocks pass)
call the C library's, as numba does (or a vector library's, where numba finds one); numpy uses
the C library's on most x86 machines, but its own vector forms where the CPU has them
(AVX-512), which round differently in the last place. So each such pass is run once per process
on a fixed sample of arguments (`trig_sample`: every kind the simulator gives, [0, 2 pi),
elevations, negative and far angles, the edges) against its numpy statement; where any value
differs in any bit, the numpy statement is used instead, so results are numpy's to the bit on
every machine.
"""
from __future__ import annotations

import numpy as np

SAMPLE_SIZE = 1 << 16


def trig_sample() -> np.ndarray:
    """The fixed angles (rad) of the comparison: uniform in [0, 2 pi), [-pi / 2, pi / 2] and
    [-1e4, 1e4], and the edges 0, -0, +-pi / 2, +-pi, 2 pi."""
    rng = np.random.default_rng(20261222)
    third = SAMPLE_SIZE // 3
    edges = np.array([0.0, -0.0, np.pi / 2, -np.pi / 2, np.pi, -np.pi, 2 * np.pi])
    return np.concatenate([rng.uniform(0.0, 2 * np.pi, third), rng.uniform(-np.pi / 2, np.pi / 2, third),
                           rng.uniform(-1e4, 1e4, third), edges])


def uniform_sample() -> np.ndarray:
    """Fixed uniforms in [0, 1), (SAMPLE_SIZE // 2, 2, 3), the first row 0: the draws the starts'
    vectors are made of (`initial_conditions`)."""
    u = np.random.default_rng(20261223).random((SAMPLE_SIZE // 2, 2, 3))
    u[0] = 0.0
    return u


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    """True where two float64 arrays have the same shape and every value the same bits."""
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.dtype == b.dtype == np.float64 and bool(
        np.array_equal(a.view(np.uint64), b.view(np.uint64)))
