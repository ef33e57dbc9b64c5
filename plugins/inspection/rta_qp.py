"""The filter's QP, batched and exact: the nearest command to the desired one inside a polytope
(rows A u <= c) intersected with a ball (|u - centre| <= radius), in three dimensions.

    minimise |u - u_desired|^2  subject to  A u <= c,  |u - centre| <= radius

One row at a time in machine code (numba). A desired command that already meets every
constraint is returned unchanged. Exact up to the feasibility tolerance (1e-10 N): candidate faces
of nearly parallel planes are skipped, which can only give a slightly farther command, still
checked against every constraint, or none (status -1). Otherwise a working set grows from the constraints that the
desired command violates: the problem with only those constraints is solved exactly by listing
its candidate faces (the projection of u_desired onto the affine hull of every set of at most
three planes, onto the sphere, onto each circle where the sphere meets a plane and onto the two
points where it meets the line of two planes), the nearest candidate that meets the working set
being its optimum (the projection onto a convex set lies on one of its faces, and every other
feasible candidate is farther); if that optimum meets all constraints it is the answer, else the
constraints it violates join the working set. `tests/test_rta.py` holds it to an interior-point
solver (Clarabel).
"""
from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

FEASIBLE_TOL = 1e-10  # N: how far a candidate may sit outside a constraint (rows have unit normals)

# the work arrays of one row's solve, allocated once per call of `_solve_rows` (numba would
# otherwise allocate them per candidate face: most of the time of an infeasible row)
_Scratch = namedtuple("_Scratch", "rows everything active idx u q line best_d")


@njit(cache=True, nogil=True)
def _meets(u, a, c, centre, radius, rows, use_ball):  # pragma: no cover - compiled
    for i in range(a.shape[0]):  # written as "not <=" so that a NaN counts as a violation
        if rows[i] and not a[i, 0] * u[0] + a[i, 1] * u[1] + a[i, 2] * u[2] <= c[i] + FEASIBLE_TOL:
            return False
    if use_ball:
        d = np.sqrt((u[0] - centre[0]) ** 2 + (u[1] - centre[1]) ** 2 + (u[2] - centre[2]) ** 2)
        if not d <= radius + FEASIBLE_TOL:
            return False
    return True


@njit(cache=True, nogil=True)
def _offer(u, target, a, c, centre, radius, rows, use_ball, best, best_d):  # pragma: no cover - compiled
    """Keep `u` in `best` if it meets the working set and is nearer to `target` than `best_d[0]`."""
    d = (u[0] - target[0]) ** 2 + (u[1] - target[1]) ** 2 + (u[2] - target[2]) ** 2
    if d < best_d[0] and _meets(u, a, c, centre, radius, rows, use_ball):
        best[:] = u
        best_d[0] = d


@njit(cache=True, nogil=True)
def _dot(a, b):  # pragma: no cover - compiled
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True, nogil=True)
def _onto_planes(target, a, c, idx, k, out):  # pragma: no cover - compiled
    """Projection of `target` onto {u: a_i . u = c_i, i in idx[:k]} (unit normals a_i); False if
    the planes are parallel or dependent. Closed forms: u = target - sum_i lam_i a_i with
    (a_i . a_j) lam = a_i . target - c_i."""
    n0 = a[idx[0]]
    r0 = _dot(n0, target) - c[idx[0]]
    if k == 1:
        for d in range(3):
            out[d] = target[d] - r0 * n0[d]
        return True
    n1 = a[idx[1]]
    r1 = _dot(n1, target) - c[idx[1]]
    g01 = _dot(n0, n1)
    if k == 2:
        det = 1.0 - g01 * g01
        if det < 1e-12:
            return False
        l0, l1 = (r0 - g01 * r1) / det, (r1 - g01 * r0) / det
        for d in range(3):
            out[d] = target[d] - l0 * n0[d] - l1 * n1[d]
        return True
    n2 = a[idx[2]]  # three planes meet in one point: solve a u = c by Cramer's rule
    det = (n0[0] * (n1[1] * n2[2] - n1[2] * n2[1]) - n0[1] * (n1[0] * n2[2] - n1[2] * n2[0])
           + n0[2] * (n1[0] * n2[1] - n1[1] * n2[0]))
    if abs(det) < 1e-6:
        return False
    c0, c1, c2 = c[idx[0]], c[idx[1]], c[idx[2]]
    out[0] = (c0 * (n1[1] * n2[2] - n1[2] * n2[1]) - n0[1] * (c1 * n2[2] - n1[2] * c2)
              + n0[2] * (c1 * n2[1] - n1[1] * c2)) / det
    out[1] = (n0[0] * (c1 * n2[2] - n1[2] * c2) - c0 * (n1[0] * n2[2] - n1[2] * n2[0])
              + n0[2] * (n1[0] * c2 - c1 * n2[0])) / det
    out[2] = (n0[0] * (n1[1] * c2 - c1 * n2[1]) - n0[1] * (n1[0] * c2 - c1 * n2[0])
              + c0 * (n1[0] * n2[1] - n1[1] * n2[0])) / det
    return True


