"""Batched view and ray geometry around a spherical chief.

Shapes: N points (N, 3) on the chief, E deputies or Sun directions (E, 3); results (E, N).
"""
from __future__ import annotations

import numpy as np
from numba import njit


def dot_pairs(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(E, N) dot products of the rows of a (E, 3) with those of b (N, 3), summed as
    `(a0 b0 + a1 b1) + a2 b2`: the rounding of the compiled camera pass (`camera_kernel`), which
    a matrix product (blocked, perhaps fused multiply-adds) would not match on a test's edge."""
    return a[:, 0:1] * b[:, 0] + a[:, 1:2] * b[:, 1] + a[:, 2:3] * b[:, 2]


def dot_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(E,) row-wise dot products of a and b (E, 3), summed in the order of `dot_pairs`."""
    return a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1] + a[:, 2] * b[:, 2]


def float64_array(a, shape: tuple) -> bool:
    """Whether `a` is a float64 array of `shape` (its first size None: any number of rows), what
    a compiled pass takes (other arguments go to its numpy statement)."""
    return (type(a) is np.ndarray and a.dtype == np.float64 and a.ndim == len(shape) and a.shape[1:] == shape[1:]
            and (shape[0] is None or a.shape[0] == shape[0]))


def float64_rows(a) -> bool:
    """`float64_array(a, (None, 3))`, what the compiled row passes take, spelt out: it runs a few
    times in every step, and the call and the general shape test would double its cost."""
    return type(a) is np.ndarray and a.dtype == np.float64 and a.ndim == 2 and a.shape[1] == 3


def norm_rows(a: np.ndarray) -> np.ndarray:
    """(E,) lengths of the rows of a (E, 3): `np.linalg.norm(a, axis=1)` to the bit (the same
    sum order), without its temporaries and checks; one compiled pass for float64 rows
    (`norm_rows_reference` otherwise, and in the tests)."""
    if not float64_rows(a):
        return norm_rows_reference(a)
    out = np.empty(a.shape[0])
    _norm_rows(a, out)
    return out


def norm_rows_below(a: np.ndarray, bound: float) -> np.ndarray:
    """(E,) bool: `norm_rows(a) < bound`, the lengths and the comparison in one compiled pass
    for float64 rows and a Python float bound (the two statements otherwise)."""
    return _norm_rows_compared(a, bound, below=True)


def norm_rows_above(a: np.ndarray, bound: float) -> np.ndarray:
    """(E,) bool: `norm_rows(a) > bound`, as `norm_rows_below`."""
    return _norm_rows_compared(a, bound, below=False)


def _norm_rows_compared(a: np.ndarray, bound: float, below: bool) -> np.ndarray:
    if not float64_rows(a) or type(bound) is not float:
        length = norm_rows(a)
        return length < bound if below else length > bound
    out = np.empty(a.shape[0], dtype=np.bool_)
    _norm_rows_compare(a, bound, below, out)
    return out


@njit(cache=True, nogil=True)
def _norm_rows_compare(a, bound, below, out):  # pragma: no cover - compiled
    for i in range(a.shape[0]):
        length = np.sqrt(a[i, 0] * a[i, 0] + a[i, 1] * a[i, 1] + a[i, 2] * a[i, 2])
        out[i] = length < bound if below else length > bound


def norm_rows_reference(a: np.ndarray) -> np.ndarray:
    """`norm_rows` in numpy: the square root of `dot_rows(a, a)`."""
    return np.sqrt(dot_rows(a, a))


@njit(cache=True, nogil=True)
def _norm_rows(a, out):  # pragma: no cover - compiled
    for i in range(a.shape[0]):
        out[i] = np.sqrt(a[i, 0] * a[i, 0] + a[i, 1] * a[i, 1] + a[i, 2] * a[i, 2])


def range_rate(positions: np.ndarray, velocities: np.ndarray) -> np.ndarray:
    """(E,) m/s: d|p|/dt = p.v / |p| for positions (E, 3) m and velocities (E, 3) m/s; negative
    while closing on the origin, 0 at the origin itself (where it is undefined)."""
    distance = norm_rows(positions)
    return np.divide(dot_rows(positions, velocities), distance, out=np.zeros_like(distance), where=distance > 0)


def closest_approach(positions: np.ndarray, velocities: np.ndarray, horizon: float) -> tuple[np.ndarray, np.ndarray]:
    """The least distance to the origin (E,) m on the straight path p + v t, 0 <= t <= horizon s,
    and the time (E,) s it is reached: t = -p.v / |v|^2 clipped to [0, horizon] (0 while moving
    away, and at rest)."""
    speed2 = dot_rows(velocities, velocities)
    time = np.clip(np.divide(-dot_rows(positions, velocities), speed2, out=np.zeros_like(speed2), where=speed2 > 0),
                   0.0, horizon)
    return norm_rows(positions + velocities * time[:, None]), time


def in_view(points: np.ndarray, positions: np.ndarray, chief_radius: float) -> np.ndarray:
    """Perception cone of a sensor pointed at the chief's centre, (E, N) bool.

    A point p is in view from p_a when `dot(p_a / |p_a|, p) >= r_c^2 / |p_a|`, the paper's
    inequality simplified; multiplied through by |p_a| it is `dot(p_a, p) >= r_c^2`.
    """
    return dot_pairs(positions, points) >= chief_radius * chief_radius  # r * r: the kernel's rounding


def ray_sphere_hits(
    origins: np.ndarray,
    directions: np.ndarray,
    length: float,
    center: np.ndarray,
    radius: float,
    tolerance: float = 1e-6,
) -> np.ndarray:
    """Does the segment `origin + d * direction`, 0 < d <= length, hit the sphere? (E, N) bool.

    origins (N, 3) m, directions (E, 3) unit vectors, length m. Solves
    `d^2 + 2 b d + c = 0` with `b = q.(o - c0)`, `c = |o - c0|^2 - r^2`. No real root or a
    tangent (double) root is no hit; a root within `tolerance * radius` of the origin (the
    origin itself lying on the sphere) is ignored.
    """
    offset = origins - center
    b = dot_pairs(directions, offset)
    c = dot_rows(offset, offset) - radius * radius
    disc = b * b - c
    root = np.sqrt(np.maximum(disc, 0.0))
    # the roots span [near, far] = [-b - root, -b + root]; it meets (eps, length] iff
    # far > eps and near <= length
    eps = tolerance * radius
    return (disc > 0.0) & (root - b > eps) & (-b - root <= length)
