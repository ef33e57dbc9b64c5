"""Blinn-Phong intensity against a point-by-point evaluation of the textbook formula."""
import numpy as np

from plugins.inspection.geometry import in_view
from plugins.inspection.illumination import binary_lit, blinn_phong_intensity, blinn_phong_usable
from plugins.inspection.points import deserno_points
from plugins.inspection.sun import sun_direction

R, AU = 10.0, 1.496e11
KA, KD, KS, ALPHA = np.full(3, 0.4), np.full(3, 0.1), np.full(3, 1.0), 100.0
DARK, BRIGHT = 0.2, 0.83


def unit(v):
    return v / np.linalg.norm(v)


def textbook(point, deputy, sun, ka, kd, ks, alpha):
    n, light, view = unit(point), unit(sun), unit(deputy - point)
    half = unit(light + view)
    return np.clip(ka + kd * max(light @ n, 0.0) + ks * max(n @ half, 0.0) ** alpha, 0.0, 1.0)


def random_case(seed, count=8):
    rng = np.random.default_rng(seed)
    positions = rng.normal(size=(count, 3))
    positions *= rng.uniform(20, 150, (count, 1)) / np.linalg.norm(positions, axis=1, keepdims=True)
    return positions, sun_direction(rng.uniform(0, 2 * np.pi, count))


def test_intensity_matches_point_by_point_formula():
    points = deserno_points(100, R)
    positions, suns = random_case(0)
    ka, kd, ks = np.array([0.4, 0.3, 0.2]), np.array([0.1, 0.2, 0.3]), np.array([1.0, 0.5, 0.8])
    got = blinn_phong_intensity(points, R, positions, suns, ka, kd, ks, ALPHA)
    for e in range(len(positions)):
        for n in range(len(points)):
            np.testing.assert_allclose(got[e, n], textbook(points[n], positions[e], suns[e], ka, kd, ks, ALPHA),
                                       atol=1e-9)


def test_facing_the_sun_from_the_sun_side_is_too_bright():
    point = np.array([[R, 0.0, 0.0]])
    deputy = np.array([[60.0, 0.0, 0.0]])
    usable = blinn_phong_usable(point, R, deputy, np.array([[1.0, 0, 0]]), KA, KD, KS, ALPHA, DARK, BRIGHT)
    assert not usable[0, 0]  # N = L = V: the specular highlight, I = 1.5 -> clipped 1 > 0.83
    # seen from the side (V at 90 degrees to N) the highlight is gone: I ~ 0.4 + 0.1
    deputy_off = np.array([[R, 50.0, 0.0]])
    usable = blinn_phong_usable(point, R, deputy_off, np.array([[1.0, 0, 0]]), KA, KD, KS, ALPHA, DARK, BRIGHT)
    assert usable[0, 0]


def test_usable_set_is_a_subset_of_lit_and_excludes_the_highlight():
    points = deserno_points(100, R)
    positions, suns = random_case(1, count=200)
    seen = in_view(points, positions, R)
    lit = binary_lit(points, suns, R, AU)
    usable = blinn_phong_usable(points, R, positions, suns, KA, KD, KS, ALPHA, DARK, BRIGHT) & lit & seen
    assert not (usable & ~lit).any()
    rejected = seen & lit & ~usable
    assert rejected.any() and (seen & lit & usable).any()
    # every rejected point is rejected for brightness near the mirror direction, never darkness
    intensity = blinn_phong_intensity(points, R, positions, suns, KA, KD, KS, ALPHA)[..., 0]
    assert np.all(intensity[rejected] > BRIGHT)
    assert np.all(intensity[seen & lit] >= 0.4)  # ambient 0.4 keeps every lit point bright enough


def test_channels_with_equal_coefficients_are_computed_once_with_the_same_result():
    points = deserno_points(100, R)
    positions, suns = random_case(2)
    once = blinn_phong_usable(points, R, positions, suns, KA, KD, KS, ALPHA, DARK, BRIGHT)
    full = blinn_phong_intensity(points, R, positions, suns, KA, KD, KS, ALPHA)
    np.testing.assert_array_equal(once, np.all((full >= DARK) & (full <= BRIGHT), axis=-1))
