"""The batched k-means against scikit-learn's Lloyd from the same start, and hand cases."""
import numpy as np
import pytest

from plugins.inspection.clustering import initial_centroids, largest_cluster_direction
from plugins.inspection.points import deserno_points

sklearn_cluster = pytest.importorskip("sklearn.cluster")


def test_matches_scikit_learn_lloyd_from_the_same_start():
    rng = np.random.default_rng(0)
    points = rng.normal(size=(99, 3))
    points /= np.linalg.norm(points, axis=1, keepdims=True)
    masks = rng.random((40, 99)) < rng.uniform(0.05, 0.95, (40, 1))
    masks[0] = True
    got = largest_cluster_direction(points, masks, 10, 300)
    for i, mask in enumerate(masks):
        n = mask.sum()
        k = -(-n // 10)
        start = initial_centroids(points, mask[None], np.array([k]), k)[0]
        km = sklearn_cluster.KMeans(k, init=start, n_init=1, max_iter=300, tol=0.0, algorithm="lloyd").fit(points[mask])
        counts = np.bincount(km.labels_, minlength=k)
        centre = km.cluster_centers_[np.argmax(counts)]
        np.testing.assert_allclose(got[i], centre / np.linalg.norm(centre), atol=1e-9, err_msg=f"row {i}")


def test_points_toward_the_bigger_group():
    points = deserno_points(100, 10.0)
    # uninspected: a big cap around +z and a small cap around -x
    big = points[:, 2] > 6.0
    small = points[:, 0] < -9.0
    direction = largest_cluster_direction(points, (big | small)[None], 10, 100)[0]
    assert big.sum() > 2 * small.sum()
    # k = ceil(n / 10) splits the cap too; the largest cluster is a piece of the cap
    assert direction[2] > 0.6 and direction[0] > -0.5


def test_nothing_left_gives_zeros_and_one_point_gives_its_direction():
    points = deserno_points(100, 10.0)
    masks = np.zeros((2, len(points)), dtype=bool)
    masks[1, 17] = True
    got = largest_cluster_direction(points, masks, 10, 100)
    np.testing.assert_array_equal(got[0], 0.0)
    np.testing.assert_allclose(got[1], points[17] / 10.0, atol=1e-12)


def test_depends_only_on_the_set_and_batches_agree():
    points = deserno_points(100, 10.0)
    rng = np.random.default_rng(3)
    masks = rng.random((16, len(points))) < 0.6
    together = largest_cluster_direction(points, masks, 10, 100)
    alone = np.stack([largest_cluster_direction(points, m[None], 10, 100)[0] for m in masks])
    np.testing.assert_allclose(together, alone, atol=1e-12)
