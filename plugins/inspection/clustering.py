"""Direction to the largest cluster of uninspected points: batched, deterministic k-means.

Each row of a mask (S, N) is its own k-means problem with `k = ceil(n_uninspected / size)`
clusters; all rows run together, padded to the largest k. Lloyd's algorithm starts from
uninspected points spread evenly by index, so the answer depends only on the set of points.

Used by the tests only: this is the readable reference that the compiled kernel the sensor runs
(`clustering_kernel`) is held to, and that the scikit-learn comparison checks.
"""
from __future__ import annotations

import numpy as np


def initial_centroids(points: np.ndarray, mask: np.ndarray, k: np.ndarray, slots: int) -> np.ndarray:
    """(S, slots, 3): centroid j of row i is the uninspected point of rank floor(j n_i / k_i)."""
    n = mask.sum(axis=1)
    by_rank = np.argsort(~mask, axis=1, kind="stable")  # each row's masked indices first, in order
    target = (np.arange(slots)[None, :] * n[:, None]) // np.maximum(k, 1)[:, None]
    target = np.minimum(target, mask.shape[1] - 1)  # padding slots of small rows: any point will do
    return points[np.take_along_axis(by_rank, target, axis=1)]


def kmeans(points: np.ndarray, mask: np.ndarray, k: np.ndarray, max_iterations: int):
    """Lloyd's k-means on the masked points of each row, until no assignment changes.

    points (N, 3), mask (S, N) bool, k (S,) clusters per row (>= 1 where the row has points).
    Returns centroids (S, K, 3), member counts (S, K) and which slots are real clusters (S, K).
    Rows that have converged drop out of the work; an emptied cluster keeps its centroid.
    Assignments are kept as a one-hot (S, K, N) array: a minimum over the small cluster axis
    and a comparison are much cheaper in numpy than an argmin over it. An exact distance tie
    goes to the lower cluster index (by an offset of 1e-12 of the squared radius per index).
    """
    slots = max(int(k.max(initial=1)), 1)
    valid = np.arange(slots)[None, :] < k[:, None]
    scale = float(np.einsum("nd,nd->n", points, points).max(initial=1.0))
    offset = np.where(valid, 1e-12 * scale * np.arange(slots), np.inf)[:, :, None]  # padding never wins
    centroids = initial_centroids(points, mask, k, slots)
    counts = np.zeros(valid.shape, dtype=np.int64)
    members = np.zeros((len(mask), slots, mask.shape[1]), dtype=bool)
    active = np.arange(len(mask))
    minus_two_points_t = -2.0 * points.T
    for _ in range(max_iterations):
        c, a = centroids[active], len(active)
        # |p - c|^2 less |p|^2, which is the same for every cluster: (A, K, N), from one product
        d2 = (c.reshape(a * slots, 3) @ minus_two_points_t).reshape(a, slots, -1)
        d2 += np.einsum("akd,akd->ak", c, c)[:, :, None] + offset[active]
        new = d2 == d2.min(axis=1, keepdims=True)
        new &= mask[active][:, None, :]
        moved = (new != members[active]).any(axis=(1, 2))
        active, new = active[moved], new[moved]
        if len(active) == 0:
            break
        members[active] = new
        n_members = new.sum(axis=2)
        sums = (new.reshape(-1, new.shape[2]).astype(np.float64) @ points).reshape(len(active), slots, 3)
        counts[active] = n_members
        centroids[active] = np.where(n_members[..., None] > 0, sums / np.maximum(n_members, 1)[..., None],
                                     centroids[active])
    return centroids, counts, valid


def largest_cluster_direction(
    points: np.ndarray, uninspected: np.ndarray, points_per_cluster: int, max_iterations: int
) -> np.ndarray:
    """(S, 3) unit vectors from the chief's centre toward the centroid of each row's largest
    cluster (most members, ties to the lowest index); zeros for a row with nothing left."""
    n_left = uninspected.sum(axis=1)
    k = -(-n_left // points_per_cluster)  # ceil
    if not n_left.any():
        return np.zeros((uninspected.shape[0], 3))
    centroids, counts, valid = kmeans(points, uninspected, k, max_iterations)
    largest = np.argmax(np.where(valid, counts, -1), axis=1)
    centre = centroids[np.arange(len(largest)), largest]
    norm = np.linalg.norm(centre, axis=1, keepdims=True)
    direction = np.where(norm > 1e-12, centre / np.maximum(norm, 1e-12), 0.0)
    return np.where((n_left > 0)[:, None], direction, 0.0)
