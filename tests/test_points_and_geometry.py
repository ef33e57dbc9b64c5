"""Deserno points, the perception cone and the shadow-ray test against hand cases and brute force."""
import numpy as np
import pytest

from plugins.inspection.geometry import (
    closest_approach, in_view, norm_rows, norm_rows_above, norm_rows_below, norm_rows_reference, range_rate, ray_sphere_hits,
)
from plugins.inspection import compiled_trig, initial_conditions, sun
from plugins.inspection.initial_conditions import direction_from_angles, vectors_from_uniforms, vectors_from_uniforms_reference
from plugins.inspection.illumination import binary_lit
from plugins.inspection.points import deserno_points
from plugins.inspection.sun import TWO_PI, sun_direction, sun_direction_reference, wrap_angle, wrap_angle_reference

R = 10.0
AU = 1.496e11


def test_hundred_requested_gives_ninety_nine_on_the_sphere():
    p = deserno_points(100, R)
    assert p.shape == (99, 3)
    np.testing.assert_allclose(np.linalg.norm(p, axis=1), R, rtol=1e-12)


def test_layout_does_not_depend_on_radius():
    np.testing.assert_allclose(deserno_points(100, 10.0) / 10.0, deserno_points(100, 3.0) / 3.0, atol=1e-12)


def test_points_are_evenly_spaced():
    p = deserno_points(100, 1.0)
    d = np.linalg.norm(p[:, None] - p[None], axis=2)
    np.fill_diagonal(d, np.inf)
    nearest = d.min(axis=1)
    expected = np.sqrt(4 * np.pi / 100)  # side of the equal-area patch
    assert 0.7 * expected < nearest.min() and nearest.max() < 1.3 * expected
    # the two hemispheres hold the same number of points
    assert (p[:, 2] > 1e-9).sum() == (p[:, 2] < -1e-9).sum()  # rings mirror about the equator


def test_deserno_counts_for_other_sizes():
    for requested in (10, 50, 200, 500):
        count = len(deserno_points(requested, 1.0))
        assert abs(count - requested) <= 0.1 * requested + 2


def _segment_enters_sphere(a, b, radius, samples=4000):
    """Sample the open segment a -> b, densely (geometrically) toward the end b on the sphere."""
    t = np.concatenate([np.linspace(0.0, 1.0, samples)[1:-1], 1.0 - np.logspace(-9, -1, samples)])[:, None]
    xs = a + t * (b - a)
    return bool((np.linalg.norm(xs, axis=1) < radius * (1 - 1e-9)).any())


def test_perception_cone_matches_brute_force_line_of_sight():
    rng = np.random.default_rng(0)
    points = deserno_points(100, R)
    positions = rng.normal(size=(12, 3))
    positions *= rng.uniform(15, 200, (12, 1)) / np.linalg.norm(positions, axis=1, keepdims=True)
    got = in_view(points, positions, R)
    for e, pa in enumerate(positions):
        for n, p in enumerate(points):
            margin = abs(pa @ p - R**2) / R**2
            if margin < 1e-3:
                continue  # grazing: either answer is right
            assert got[e, n] == (not _segment_enters_sphere(pa, p, R)), (e, n)


def test_perception_cone_is_the_papers_inequality():
    rng = np.random.default_rng(1)
    points = deserno_points(100, R)
    pa = rng.uniform(-100, 100, (20, 3))
    norm = np.linalg.norm(pa, axis=1, keepdims=True)
    paper = (pa / norm) @ points.T >= R * (1 - (norm - R) / norm)
    np.testing.assert_array_equal(in_view(points, pa, R), paper)


def test_ray_hand_cases():
    centre = np.zeros(3)
    origins = np.array([[R, 0, 0], [-R, 0, 0], [0, R, 0], [-20.0, 0, 0], [-20.0, R, 0]])
    toward_plus_x = np.array([[1.0, 0, 0]])
    hits = ray_sphere_hits(origins, toward_plus_x, AU, centre, R)[0]
    # on the lit side: leaves at once; far side: crosses the sphere; tangent point on the side:
    # tangent root is no hit; from outside through the centre: hit; grazing at y = R: tangent
    np.testing.assert_array_equal(hits, [False, True, False, True, False])
    # a segment too short to reach the sphere does not hit
    assert not ray_sphere_hits(np.array([[-20.0, 0, 0]]), toward_plus_x, 5.0, centre, R)[0, 0]


