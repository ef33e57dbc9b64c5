"""Compiled (numba) twin of `RtaModel.constraint_rows`: the same rows, one state at a time.

For a handful of copies numpy's fixed cost per call (about 0.3 ms for the rows of one state)
outweighs the arithmetic; this kernel does the same sums in machine code, with no temporary
arrays. `RtaModel` stays the readable definition; `tests/test_rta.py` holds this one to it.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from plugins.inspection.rta_model import MARGIN_M, MARGIN_N, ROWS, RtaModel


@njit(cache=True, nogil=True)
def _apply(m, v, out):  # pragma: no cover - compiled
    """out = m @ v, for small matrices, without allocating."""
    for i in range(m.shape[0]):
        total = 0.0
        for j in range(m.shape[1]):
            total += m[i, j] * v[j]
        out[i] = total


@njit(cache=True, nogil=True)
def _apply_t(v, m, out):  # pragma: no cover - compiled
    """out = v @ m."""
    for j in range(m.shape[1]):
        total = 0.0
        for i in range(m.shape[0]):
            total += v[i] * m[i, j]
        out[j] = total


@njit(cache=True, nogil=True)
def _norm3(v):  # pragma: no cover - compiled
    return np.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])


@njit(cache=True, nogil=True)
def _rows(x, phi, gamma, n, p, g, k, n_gamma, h_inv, limits, a, c, centre, radius):  # pragma: no cover
    u_max, eps, r_c, r_m, delta, v0, v1, sigma_g, sigma_h, sigma_k, mid, margin_m, margin_n = limits
    rest0, u_b, nxt, offset, g1, brake_n, brake_g, rest_b, k2, n1 = (
        np.empty(3), np.empty(3), np.empty(6), np.empty(3), np.empty(3), np.empty(3), np.empty(3), np.empty(3),
        np.empty(3), np.empty(3))
    for e in range(x.shape[0]):
        xe = x[e]
        _apply(p, xe, rest0)
        rest = max(_norm3(rest0), 1e-300)
        push = eps * (1.0 if rest < mid else -1.0) / rest
        _apply(n, xe, u_b)
        for i in range(3):
            u_b[i] += push * rest0[i]
        _apply(phi, xe, nxt)
        for i in range(6):
            for j in range(3):
                nxt[i] += gamma[i, j] * u_b[j]
        dist = max(_norm3(nxt[:3]), 1e-300)
        for i in range(3):
            n1[i] = nxt[i] / dist
        reach_box = np.sqrt((u_max + abs(u_b[0])) ** 2 + (u_max + abs(u_b[1])) ** 2 + (u_max + abs(u_b[2])) ** 2)
        _apply(h_inv, nxt[3:], offset)
        ball = (v0 + v1 * max(r_c, dist - sigma_g * reach_box)) / sigma_h
        reach = min(reach_box, ball + _norm3(offset))
        _apply_t(n1, g, g1)
        base = g1[0] * u_b[0] + g1[1] * u_b[1] + g1[2] * u_b[2]
        _apply(n, nxt, brake_n)
        _apply(n_gamma, u_b, brake_g)
        _apply(p, nxt, rest_b)
        rest2 = max(_norm3(rest_b), 1e-300)
        for i in range(3):
            rest_b[i] /= rest2
        _apply_t(rest_b, k, k2)
        base2 = k2[0] * u_b[0] + k2[1] * u_b[1] + k2[2] * u_b[2]
        for i in range(3):
            a[e, 0, i], a[e, 1, i], a[e, 8, i], a[e, 9, i] = -g1[i], g1[i], -k2[i], k2[i]
            for j in range(3):
                a[e, 2 + i, j], a[e, 5 + i, j] = n_gamma[i, j], -n_gamma[i, j]
                a[e, 10 + i, j] = 1.0 if i == j else 0.0
                a[e, 13 + i, j] = -1.0 if i == j else 0.0
            brake_b = brake_n[i] - brake_g[i]
            c[e, 2 + i] = u_max - eps - margin_n - brake_b
            c[e, 5 + i] = u_max - eps - margin_n + brake_b
            c[e, 10 + i] = u_max
            c[e, 13 + i] = u_max
            centre[e, i] = u_b[i] - offset[i]
        c[e, 0] = dist - base - r_c - margin_m
        c[e, 1] = r_m - margin_m - dist + base - (sigma_g * reach) ** 2 / (2 * dist)
        c[e, 8] = rest2 - base2 - r_c - delta - margin_m
        c[e, 9] = r_m - delta - margin_m - rest2 + base2 - (sigma_k * reach) ** 2 / (2 * rest2)
        radius[e] = ball - margin_n


def constraint_rows_compiled(model: RtaModel, x: np.ndarray):
    """The same (A, c, centre, radius) as `model.constraint_rows(x)`."""
    e = len(x)
    a, c = np.empty((e, len(ROWS), 3)), np.empty((e, len(ROWS)))
    centre, radius = np.empty((e, 3)), np.empty(e)
    limits = (model.max_thrust, model.brake_margin, model.crash_radius, model.lost_radius, model.rest_margin,
              model.speed_base, model.speed_per_distance, model.sigma_g, model.sigma_h, model.sigma_k, model.mid,
              MARGIN_M, MARGIN_N)
    _rows(np.ascontiguousarray(x, dtype=np.float64), model.phi, model.gamma, model.n, model.p, model.g, model.k,
          model.n_gamma, model.h_inv, limits, a, c, centre, radius)
    return a, c, centre, radius
