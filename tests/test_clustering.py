"""The batched k-means against scikit-learn's Lloyd from the same start, and hand cases."""
import numpy as np
import pytest

from plugins.inspection.clustering import initial_centroids, largest_cluster_direction
from plugins.inspection.clustering_kernel import largest_cluster_direction_compiled
from plugins.inspection.points import deserno_points

sklearn_cluster = pytest.importorskip("sklearn.cluster")
IMPLEMENTATIONS = pytest.mark.parametrize("direction_of", [largest_cluster_direction, largest_cluster_direction_compiled],
                                          ids=["numpy", "compiled"])


@IMPLEMENTATIONS
def test_matches_scikit_learn_lloyd_from_the_same_start(direction_of):
    rng = np.random.default_rng(0)
    points = rng.normal(size=(99, 3))
    points /= np.linalg.norm(points, axis=1, keepdims=True)
    masks = rng.random((40, 99)) < rng.uniform(0.05, 0.95, (40, 1))
    masks[0] = True
    got = direction_of(points, masks, 10, 300)
    for i, mask in enumerate(masks):
        n = mask.sum()
        k = -(-n // 10)
        start = initial_centroids(points, mask[None], np.array([k]), k)[0]
        km = sklearn_cluster.KMeans(k, init=start, n_init=1, max_iter=300, tol=0.0, algorithm="lloyd").fit(points[mask])
        counts = np.bincount(km.labels_, minlength=k)
        centre = km.cluster_centers_[np.argmax(counts)]
        np.testing.assert_allclose(got[i], centre / np.linalg.norm(centre), atol=1e-9, err_msg=f"row {i}")


@IMPLEMENTATIONS
def test_points_toward_the_bigger_group(direction_of):
    points = deserno_points(100, 10.0)
    # uninspected: a big cap around +z and a small cap around -x
    big = points[:, 2] > 6.0
    small = points[:, 0] < -9.0
    direction = direction_of(points, (big | small)[None], 10, 100)[0]
    assert big.sum() > 2 * small.sum()
    # k = ceil(n / 10) splits the cap too; the largest cluster is a piece of the cap
    assert direction[2] > 0.6 and direction[0] > -0.5


@IMPLEMENTATIONS
def test_nothing_left_gives_zeros_and_one_point_gives_its_direction(direction_of):
    points = deserno_points(100, 10.0)
    masks = np.zeros((2, len(points)), dtype=bool)
    masks[1, 17] = True
    got = direction_of(points, masks, 10, 100)
    np.testing.assert_array_equal(got[0], 0.0)
    np.testing.assert_allclose(got[1], points[17] / 10.0, atol=1e-12)


@IMPLEMENTATIONS
def test_depends_only_on_the_set_and_batches_agree(direction_of):
    points = deserno_points(100, 10.0)
    rng = np.random.default_rng(3)
    masks = rng.random((16, len(points))) < 0.6
    together = direction_of(points, masks, 10, 100)
    alone = np.stack([direction_of(points, m[None], 10, 100)[0] for m in masks])
    np.testing.assert_allclose(together, alone, rtol=0, atol=1e-12)  # matrix products may block differently


def test_compiled_and_numpy_agree_on_the_chief_but_for_exact_ties():
    """Deserno points are symmetric, so a point can be exactly as far from two centroids; the
    two implementations round such distances differently. Elsewhere they agree to rounding."""
    points = deserno_points(100, 10.0)
    rng = np.random.default_rng(5)
    masks = rng.random((400, len(points))) < rng.uniform(0.0, 1.0, (400, 1))
    diff = np.abs(largest_cluster_direction(points, masks, 10, 100)
                  - largest_cluster_direction_compiled(points, masks, 10, 100)).max(axis=1)
    assert (diff < 1e-9).mean() > 0.9