def test_binary_lit_set_is_the_sun_facing_hemisphere():
    points = deserno_points(100, R)
    angles = np.linspace(0, 2 * np.pi, 37)
    sun = sun_direction(angles)
    lit = binary_lit(points, sun, R, AU)
    facing = sun @ points.T
    clear = np.abs(facing) > 1e-9 * R
    np.testing.assert_array_equal(lit[clear], facing[clear] > 0)


def test_sun_direction_and_wrap():
    np.testing.assert_allclose(sun_direction(np.array([0.0, np.pi / 2])), [[1, 0, 0], [0, 1, 0]], atol=1e-15)
    np.testing.assert_allclose(wrap_angle(np.array([-0.1, 2 * np.pi, 7.0])), [2 * np.pi - 0.1, 0.0, 7.0 - 2 * np.pi])
    assert np.all(wrap_angle(np.array([-1e-20])) < 2 * np.pi)


def test_vector_helpers_equal_numpys_own_forms_to_the_bit():
    """The lean forms the step uses hold numpy's norm and stacked trigonometry exactly, on
    strided views (the simulator's position) as well as on contiguous arrays."""
    rng = np.random.default_rng(7)
    state = rng.normal(scale=300.0, size=(4096, 6))
    for v in (state[:, :3], state[:, 3:], np.ascontiguousarray(state[:, :3]), state[:1, :3]):
        assert np.array_equal(norm_rows(v), np.linalg.norm(v, axis=1))
    angle = rng.uniform(-10.0, 10.0, 4096)
    assert np.array_equal(sun_direction(angle), np.stack([np.cos(angle), np.sin(angle), np.zeros_like(angle)], -1))
    az, el = rng.uniform(0, 2 * np.pi, 4096), rng.uniform(-np.pi / 2, np.pi / 2, 4096)
    ce = np.cos(el)
    assert np.array_equal(direction_from_angles(az, el), np.stack([ce * np.cos(az), ce * np.sin(az), np.sin(el)], -1))
    np.testing.assert_allclose(np.linalg.norm(direction_from_angles(az, el), axis=1), 1.0, rtol=1e-15)


def test_compiled_wrap_and_norm_equal_their_numpy_statements_to_the_bit():
    """The compiled `wrap_angle` is `np.mod(angle, 2 pi)` with 2 pi itself made 0, bit for bit
    (zero signs, the edges of (-2 pi, 2 pi), far outside it, NaN and inf); the compiled
    `norm_rows` is the square root of `dot_rows`, on strided views and across magnitudes."""
    rng = np.random.default_rng(11)
    edges = np.array([0.0, -0.0, TWO_PI, -TWO_PI, np.nextafter(TWO_PI, 0), np.nextafter(TWO_PI, 7),
                      np.nextafter(-TWO_PI, 0), np.nextafter(-TWO_PI, -7), -1e-20, 1e-300, -1e-300, 5e-324,
                      -5e-324, np.nan, np.inf, -np.inf, 1e300, -1e300, np.pi, -np.pi, 3 * TWO_PI, -3 * TWO_PI])
    for angle in (rng.uniform(-0.02, TWO_PI, 100_000), rng.uniform(-100, 100, 100_000), rng.normal(0, 1e6, 10_000),
                  edges, rng.permutation(np.concatenate([edges, rng.uniform(-1, 7, 50)]))):
        with np.errstate(invalid="ignore"):
            assert wrap_angle(angle).tobytes() == wrap_angle_reference(angle).tobytes()
    single = rng.uniform(-1, 7, 100).astype(np.float32)  # not the simulator's float64: numpy's own float32 mod
    assert wrap_angle(single).dtype == np.float32 and wrap_angle(single).tobytes() == wrap_angle_reference(single).tobytes()
    state = rng.normal(size=(10_000, 6))
    specials = np.array([[np.nan, 0, 0], [np.inf, 1, 2], [-0.0, -0.0, -0.0], [0, 0, 0], [1e308, 1e308, 1e308]])
    with np.errstate(over="ignore", invalid="ignore"):
        for v in (state[:, :3], state[:, 3:], state[:, :3] * 1e-160, state[:, :3] * 1e155, specials, state[:0, :3]):
            assert norm_rows(v).tobytes() == norm_rows_reference(v).tobytes()
            lengths = norm_rows_reference(v)
            for bound in (1.0, 15.0, float(lengths[0]) if len(lengths) else 2.0, np.inf):  # a row's own length: the edge
                assert np.array_equal(norm_rows_below(v, bound), lengths < bound)
                assert np.array_equal(norm_rows_above(v, bound), lengths > bound)
                assert norm_rows_below(v, bound).dtype == np.bool_
    assert np.array_equal(norm_rows_below(state[:5, :3].astype(np.float32), np.float32(1.0)),
                          norm_rows_reference(state[:5, :3].astype(np.float32)) < np.float32(1.0))  # numpy's statements


