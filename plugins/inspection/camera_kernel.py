"""Compiled (numba) camera step: the perception cone, the binary ray test and the Blinn-Phong
test of every (copy, point) pair in one pass, without (E, N) temporaries.

The same arithmetic as the numpy functions it replaces in the camera (`geometry.in_view`,
`illumination.binary_lit`, `illumination.blinn_phong_usable`), which stay as the readable
references the tests hold it to: a pair is tested only while it is not yet inspected, the cone
first, then the shadow, then the light model, so most pairs cost one dot product.
"""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True, inline="always")
def _lit(p, s, radius, sun_distance, eps):  # pragma: no cover - compiled
    """`not ray_sphere_hits` for one point p on the chief and one Sun direction s."""
    b = s[0] * p[0] + s[1] * p[1] + s[2] * p[2]
    c = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]) - radius * radius
    disc = b * b - c
    root = np.sqrt(max(disc, 0.0))
    return not ((disc > 0.0) and (root - b > eps) and (-b - root <= sun_distance))


@njit(cache=True, nogil=True, inline="always")
def _usable_light(p, pa, pa2, s, radius, coeffs, shininess, too_dark, too_bright):  # pragma: no cover - compiled
    """`blinn_phong_usable` for one pair: every distinct channel within [too_dark, too_bright]."""
    p_dot_pa = pa[0] * p[0] + pa[1] * p[1] + pa[2] * p[2]
    l_dot_n = (s[0] * p[0] + s[1] * p[1] + s[2] * p[2]) / radius
    sq = pa2 - 2.0 * p_dot_pa + radius * radius
    dist = np.sqrt(max(sq, 1e-300))
    n_dot_v = (p_dot_pa / radius - radius) / dist
    sun_dot_pa = s[0] * pa[0] + s[1] * pa[1] + s[2] * pa[2]
    l_dot_v = (sun_dot_pa - radius * l_dot_n) / dist
    half_norm = np.sqrt(max(2.0 + 2.0 * l_dot_v, 1e-300))
    n_dot_h = (l_dot_n + n_dot_v) / half_norm
    diffuse_term = max(l_dot_n, 0.0)
    specular_term = max(n_dot_h, 0.0) ** shininess
    for c in range(coeffs.shape[0]):
        intensity = coeffs[c, 0] + coeffs[c, 1] * diffuse_term + coeffs[c, 2] * specular_term
        intensity = min(max(intensity, 0.0), 1.0)
        if intensity < too_dark or intensity > too_bright:
            return False
    return True


@njit(cache=True, nogil=True)
def inspect_pairs(points, positions, sun_dirs, radius, sun_distance, inspected, blinn_phong, coeffs, shininess,
                  too_dark, too_bright):  # pragma: no cover - compiled
    """Mark inspected (E, N) in place: in the cone of positions (E, 3), lit by sun_dirs (E, 3)
    and, when `blinn_phong`, usable under the distinct channel coefficients coeffs (C, 3) of
    (ambient, diffuse, specular). Returns the inspected count per copy (E,) as float."""
    r2 = radius * radius
    eps = 1e-6 * radius  # ray_sphere_hits' default tolerance
    counts = np.empty(positions.shape[0])
    for e in range(positions.shape[0]):
        pa, s = positions[e], sun_dirs[e]
        pa2 = pa[0] * pa[0] + pa[1] * pa[1] + pa[2] * pa[2]
        count = 0
        for i in range(points.shape[0]):
            if not inspected[e, i]:
                p = points[i]
                if (pa[0] * p[0] + pa[1] * p[1] + pa[2] * p[2] >= r2 and _lit(p, s, radius, sun_distance, eps)
                        and (not blinn_phong
                             or _usable_light(p, pa, pa2, s, radius, coeffs, shininess, too_dark, too_bright))):
                    inspected[e, i] = True
            count += inspected[e, i]
        counts[e] = count
    return counts
