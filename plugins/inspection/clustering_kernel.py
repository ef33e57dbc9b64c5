"""Compiled (numba) kernel of the largest-uninspected-cluster direction.

The same algorithm as `clustering.largest_cluster_direction` (deterministic start from evenly
ranked uninspected points, Lloyd until no label changes, an emptied cluster keeps its centroid,
ties to the lowest index), one row at a time in machine code: a row costs microseconds where
the batched numpy version pays tens of array calls per Lloyd iteration. That version stays as
the readable reference the tests hold this one to.
"""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def _row(points, mask, points_per_cluster, max_iterations, out):  # pragma: no cover - compiled
    n_points = points.shape[0]
    index = np.empty(n_points, dtype=np.int64)
    n = 0
    for i in range(n_points):
        if mask[i]:
            index[n] = i
            n += 1
    if n == 0:
        out[:] = 0.0
        return
    k = (n + points_per_cluster - 1) // points_per_cluster
    centroids = np.empty((k, 3))
    for j in range(k):
        centroids[j] = points[index[(j * n) // k]]
    labels = np.full(n, -1, dtype=np.int64)
    counts = np.zeros(k, dtype=np.int64)
    sums = np.zeros((k, 3))
    for _ in range(max_iterations):
        changed = False
        for a in range(n):
            p = points[index[a]]
            best, best_d = 0, np.inf
            for j in range(k):
                d = (p[0] - centroids[j, 0]) ** 2 + (p[1] - centroids[j, 1]) ** 2 + (p[2] - centroids[j, 2]) ** 2
                if d < best_d:
                    best, best_d = j, d
            if labels[a] != best:
                labels[a] = best
                changed = True
        if not changed:
            break
        counts[:] = 0
        sums[:] = 0.0
        for a in range(n):
            counts[labels[a]] += 1
            sums[labels[a]] += points[index[a]]
        for j in range(k):
            if counts[j] > 0:
                centroids[j] = sums[j] / counts[j]
    largest = 0
    for j in range(1, k):
        if counts[j] > counts[largest]:
            largest = j
    c = centroids[largest]
    norm = np.sqrt(c[0] ** 2 + c[1] ** 2 + c[2] ** 2)
    if norm > 1e-12:
        out[:] = c / norm
    else:
        out[:] = 0.0


@njit(cache=True, nogil=True)
def _rows(points, uninspected, points_per_cluster, max_iterations, out):  # pragma: no cover - compiled
    for s in range(uninspected.shape[0]):
        _row(points, uninspected[s], points_per_cluster, max_iterations, out[s])


def largest_cluster_direction_compiled(
    points: np.ndarray, uninspected: np.ndarray, points_per_cluster: int, max_iterations: int
) -> np.ndarray:
    """(S, 3) unit vectors toward each row's largest uninspected cluster; zeros when none is left."""
    out = np.empty((uninspected.shape[0], 3))
    _rows(np.ascontiguousarray(points, dtype=np.float64), np.ascontiguousarray(uninspected, dtype=np.bool_),
          int(points_per_cluster), int(max_iterations), out)
    return out
