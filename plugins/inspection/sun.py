"""The Sun in Hill's frame: it stays in the x-y plane and turns at `-n` rad/s."""
from __future__ import annotations

import functools

import numpy as np
from numba import njit

from plugins.inspection.compiled_trig import same_bits, trig_sample
from plugins.inspection.geometry import float64_array

TWO_PI = 2.0 * np.pi


def wrap_angle(angle: np.ndarray) -> np.ndarray:
    """Angles (E,) rad wrapped to [0, 2 pi): `np.mod(angle, 2 pi)`, where that rounds up to 2 pi
    0 (`wrap_angle_reference`), to the bit; one compiled pass for a float64 row (the simulator's
    Sun angles), the reference itself for anything else."""
    if type(angle) is not np.ndarray or angle.dtype != np.float64 or angle.ndim != 1:
        return wrap_angle_reference(angle)
    out = np.empty_like(angle)
    _wrap(angle, out)
    return out


def wrap_angle_reference(angle: np.ndarray) -> np.ndarray:
    """`wrap_angle` in numpy, the statement the compiled pass is tested against."""
    wrapped = np.mod(angle, TWO_PI)
    return np.where(wrapped >= TWO_PI, 0.0, wrapped)


@njit(cache=True, nogil=True)
def _wrap(angle, out):  # pragma: no cover - compiled
    """numpy's float remainder (npy_divmod: C's fmod, moved into the divisor's sign, a zero made
    +0), then 2 pi itself to 0. Inside (-2 pi, 2 pi) fmod is the angle itself, so the first,
    branch-free pass (which the compiler vectorises) adds 2 pi to a negative angle and 0 to the
    others (-0 becomes +0); a second pass redoes any angle outside with fmod (NaN stays NaN)."""
    outside = False
    for i in range(angle.shape[0]):
        a = angle[i]
        m = a + TWO_PI if a < 0.0 else a + 0.0
        out[i] = 0.0 if m >= TWO_PI else m
        outside |= not (-TWO_PI < a < TWO_PI)
    if outside:
        for i in range(angle.shape[0]):
            if not (-TWO_PI < angle[i] < TWO_PI):
                out[i] = wrapped(angle[i])


@njit(cache=True, nogil=True)
def wrapped(a):  # pragma: no cover - compiled
    """`wrap_angle_reference` of one angle, compiled: numpy's float remainder (C's fmod moved
    into the divisor's sign, a zero made +0), then 2 pi itself to 0."""
    if -TWO_PI < a < TWO_PI:
        m = a + TWO_PI if a < 0.0 else a + 0.0
    else:
        m = np.fmod(a, TWO_PI)
        if m != 0.0:
            if m < 0.0:
                m += TWO_PI
        else:
            m = 0.0
    return 0.0 if m >= TWO_PI else m


def sun_direction(angle: np.ndarray) -> np.ndarray:
    """Unit vectors from the chief's centre to the Sun, (E,) rad -> (E, 3): (cos, sin, 0) of
    each angle; one compiled pass for a float64 row where that pass gives numpy's bits on this
    machine (`compiled_sun_direction_matches`), `sun_direction_reference` otherwise."""
    if not float64_array(angle, (None,)) or not compiled_sun_direction_matches():
        return sun_direction_reference(angle)
    out = np.empty((angle.shape[0], 3))
    _sun_direction(angle, out)
    return out


@functools.cache
def compiled_sun_direction_matches() -> bool:
    """Whether the compiled pass equals `sun_direction_reference` on `compiled_trig.trig_sample`,
    bit for bit (checked once per process)."""
    angle = trig_sample()
    out = np.empty((angle.shape[0], 3))
    _sun_direction(angle, out)
    return same_bits(out, sun_direction_reference(angle))


def sun_direction_reference(angle: np.ndarray) -> np.ndarray:
    """`sun_direction` in numpy."""
    angle = np.asarray(angle, dtype=float)
    out = np.empty((*angle.shape, 3))
    out[..., 0] = np.cos(angle)  # contiguous results, copied: numpy's vector sin and cos serve
    out[..., 1] = np.sin(angle)  # contiguous arrays only, and strided output could round otherwise
    out[..., 2] = 0.0
    return out


@njit(cache=True, nogil=True)
def _sun_direction(angle, out):  # pragma: no cover - compiled
    for i in range(angle.shape[0]):
        out[i, 0] = np.cos(angle[i])
        out[i, 1] = np.sin(angle[i])
        out[i, 2] = 0.0
