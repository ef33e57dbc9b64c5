"""Illumination models deciding which chief points give usable images.

Binary ray model: a point is lit unless the ray from it toward the Sun meets the chief again.
Blinn-Phong model: among lit points, the RGB intensity seen from the deputy must lie inside
[too_dark, too_bright] on every channel. The Sun is a directional light (1 AU away, so rays are
parallel to the Sun direction to within 1e-10 rad).
"""
from __future__ import annotations

import numpy as np

from plugins.inspection.geometry import dot_pairs, dot_rows, ray_sphere_hits


def binary_lit(points: np.ndarray, sun_dirs: np.ndarray, chief_radius: float, sun_distance: float) -> np.ndarray:
    """(E, N) bool: the segment from each point toward the Sun leaves the chief unhit."""
    return ~ray_sphere_hits(points, sun_dirs, sun_distance, np.zeros(3), chief_radius)


def blinn_phong_intensity(
    points: np.ndarray,
    chief_radius: float,
    positions: np.ndarray,
    sun_dirs: np.ndarray,
    ambient: np.ndarray,
    diffuse: np.ndarray,
    specular: np.ndarray,
    shininess: float,
) -> np.ndarray:
    """RGB intensity (E, N, C) in [0, 1] of each point as seen from each deputy.

    `I = ka ia + kd max(L.N, 0) id + ks max(N.H, 0)^alpha is`, clipped to [0, 1]; `ambient`,
    `diffuse`, `specular` are the products k * i per channel, shape (C,). N is the outward
    normal, L the unit vector to the Sun, V the unit vector from the point to the deputy,
    H = unit(L + V). All dot products come from `dot_pairs`, without (E, N, 3) arrays.
    """
    r = chief_radius
    p_dot_pa = dot_pairs(positions, points)  # (E, N), m^2
    l_dot_n = dot_pairs(sun_dirs, points) / r
    sq = dot_rows(positions, positions)[:, None] - 2.0 * p_dot_pa + r * r
    dist = np.sqrt(np.maximum(sq, 1e-300))  # |p_a - p|, m
    n_dot_v = (p_dot_pa / r - r) / dist
    sun_dot_pa = dot_rows(sun_dirs, positions)[:, None]
    l_dot_v = (sun_dot_pa - r * l_dot_n) / dist
    half_norm = np.sqrt(np.maximum(2.0 + 2.0 * l_dot_v, 1e-300))
    n_dot_h = (l_dot_n + n_dot_v) / half_norm
    diffuse_term = np.maximum(l_dot_n, 0.0)[..., None]
    specular_term = (np.maximum(n_dot_h, 0.0) ** shininess)[..., None]
    intensity = ambient + diffuse * diffuse_term + specular * specular_term
    return np.clip(intensity, 0.0, 1.0)


def blinn_phong_usable(
    points: np.ndarray,
    chief_radius: float,
    positions: np.ndarray,
    sun_dirs: np.ndarray,
    ambient: np.ndarray,
    diffuse: np.ndarray,
    specular: np.ndarray,
    shininess: float,
    too_dark: float,
    too_bright: float,
) -> np.ndarray:
    """(E, N) bool: no channel above `too_bright` and none below `too_dark`.

    Channels with identical coefficients give identical intensities, so each distinct channel
    is computed once (a grey chief under white light costs one channel, not three).
    """
    coeffs = np.unique(np.stack([ambient, diffuse, specular], axis=1), axis=0)
    intensity = blinn_phong_intensity(
        points, chief_radius, positions, sun_dirs, coeffs[:, 0], coeffs[:, 1], coeffs[:, 2], shininess
    )
    return np.all((intensity >= too_dark) & (intensity <= too_bright), axis=-1)
