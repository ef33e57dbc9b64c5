"""Direction to the largest cluster of uninspected points: batched, deterministic k-means.

Each row of a mask (S, N) is its own k-means problem with `k = ceil(n_uninspected / size)`
clusters; all rows run together, padded to the largest k. Lloyd's algorithm starts from
uninspected points spread evenly by index, so the answer depends only on the set of points.
"""
from __future__ import annotations

import numpy as np


def initial_centroids(points: np.ndarray, mask: np.ndarray, k: np.ndarray, slots: int) -> np.ndarray:
    """(S, slots, 3): centroid j of row i is the uninspected point of rank floor(j n_i / k_i)."""
    n = mask.sum(axis=1)
    rank = np.cumsum(mask, axis=1) - 1  # rank of each uninspected point in its row
    target = np.floor(np.arange(slots)[None, :] * n[:, None] / np.maximum(k, 1)[:, None])
    match = mask[:, None, :] & (rank[:, None, :] == target[:, :, None])
    return points[np.argmax(match, axis=2)]


def kmeans(points: np.ndarray, mask: np.ndarray, k: np.ndarray, max_iterations: int):
    """Lloyd's k-means on the masked points of each row, until no label changes.

    points (N, 3), mask (S, N) bool, k (S,) clusters per row (>= 1 where the row has points).
    Returns centroids (S, K, 3), member counts (S, K) and which slots are real clusters (S, K).
    An emptied cluster keeps its previous centroid.
    """
    slots = max(int(k.max(initial=1)), 1)
    valid = np.arange(slots)[None, :] < k[:, None]
    centroids = initial_centroids(points, mask, k, slots)
    sq_points = np.einsum("nd,nd->n", points, points)
    labels = None
    for _ in range(max_iterations):
        d2 = (
            sq_points[None, :, None]
            - 2.0 * np.einsum("nd,skd->snk", points, centroids)
            + np.einsum("skd,skd->sk", centroids, centroids)[:, None, :]
        )
        new_labels = np.argmin(np.where(valid[:, None, :], d2, np.inf), axis=2)
        if labels is not None and np.array_equal(new_labels[mask], labels[mask]):
            break
        labels = new_labels
        members = (labels[..., None] == np.arange(slots)) & mask[..., None]  # (S, N, K)
        counts = members.sum(axis=1)
        sums = np.einsum("snk,nd->skd", members.astype(float), points)
        centroids = np.where(counts[..., None] > 0, sums / np.maximum(counts, 1)[..., None], centroids)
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
