"""The simulator's per-step quantities besides the CW product, in one compiled pass.

After a step of `dt` s with forces F (E, 3) N on a deputy of `mass` kg:
- the Sun angle (E,) rad turns by `-n dt` and is wrapped to [0, 2 pi) (`sun.wrap_angle`);
- the Sun direction (E, 3) is (cos, sin, 0) of the new angle (`sun.sun_direction`);
- the step's delta-V (E,) m/s is `((|Fx| + |Fy|) + |Fz|) / mass * dt` (`simulator.delta_v_rows`);
- the clock (E,) s advances by dt.

The pass gives each statement's bits: the wrap and the sums are the same operations in the same
order, and its cosines and sines are taken only where the pass equals numpy's on the fixed
sample of `compiled_trig` (checked once per process, `compiled_clocks_match`); elsewhere, and for
anything but float64 rows, the simulator runs the statements themselves.
"""
from __future__ import annotations

import functools

import numpy as np
from numba import njit

from plugins.inspection.compiled_trig import same_bits, trig_sample
from plugins.inspection.sun import sun_direction_reference, wrap_angle_reference, wrapped


def advanced_clocks(sun_angle: np.ndarray, sun_step: float, force: np.ndarray, mass: float, step_size: float,
                    time: np.ndarray):
    """(sun_angle, sun_direction, delta_v, time) after the step, each a new array, or None where
    the compiled pass does not serve (not float64 rows of one size, or its trigonometry not
    numpy's on this machine): the caller then runs the statements."""
    e = sun_angle.shape[0]
    if not (type(force) is np.ndarray and force.dtype == np.float64 and force.shape == (e, 3)
            and compiled_clocks_match()):
        return None
    angle, direction, delta_v, clock = np.empty(e), np.empty((e, 3)), np.empty(e), np.empty(e)
    _advance(sun_angle, float(sun_step), force, float(mass), float(step_size), time, angle, direction, delta_v, clock)
    return angle, direction, delta_v, clock


@functools.cache
def compiled_clocks_match() -> bool:
    """Whether the pass's angles and directions equal `wrap_angle_reference` and
    `sun_direction_reference` of it on `compiled_trig.trig_sample` (a turn of 0 rad), bit for bit."""
    sample = trig_sample()
    e = sample.shape[0]
    angle, direction, delta_v, clock = np.empty(e), np.empty((e, 3)), np.empty(e), np.empty(e)
    _advance(sample, 0.0, np.zeros((e, 3)), 1.0, 1.0, np.zeros(e), angle, direction, delta_v, clock)
    expected = wrap_angle_reference(sample - 0.0)
    return same_bits(angle, expected) and same_bits(direction, sun_direction_reference(expected))


@njit(cache=True, nogil=True)
def _advance(sun_angle, sun_step, force, mass, step_size, time, angle, direction, delta_v, clock):  # pragma: no cover
    for i in range(sun_angle.shape[0]):
        a = wrapped(sun_angle[i] - sun_step)
        angle[i] = a
        direction[i, 0] = np.cos(a)
        direction[i, 1] = np.sin(a)
        direction[i, 2] = 0.0
        delta_v[i] = (abs(force[i, 0]) + abs(force[i, 1]) + abs(force[i, 2])) / mass * step_size
        clock[i] = time[i] + step_size