@njit(cache=True, nogil=True)
def _solve_working_set(target, a, c, centre, radius, rows, use_ball, best, scratch):  # pragma: no cover - compiled
    """The exact optimum over the constraints in the working set (`rows`, `use_ball`) into `best`;
    False if no candidate meets them. `scratch`: the row's work arrays (`_Scratch`), reused."""
    best_d, active, idx, u = scratch.best_d, scratch.active, scratch.idx, scratch.u
    best_d[0] = np.inf
    m = 0
    for i in range(rows.size):
        if rows[i]:
            active[m] = i
            m += 1
    _offer(target, target, a, c, centre, radius, rows, use_ball, best, best_d)
    for i in range(m):  # planes: one, two, three at a time
        idx[0] = active[i]
        if _onto_planes(target, a, c, idx, 1, u):
            _offer(u, target, a, c, centre, radius, rows, use_ball, best, best_d)
        for j in range(i + 1, m):
            idx[1] = active[j]
            if _onto_planes(target, a, c, idx, 2, u):
                _offer(u, target, a, c, centre, radius, rows, use_ball, best, best_d)
            for k in range(j + 1, m):
                idx[2] = active[k]
                if _onto_planes(target, a, c, idx, 3, u):
                    _offer(u, target, a, c, centre, radius, rows, use_ball, best, best_d)
    if use_ball:
        _ball_candidates(target, a, c, centre, radius, rows, active[:m], best, best_d, scratch)
    return best_d[0] < np.inf


@njit(cache=True, nogil=True)
def _ball_candidates(target, a, c, centre, radius, rows, active, best, best_d, scratch):  # pragma: no cover - compiled
    m = active.size
    u, q, idx, line = scratch.u, scratch.q, scratch.idx, scratch.line
    _to_sphere(target, centre, radius, u)  # the sphere alone
    _offer(u, target, a, c, centre, radius, rows, True, best, best_d)
    for i in range(m):  # the circle where the sphere meets one plane: nearest point to the projection
        idx[0] = active[i]
        if not _onto_planes(centre, a, c, idx, 1, q):  # the circle's centre
            continue
        r2 = radius * radius - ((q[0] - centre[0]) ** 2 + (q[1] - centre[1]) ** 2 + (q[2] - centre[2]) ** 2)
        if r2 < 0.0:
            continue
        _onto_planes(target, a, c, idx, 1, u)  # target in the plane
        _to_sphere(u, q, np.sqrt(r2), u)
        _offer(u, target, a, c, centre, radius, rows, True, best, best_d)
        for j in range(i + 1, m):  # the two points where the sphere meets the line of two planes
            idx[1] = active[j]
            if not _onto_planes(centre, a, c, idx, 2, q):  # the line's point nearest the centre
                continue
            r2 = radius * radius - ((q[0] - centre[0]) ** 2 + (q[1] - centre[1]) ** 2 + (q[2] - centre[2]) ** 2)
            if r2 < 0.0:
                continue
            n0, n1 = a[idx[0]], a[idx[1]]
            line[0] = n0[1] * n1[2] - n0[2] * n1[1]
            line[1] = n0[2] * n1[0] - n0[0] * n1[2]
            line[2] = n0[0] * n1[1] - n0[1] * n1[0]
            norm = np.sqrt(line[0] ** 2 + line[1] ** 2 + line[2] ** 2)
            for d in range(3):
                line[d] /= norm
            for sign in (-1.0, 1.0):
                for d in range(3):
                    u[d] = q[d] + sign * np.sqrt(r2) * line[d]
                _offer(u, target, a, c, centre, radius, rows, True, best, best_d)


@njit(cache=True, nogil=True)
def _to_sphere(point, centre, radius, out):  # pragma: no cover - compiled
    """The point of the sphere nearest to `point` (any point of it if `point` is its centre)."""
    d0, d1, d2 = point[0] - centre[0], point[1] - centre[1], point[2] - centre[2]
    norm = np.sqrt(d0 ** 2 + d1 ** 2 + d2 ** 2)
    if norm < 1e-300:
        out[0], out[1], out[2] = centre[0] + radius, centre[1], centre[2]
    else:
        f = radius / norm
        out[0], out[1], out[2] = centre[0] + d0 * f, centre[1] + d1 * f, centre[2] + d2 * f


