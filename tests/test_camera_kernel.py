"""The compiled camera pass against the numpy references it replaces (cone, ray test,
Blinn-Phong), pair for pair, on random states and on states placed on each test's boundary."""
import numpy as np
import pytest

from plugins.inspection.camera_kernel import inspect_pairs
from plugins.inspection.geometry import in_view
from plugins.inspection.illumination import binary_lit, blinn_phong_usable
from plugins.inspection.points import deserno_points
from plugins.inspection.sun import sun_direction

R, AU = 10.0, 1.496e11
LIGHT = dict(ambient=np.full(3, 0.4), diffuse=np.array([0.1, 0.1, 0.3]), specular=np.full(3, 1.0), shininess=100.0)
DARK, BRIGHT = 0.2, 0.83


def reference(points, positions, suns, inspected, blinn_phong):
    usable = in_view(points, positions, R) & binary_lit(points, suns, R, AU)
    if blinn_phong:
        usable &= blinn_phong_usable(points, R, positions, suns, LIGHT["ambient"], LIGHT["diffuse"],
                                     LIGHT["specular"], LIGHT["shininess"], DARK, BRIGHT)
    return inspected | usable


def compiled(points, positions, suns, inspected, blinn_phong):
    coeffs = np.unique(np.stack([LIGHT["ambient"], LIGHT["diffuse"], LIGHT["specular"]], axis=1), axis=0)
    out = inspected.copy()
    counts = inspect_pairs(points, positions, suns, R, AU, out, blinn_phong, coeffs, LIGHT["shininess"], DARK, BRIGHT)
    np.testing.assert_array_equal(counts, out.sum(axis=1))
    return out


def states(rng, count):
    positions = rng.normal(size=(count, 3))
    positions *= rng.uniform(10.5, 300, (count, 1)) / np.linalg.norm(positions, axis=1, keepdims=True)
    suns = sun_direction(rng.uniform(0, 2 * np.pi, count))
    return positions, suns


@pytest.mark.parametrize("blinn_phong", [False, True], ids=["binary", "blinn_phong"])
@pytest.mark.parametrize("num_points", [99, 400])
def test_pair_for_pair_equal_to_the_numpy_references_on_random_states(blinn_phong, num_points):
    rng = np.random.default_rng(num_points + blinn_phong)
    points = deserno_points(num_points, R)
    positions, suns = states(rng, 4000)
    inspected = rng.random((4000, len(points))) < 0.3
    got = compiled(points, positions, suns, inspected, blinn_phong)
    want = reference(points, positions, suns, inspected, blinn_phong)
    np.testing.assert_array_equal(got, want)
    assert 0.35 < got.mean() < 0.95  # the cases are mixed, not all or nothing


@pytest.mark.parametrize("blinn_phong", [False, True], ids=["binary", "blinn_phong"])
def test_equal_on_the_boundaries_cone_edge_and_terminator(blinn_phong):
    """Deputies placed so that a chosen point sits on the cone's edge (p.pa = r^2 up to rounding)
    and Suns perpendicular to a chosen point (the terminator), where a different rounding of
    either test would show."""
    rng = np.random.default_rng(7)
    points = deserno_points(99, R)
    chosen = rng.integers(0, len(points), 3000)
    normal = points[chosen] / R
    other = rng.normal(size=(3000, 3))
    tangent = other - (other * normal).sum(axis=1, keepdims=True) * normal
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    distance = rng.uniform(11, 200, (3000, 1))
    positions = R * normal + np.sqrt(distance**2 - R**2) * tangent  # p.pa = R^2 |n|^2 = r^2, |pa| = d
    suns = np.cross(normal, np.array([0.0, 0.0, 1.0]))
    suns /= np.linalg.norm(suns, axis=1, keepdims=True)
    inspected = np.zeros((3000, len(points)), dtype=bool)
    got = compiled(points, positions, suns, inspected, blinn_phong)
    np.testing.assert_array_equal(got, reference(points, positions, suns, inspected, blinn_phong))
    edge = (positions * points[chosen]).sum(axis=1)
    assert np.abs(edge - R**2).max() < 1e-9  # the chosen points really are on the edge


def test_an_inspected_point_stays_inspected_and_others_are_untouched():
    points = deserno_points(99, R)
    positions = np.array([[0.0, 0.0, 1000.0], [0.0, 0.0, -1000.0]])
    suns = np.array([[0.0, 0.0, -1.0], [0.0, 0.0, -1.0]])  # lights the -z side: copy 0 sees only dark points
    inspected = np.zeros((2, 99), dtype=bool)
    inspected[0, :5] = True
    got = compiled(points, positions, suns, inspected, False)
    np.testing.assert_array_equal(got[0], inspected[0])
    assert got[1].sum() > 20
