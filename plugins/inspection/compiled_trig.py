"""Whether compiled cos and sin give numpy's float64 values on this machine.

The compiled passes that take a cosine or a sine (the Sun direction, the starts' directions)
call the C library's, as numba does; numpy uses the same functions on most x86 machines, but
may use its own vector forms where the CPU has them (AVX-512), which round differently in the
last place. `compiled_trig_matches_numpy()` compares the two once per process on a fixed sample
of angles (every kind of argument the simulator gives: [0, 2 pi), elevations, negative and
far angles, the edges); a pass that needs the trig uses its numpy statement where they differ,
so results are numpy's to the bit on every machine.
"""
from __future__ import annotations

import functools

import numpy as np
from numba import njit

SAMPLE_SIZE = 1 << 16


@njit(cache=True, nogil=True)
def _cos_sin(angle, cos_out, sin_out):  # pragma: no cover - compiled
    for i in range(angle.shape[0]):
        cos_out[i] = np.cos(angle[i])
        sin_out[i] = np.sin(angle[i])


def trig_sample() -> np.ndarray:
    """The fixed angles (rad) of the comparison: uniform in [0, 2 pi), [-pi / 2, pi / 2] and
    [-1e4, 1e4], and the edges 0, -0, +-pi / 2, +-pi, 2 pi."""
    rng = np.random.default_rng(20261222)
    third = SAMPLE_SIZE // 3
    edges = np.array([0.0, -0.0, np.pi / 2, -np.pi / 2, np.pi, -np.pi, 2 * np.pi])
    return np.concatenate([rng.uniform(0.0, 2 * np.pi, third), rng.uniform(-np.pi / 2, np.pi / 2, third),
                           rng.uniform(-1e4, 1e4, third), edges])


@functools.cache
def compiled_trig_matches_numpy() -> bool:
    """True where numba's cos and sin equal numpy's, bit for bit, on every angle of `trig_sample`."""
    angle = trig_sample()
    cos, sin = np.empty_like(angle), np.empty_like(angle)
    _cos_sin(angle, cos, sin)
    return bool(np.array_equal(cos.view(np.uint64), np.cos(angle).view(np.uint64))
                and np.array_equal(sin.view(np.uint64), np.sin(angle).view(np.uint64)))
