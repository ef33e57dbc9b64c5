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


@njit(cache=True, nogil=True, inline="always")
def _centroid(sums, counts, j, centroids):  # pragma: no cover - compiled
    """centroids[j] = sums[j] / counts[j], component by component."""
    for a in range(3):
        centroids[j, a] = sums[j, a] / counts[j]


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
                _centroid(sums, counts, j, centroids)


@njit(cache=True, nogil=True)
def _unit(c0, c1, c2, out):  # pragma: no cover - compiled
    """out (3,) = (c0, c1, c2) / its length; zeros for a (near) zero vector."""
    norm = np.sqrt(c0 ** 2 + c1 ** 2 + c2 ** 2)
    if norm > 1e-12:
        out[0], out[1], out[2] = c0 / norm, c1 / norm, c2 / norm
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
    _unit(centroids[largest, 0], centroids[largest, 1], centroids[largest, 2], out)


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
def _nearest_other(px, py, pz, centroids, counts, skip):  # pragma: no cover - compiled
    best, best_d = -1, np.inf
    for j in range(counts.shape[0]):
        if j == skip or counts[j] == 0:
            continue
        d = (px - centroids[j, 0]) ** 2 + (py - centroids[j, 1]) ** 2 + (pz - centroids[j, 2]) ** 2
        if d < best_d:
            best, best_d = j, d
    return best


@njit(cache=True, nogil=True)
def incremental_rows(points, inspected, started, rows, base_labels, base_sums, base_counts,
                     points_per_cluster, labels, sums, counts, out):  # pragma: no cover - compiled
    """Update the clusters of copies `rows` (S,) to their uninspected sets (the points not
    `inspected` (E, N); `started` (E,): a new episode) and write each largest cluster's direction
    to out (S, 3). A started copy begins from the full-set clusters;
    a point no longer uninspected leaves its cluster; while more clusters hold members than
    ceil(n / points_per_cluster), the one with fewest members (ties: lowest index) is dissolved,
    each member joining the nearest remaining centroid in index order.

    Scalar arithmetic throughout (no array temporaries); each centroid is its members' sum over
    their count, as in the exact method, recomputed when a member joins."""
    centroids = np.empty((counts.shape[1], 3))
    for s in range(rows.shape[0]):
        _incremental_row(rows[s], points, inspected, started, base_labels, base_sums, base_counts, points_per_cluster,
                         labels, sums, counts, centroids, out[s])


@njit(cache=True, nogil=True)
def incremental_update(points, inspected, started, count, last_count, base_labels, base_sums, base_counts,
                       points_per_cluster, labels, sums, counts, direction):  # pragma: no cover - compiled
    """`incremental_rows` for every copy that started or whose inspected count (E,) differs from
    `last_count` (E,), which becomes `count` (in place). Returns the directions (E, 3): a copy of
    `direction` with those rows updated, or `direction` itself where no copy changed."""
    out, copied = direction, False
    centroids = np.empty((counts.shape[1], 3))
    for e in range(count.shape[0]):
        if started[e] or count[e] != last_count[e]:
            if not copied:
                out, copied = direction.copy(), True
            _incremental_row(e, points, inspected, started, base_labels, base_sums, base_counts, points_per_cluster,
                             labels, sums, counts, centroids, out[e])
            last_count[e] = count[e]
    return out


@njit(cache=True, nogil=True, inline="always")
def _incremental_row(e, points, inspected, started, base_labels, base_sums, base_counts, points_per_cluster,
                     labels, sums, counts, centroids, out):  # pragma: no cover - compiled
    """Copy e's update (`incremental_rows`), its direction into out (3,); centroids (K, 3) scratch."""
    n_points, n_clusters = points.shape[0], counts.shape[1]
    label, total, count = labels[e], sums[e], counts[e]
    if started[e]:
        label[:] = base_labels
        total[:, :] = base_sums
        count[:] = base_counts
    n = 0
    for i in range(n_points):  # one branch, taken only by a newly inspected point: predictable
        j = label[i]
        seen = inspected[e, i]
        n += np.int64(not seen)
        if seen & (j >= 0):
            label[i] = -1
            count[j] -= 1
            for a in range(3):
                total[j, a] -= points[i, a]
            if count[j] == 0:
                total[j, :] = 0.0  # no rounding left behind in an empty cluster
    target = (n + points_per_cluster - 1) // points_per_cluster
    filled = 0
    for j in range(n_clusters):
        if count[j] > 0:
            filled += 1
    if filled > target:
        for j in range(n_clusters):
            if count[j] > 0:
                _centroid(total, count, j, centroids)
    while filled > target:
        smallest = -1
        for j in range(n_clusters):
            if count[j] > 0 and (smallest < 0 or count[j] < count[smallest]):
                smallest = j
        for i in range(n_points):
            if label[i] == smallest:
                to = _nearest_other(points[i, 0], points[i, 1], points[i, 2], centroids, count, smallest)
                label[i] = to
                count[to] += 1
                for a in range(3):
                    total[to, a] += points[i, a]
                _centroid(total, count, to, centroids)
        count[smallest] = 0
        total[smallest, :] = 0.0
        filled -= 1
    largest = -1
    for j in range(n_clusters):
        if count[j] > 0 and (largest < 0 or count[j] > count[largest]):
            largest = j
    if largest < 0:
        out[:] = 0.0
    else:
        _centroid(total, count, largest, centroids)
        _unit(centroids[largest, 0], centroids[largest, 1], centroids[largest, 2], out)