@pytest.mark.parametrize("bad", [0, -5])
def test_deserno_rejects_nonpositive_counts(bad):
    with pytest.raises(ValueError):
        deserno_points(bad, R)


def test_range_rate_is_the_derivative_of_the_distance():
    """Independent reference: a central difference of |p + v t| along straight-line motion."""
    rng = np.random.default_rng(3)
    p, v = rng.normal(0, 50, (1000, 3)), rng.normal(0, 0.3, (1000, 3))
    h = 1e-3
    numeric = (np.linalg.norm(p + h * v, axis=1) - np.linalg.norm(p - h * v, axis=1)) / (2 * h)
    np.testing.assert_allclose(range_rate(p, v), numeric, rtol=1e-6, atol=1e-9)
    head_on = range_rate(np.array([[30.0, 0, 0], [0, 0, 0]]), np.array([[-0.4, 0.1, 0], [1.0, 0, 0]]))
    np.testing.assert_array_equal(head_on, [-0.4, 0.0])  # closing at 0.4 m/s; at the origin 0, not NaN


def test_closest_approach_is_the_least_distance_on_the_coasting_line():
    """Independent reference: the least of |p + v t| over a fine grid of t in [0, horizon]."""
    rng = np.random.default_rng(4)
    p, v = rng.normal(0, 50, (500, 3)), rng.normal(0, 0.3, (500, 3))
    v[:5] = 0.0  # at rest: the distance now, at t = 0
    horizon = 300.0
    grid = np.linspace(0.0, horizon, 30001)
    distances = np.linalg.norm(p[:, None, :] + v[:, None, :] * grid[None, :, None], axis=2)
    distance, time = closest_approach(p, v, horizon)
    np.testing.assert_allclose(distance, distances.min(axis=1), rtol=1e-7, atol=1e-6)
    np.testing.assert_allclose(time, grid[distances.argmin(axis=1)], atol=2 * horizon / 30000)
    # head-on from 40 m at 0.3 m/s: through the centre at 133 s; a fly-by with as much sideways
    # speed: closest at (20, 20, 0) m, 66.7 s from now
    distance, time = closest_approach(np.array([[40.0, 0, 0], [40.0, 0, 0]]), np.array([[-0.3, 0, 0], [-0.3, 0.3, 0]]),
                                      horizon)
    np.testing.assert_allclose(distance, [0.0, 20 * np.sqrt(2)], atol=1e-12)
    np.testing.assert_allclose(time, [40 / 0.3, 20 / 0.3])
    np.testing.assert_array_equal(closest_approach(np.array([[40.0, 0, 0]]), np.array([[0.3, 0, 0]]), horizon)[1], [0.0])


@pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")  # numpy: cos(inf) is nan
def test_compiled_trig_passes_equal_their_numpy_statements_to_the_bit(monkeypatch):
    """The Sun direction and the starts' vectors: one compiled pass each where that pass gives
    numpy's bits on this machine's sample (checked once per process), numpy's statement
    otherwise; the same bits either way, on the simulator's arguments and far outside them.
    The compiled pass itself is held to numpy only where its machine's check passed (on an
    AVX-512 numpy it may not, and the env then never takes it)."""
    rng = np.random.default_rng(11)
    angle = np.concatenate([rng.uniform(0, TWO_PI, 5000), rng.uniform(-1e5, 1e5, 1000),
                            [0.0, -0.0, np.pi, TWO_PI, np.nan, np.inf, 1e300]])
    u = rng.random((3000, 2, 3))
    u[0] = 0.0
    low, high = np.array([50.0, 0.0]), np.array([100.0, 0.3])
    here = (sun.compiled_sun_direction_matches(), initial_conditions.compiled_vectors_match())
    for sun_compiled, vectors_compiled in {here, (False, False)}:
        monkeypatch.setattr(sun, "compiled_sun_direction_matches", lambda: sun_compiled)
        monkeypatch.setattr(initial_conditions, "compiled_vectors_match", lambda: vectors_compiled)
        got = sun_direction(angle)
        assert got.shape == (len(angle), 3) and got.dtype == np.float64
        assert compiled_trig.same_bits(got, sun_direction_reference(angle))
        assert compiled_trig.same_bits(vectors_from_uniforms(u, low, high), vectors_from_uniforms_reference(u, low, high))
    # what the compiled passes do not take goes to numpy: a list, float32, 2-D angles, other
    # ranges, float32 ranges (whose subtraction the reference does in float32)
    assert np.array_equal(sun_direction([0.5, 1.0]), sun_direction_reference([0.5, 1.0]))
    assert sun_direction(np.float32([0.5])).dtype == np.float64
    assert np.array_equal(sun_direction(angle[:6].reshape(2, 3)), sun_direction_reference(angle[:6].reshape(2, 3)))
    assert np.array_equal(vectors_from_uniforms(u[:, 0], 50.0, 100.0), vectors_from_uniforms_reference(u[:, 0], 50.0, 100.0))
    low32, high32 = np.float32([50.1, 0.01]), np.float32([100.3, 0.3])
    assert compiled_trig.same_bits(vectors_from_uniforms(u, low32, high32), vectors_from_uniforms_reference(u, low32, high32))


def test_a_compiled_trig_pass_that_differs_from_numpy_in_one_bit_is_not_taken(monkeypatch):
    """The machine check itself: a compiled pass whose values are one unit in the last place off
    numpy's on part of the sample (as an AVX-512 numpy's cos can be) fails its check, and the
    env's functions then give numpy's values."""
    real_sun, real_vectors = sun._sun_direction, initial_conditions._vectors

    def sun_off(angle, out):
        real_sun(angle, out)
        out[::7, 0] = np.nextafter(out[::7, 0], np.inf)

    def vectors_off(u, low, high, out):
        real_vectors(u, low, high, out)
        out[::5, 0, 1] = np.nextafter(out[::5, 0, 1], -np.inf)

    checks = (sun.compiled_sun_direction_matches, initial_conditions.compiled_vectors_match)
    monkeypatch.setattr(sun, "_sun_direction", sun_off)
    monkeypatch.setattr(initial_conditions, "_vectors", vectors_off)
    try:
        for check in checks:
            check.cache_clear()
            assert check() is False
        angle = np.linspace(0.0, 7.0, 1000)
        assert compiled_trig.same_bits(sun_direction(angle), sun_direction_reference(angle))
        u, low, high = np.random.default_rng(3).random((200, 2, 3)), np.array([50.0, 0.0]), np.array([100.0, 0.3])
        assert compiled_trig.same_bits(vectors_from_uniforms(u, low, high), vectors_from_uniforms_reference(u, low, high))
    finally:
        for check in checks:
            check.cache_clear()  # the next caller checks the real pass again
