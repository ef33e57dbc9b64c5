"""Compiled (numba) kernels of the largest-uninspected-cluster direction.

`largest_cluster_direction_compiled` is the exact method: the same algorithm as
`clustering.largest_cluster_direction` (deterministic start from evenly ranked uninspected
points, Lloyd until no label changes, an emptied cluster keeps its centroid, ties to the lowest
index), one row at a time in machine code: a row costs microseconds where the batched numpy
version pays tens of array calls per Lloyd iteration. That version stays as the readable
reference the tests hold this one to.

`incremental_rows` is the incremental method's update (the cluster sensor's `method:
incremental`, documented there), compiled here beside the Lloyd loop whose full-set clustering
(`full_set_clusters`) it starts from.
"""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def _lloyd(points, index, n, k, max_iterations, centroids, labels, counts, sums):  # pragma: no cover - compiled
    """Lloyd's k-means of the n points `points[index[:n]]` into k clusters from the evenly ranked
    start; fills centroids (k, 3), labels (n,), counts (k,) and sums (k, 3) of the members."""
    for j in range(k):
        centroids[j] = points[index[(j * n) // k]]
    labels[:n] = -1
    counts[:k] = 0
    sums[:k] = 0.0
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
        counts[:k] = 0
        sums[:k] = 0.0
        for a in range(n):
            counts[labels[a]] += 1
            sums[labels[a]] += points[index[a]]
        for j in range(k):
            if counts[j] > 0:
                centroids[j] = sums[j] / counts[j]


@njit(cache=True, nogil=True)
def _unit(c, out):  # pragma: no cover - compiled
    norm = np.sqrt(c[0] ** 2 + c[1] ** 2 + c[2] ** 2)
    if norm > 1e-12:
        out[:] = c / norm
    else:
        out[:] = 0.0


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
    labels = np.empty(n, dtype=np.int64)
    counts = np.zeros(k, dtype=np.int64)
    sums = np.zeros((k, 3))
    _lloyd(points, index, n, k, max_iterations, centroids, labels, counts, sums)
    largest = 0
    for j in range(1, k):
        if counts[j] > counts[largest]:
            largest = j
    _unit(centroids[largest], out)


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


@njit(cache=True, nogil=True)
def full_set_clusters(points, points_per_cluster, max_iterations):  # pragma: no cover - compiled
    """The exact clustering of all N points: labels (N,), member sums (K, 3), counts (K,)."""
    n = points.shape[0]
    k = (n + points_per_cluster - 1) // points_per_cluster
    index = np.arange(n)
    centroids = np.empty((k, 3))
    labels = np.empty(n, dtype=np.int64)
    counts = np.zeros(k, dtype=np.int64)
    sums = np.zeros((k, 3))
    _lloyd(points, index, n, k, max_iterations, centroids, labels, counts, sums)
    return labels, sums, counts


@njit(cache=True, nogil=True)
def _nearest_other(p, sums, counts, skip):  # pragma: no cover - compiled
    best, best_d = -1, np.inf
    for j in range(counts.shape[0]):
        if j == skip or counts[j] == 0:
            continue
        c0, c1, c2 = sums[j, 0] / counts[j], sums[j, 1] / counts[j], sums[j, 2] / counts[j]
        d = (p[0] - c0) ** 2 + (p[1] - c1) ** 2 + (p[2] - c2) ** 2
        if d < best_d:
            best, best_d = j, d
    return best


@njit(cache=True, nogil=True)
def incremental_rows(points, uninspected, started, rows, base_labels, base_sums, base_counts,
                     points_per_cluster, labels, sums, counts, out):  # pragma: no cover - compiled
    """Update the clusters of copies `rows` (S,) to their uninspected sets (S, N) and write each
    largest cluster's direction to out (S, 3). A started copy begins from the full-set clusters;
    a point no longer uninspected leaves its cluster; while more clusters hold members than
    ceil(n / points_per_cluster), the one with fewest members (ties: lowest index) is dissolved,
    each member joining the nearest remaining centroid in index order."""
    n_points = points.shape[0]
    for s in range(rows.shape[0]):
        e = rows[s]
        if started[s]:
            labels[e, :] = base_labels
            sums[e, :, :] = base_sums
            counts[e, :] = base_counts
        n = 0
        for i in range(n_points):
            j = labels[e, i]
            if uninspected[s, i]:
                n += 1
            elif j >= 0:
                labels[e, i] = -1
                counts[e, j] -= 1
                sums[e, j] -= points[i]
                if counts[e, j] == 0:
                    sums[e, j] = 0.0  # no rounding left behind in an empty cluster
        target = (n + points_per_cluster - 1) // points_per_cluster
        filled = 0
        for j in range(counts.shape[1]):
            if counts[e, j] > 0:
                filled += 1
        while filled > target:
            smallest = -1
            for j in range(counts.shape[1]):
                if counts[e, j] > 0 and (smallest < 0 or counts[e, j] < counts[e, smallest]):
                    smallest = j
            for i in range(n_points):
                if labels[e, i] == smallest:
                    to = _nearest_other(points[i], sums[e], counts[e], smallest)
                    labels[e, i] = to
                    counts[e, to] += 1
                    sums[e, to] += points[i]
            counts[e, smallest] = 0
            sums[e, smallest] = 0.0
            filled -= 1
        largest = -1
        for j in range(counts.shape[1]):
            if counts[e, j] > 0 and (largest < 0 or counts[e, j] > counts[e, largest]):
                largest = j
        if largest < 0:
            out[s] = 0.0
        else:
            _unit(sums[e, largest] / counts[e, largest], out[s])