@njit(cache=True, nogil=True)
def _solve_row(target, a, c, centre, radius, out, scratch):  # pragma: no cover - compiled
    m = a.shape[0]
    rows, everything = scratch.rows, scratch.everything
    if _meets(target, a, c, centre, radius, everything, True):
        out[:] = target
        return 1  # unchanged
    use_ball = False
    for i in range(m):
        rows[i] = a[i, 0] * target[0] + a[i, 1] * target[1] + a[i, 2] * target[2] > c[i] + FEASIBLE_TOL
    d = np.sqrt((target[0] - centre[0]) ** 2 + (target[1] - centre[1]) ** 2 + (target[2] - centre[2]) ** 2)
    use_ball = d > radius + FEASIBLE_TOL
    for _ in range(m + 2):
        if not _solve_working_set(target, a, c, centre, radius, rows, use_ball, out, scratch):
            return -1  # the constraints leave no command
        grew = False
        for i in range(m):
            if not rows[i] and a[i, 0] * out[0] + a[i, 1] * out[1] + a[i, 2] * out[2] > c[i] + FEASIBLE_TOL:
                rows[i] = True
                grew = True
        if not use_ball:
            d = np.sqrt((out[0] - centre[0]) ** 2 + (out[1] - centre[1]) ** 2 + (out[2] - centre[2]) ** 2)
            if d > radius + FEASIBLE_TOL:
                use_ball = True
                grew = True
        if not grew:
            return 0  # changed
    return -1


@njit(cache=True, nogil=True)
def _unit_rows(a, c, a_unit, c_unit):  # pragma: no cover - compiled
    """Rows of one copy to unit normals, in place in `a_unit`, `c_unit`; whether one cannot be met.

    The norm is numpy's (`sqrt` of the squares summed in order), so the rows are those of
    `np.linalg.norm(a, axis=-1)` and the divisions to the bit. A row with no normal (norm not
    above 1e-300, or NaN) becomes `x <= 1e300`, met by every command; the copy has no allowed
    command if such a row asks `0 <= c` with c < 0 or NaN."""
    void = False
    for j in range(a.shape[0]):
        norm = np.sqrt(a[j, 0] * a[j, 0] + a[j, 1] * a[j, 1] + a[j, 2] * a[j, 2])
        if norm > 1e-300:
            for i in range(3):
                a_unit[j, i] = a[j, i] / norm
            c_unit[j] = c[j] / norm
        else:
            void = void or not c[j] >= 0
            a_unit[j, 0], a_unit[j, 1], a_unit[j, 2] = 1.0, 0.0, 0.0
            c_unit[j] = 1e300
    return void


@njit(cache=True, nogil=True)
def _solve_rows(targets, a, c, centres, radii, out, status):  # pragma: no cover - compiled
    m = a.shape[1]
    scratch = _Scratch(np.zeros(m, dtype=np.bool_), np.ones(m, dtype=np.bool_), np.empty(m, dtype=np.int64),
                       np.empty(3, dtype=np.int64), np.empty(3), np.empty(3), np.empty(3), np.empty(1))
    a_unit, c_unit = np.empty((m, 3)), np.empty(m)
    for e in range(targets.shape[0]):
        void = _unit_rows(a[e], c[e], a_unit, c_unit)
        status[e] = _solve_row(targets[e], a_unit, c_unit, centres[e], radii[e], out[e], scratch)
        if void:
            status[e] = -1


def nearest_allowed(desired: np.ndarray, a: np.ndarray, c: np.ndarray, centre: np.ndarray, radius: np.ndarray):
    """(commands (E, 3), status (E,)): 1 unchanged, 0 changed, -1 no command meets the constraints
    (the command is then undefined). Rows of `a` are normalised to unit length (in the compiled
    pass, `_unit_rows`); a row with no normal (0 <= c) is met by every command if c >= 0 and by
    none if c < 0 (or c is NaN)."""
    out = np.empty_like(desired, dtype=np.float64)
    status = np.empty(len(desired), dtype=np.int64)
    f64 = np.float64
    _solve_rows(np.ascontiguousarray(desired, dtype=f64), np.ascontiguousarray(a, dtype=f64),
                np.ascontiguousarray(c, dtype=f64), np.ascontiguousarray(centre, dtype=f64),
                np.ascontiguousarray(radius, dtype=f64), out, status)
    return out, status
