"""The compiled camera pass against the numpy references it replaces (cone, ray test,
Blinn-Phong), pair for pair, on random states and on states placed on each test's boundary."""
import numpy as np
import pytest

from plugins.inspection.camera_kernel import inspect_pairs
from plugins.inspection.geometry import in_view
from plugins.inspection.illumination import binary_lit, blinn_phong_usable
from plugins.inspection.points import deserno_points
from plugins.inspection.sun import sun_direction
from tests.conftest import EXPERIMENTS

R, AU = 10.0, 1.496e11
LIGHT = dict(ambient=np.full(3, 0.4), diffuse=np.array([0.1, 0.1, 0.3]), specular=np.full(3, 1.0), shininess=100.0)
DARK, BRIGHT = 0.2, 0.83


def reference(points, positions, suns, inspected, blinn_phong, radius=R):
    usable = in_view(points, positions, radius) & binary_lit(points, suns, radius, AU)
    if blinn_phong:
        usable &= blinn_phong_usable(points, radius, positions, suns, LIGHT["ambient"], LIGHT["diffuse"],
                                     LIGHT["specular"], LIGHT["shininess"], DARK, BRIGHT)
    return inspected | usable


def compiled(points, positions, suns, inspected, blinn_phong, radius=R):
    coeffs = np.unique(np.stack([LIGHT["ambient"], LIGHT["diffuse"], LIGHT["specular"]], axis=1), axis=0)
    out = inspected.copy()
    counts = inspect_pairs(points, positions, suns, radius, AU, out, blinn_phong, coeffs, LIGHT["shininess"], DARK,
                           BRIGHT)
    np.testing.assert_array_equal(counts, out.sum(axis=1))
    return out


def states(rng, count, radius=R):
    positions = rng.normal(size=(count, 3))
    positions *= rng.uniform(1.05 * radius, 30 * radius, (count, 1)) / np.linalg.norm(positions, axis=1, keepdims=True)
    suns = sun_direction(rng.uniform(0, 2 * np.pi, count))
    return positions, suns


@pytest.mark.parametrize("blinn_phong", [False, True], ids=["binary", "blinn_phong"])
@pytest.mark.parametrize("num_points, radius, inspected_before", [(99, R, 0.3), (400, R, 0.3), (99, 7.3, 0.3),
                                                                (99, R, 0.97), (13, R, 0.5), (8, R, 0.5)])
def test_pair_for_pair_equal_to_the_numpy_references_on_random_states(blinn_phong, num_points, radius,
                                                                       inspected_before):
    """Many candidates a copy, or a few (0.97 inspected before: the Blinn-Phong test's list of a
    few per copy), and point counts that fill the flags' 8-byte words or not."""
    rng = np.random.default_rng(num_points + blinn_phong)
    points = deserno_points(num_points, radius)
    positions, suns = states(rng, 4000, radius)
    inspected = rng.random((4000, len(points))) < inspected_before
    got = compiled(points, positions, suns, inspected, blinn_phong, radius)
    want = reference(points, positions, suns, inspected, blinn_phong, radius)
    np.testing.assert_array_equal(got, want)
    new = (got & ~inspected).sum() / (~inspected).sum()
    assert (0.03 if blinn_phong else 0.15) < new < 0.6, new  # the cases are mixed, not all or nothing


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


@pytest.mark.parametrize("blinn_phong", [False, True], ids=["binary", "blinn_phong"])
def test_equal_where_the_sign_test_decides_by_a_hair(blinn_phong):
    """The pass decides the shadow by the sign of b = s.p where eps < |b| (eps = 1e-6 r, the ray
    test's tolerance) and falls back to the ray test's arithmetic otherwise: Suns tilted so that
    a chosen point's b lies about the ray test's own edge (|b| near eps / 2), just inside, on and
    just outside +-eps, on both sides."""
    rng = np.random.default_rng(11)
    points = deserno_points(99, R)
    count = 4000
    chosen = rng.integers(0, len(points), count)
    normal = points[chosen] / R
    other = rng.normal(size=(count, 3))
    tangent = other - (other * normal).sum(axis=1, keepdims=True) * normal
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    eps = 1e-6 * R
    # the ray test's own edge lies near |b| = eps / 2 (root ~ |b|); the sign test's at eps
    scale = rng.choice([0.3, 0.4995, 0.5005, 1 - 1e-3, 1 - 1e-9, 1.0, 1 + 1e-9, 1 + 1e-3, 2.0], count)
    b = eps * rng.choice([-1.0, 1.0], count) * scale
    sine = b / R
    suns = np.sqrt(1.0 - sine**2)[:, None] * tangent + sine[:, None] * normal
    positions, _ = states(rng, count)
    inspected = rng.random((count, len(points))) < 0.2
    got = compiled(points, positions, suns, inspected, blinn_phong)
    np.testing.assert_array_equal(got, reference(points, positions, suns, inspected, blinn_phong))
    b_all = suns @ points.T
    decided_rows = (np.abs(b_all) > eps).all(axis=1)
    assert 0.05 < decided_rows.mean() < 0.95  # both the sign test and the fallback were exercised


def test_equal_for_points_off_the_sphere():
    """Points off the sphere by more than the sign test allows (|p|^2 - r^2 > eps^2 / 4) take the
    ray test's arithmetic for every copy."""
    rng = np.random.default_rng(12)
    points = deserno_points(99, R) * (1.0 + 1e-7)
    positions, suns = states(rng, 2000)
    inspected = np.zeros((2000, len(points)), dtype=bool)
    np.testing.assert_array_equal(compiled(points, positions, suns, inspected, False),
                                  reference(points, positions, suns, inspected, False))


def test_blinn_phong_equal_about_the_faint_highlight_bound():
    """The pass skips the specular power where n.h is below the bound at which the highlight
    could first push a channel past too_bright: deputies placed near the mirror direction of
    a chosen point, so that its n.h falls on both sides of that bound (and of the point where
    the highlight really does make it too bright)."""
    rng = np.random.default_rng(13)
    points = deserno_points(99, R)
    count = 6000
    chosen = rng.integers(0, len(points), count)
    normal = points[chosen] / R

    def unit(v):
        return v / np.linalg.norm(v, axis=1, keepdims=True)

    def tilted(axis, angle):  # unit vectors at `angle` (rad) from `axis`, in a random direction
        other = rng.normal(size=axis.shape)
        side = unit(other - (other * axis).sum(axis=1, keepdims=True) * axis)
        return np.cos(angle)[:, None] * axis + np.sin(angle)[:, None] * side

    suns = tilted(normal, np.radians(rng.uniform(5, 60, count)))
    mirror = 2 * (suns * normal).sum(axis=1, keepdims=True) * normal - suns
    view = tilted(mirror, np.radians(rng.uniform(0, 40, count)))
    positions = points[chosen] + rng.uniform(5, 100, (count, 1)) * view
    half = unit(suns + unit(positions - points[chosen]))
    n_dot_h = (half * normal).sum(axis=1)
    room = BRIGHT - (LIGHT["ambient"] + LIGHT["diffuse"]).max()  # k_s = 1
    bound = room ** (1 / LIGHT["shininess"])
    assert ((n_dot_h > bound) & (n_dot_h < bound + 1e-3)).sum() > 20
    assert ((n_dot_h < bound) & (n_dot_h > bound - 1e-3)).sum() > 20
    inspected = np.zeros((count, len(points)), dtype=bool)
    got = compiled(points, positions, suns, inspected, True)
    np.testing.assert_array_equal(got, reference(points, positions, suns, inspected, True))


@pytest.mark.parametrize("radius, sun_scale, sun_distance", [
    (1e-170, 1.0, AU),   # b^2 underflows: the sign test must not run
    (1e-160, 1.0, AU),   # b^2 on the subnormal grid
    (1e150, 1e6, np.inf),  # a non-unit Sun whose b^2 overflows
    (R, 1.0, np.nan),    # no real Sun distance
])
def test_equal_where_the_sign_test_must_step_aside(radius, sun_scale, sun_distance):
    """Inputs outside the sign test's conditions (found by review) take the ray test's arithmetic."""
    rng = np.random.default_rng(14)
    points = deserno_points(99, radius)
    positions, suns = states(rng, 300, radius)
    suns = suns * sun_scale
    inspected = np.zeros((300, len(points)), dtype=bool)
    out = inspected.copy()
    inspect_pairs(points, positions, suns, radius, sun_distance, out, False, np.zeros((1, 3)), 1.0, 0.0, 1.0)
    want = in_view(points, positions, radius) & binary_lit(points, suns, radius, sun_distance)
    np.testing.assert_array_equal(out, want)


def test_blinn_phong_shortcut_steps_aside_for_a_nan_coefficient():
    """A specular of inf times a light of 0 makes a channel's coefficient NaN: nothing is usable,
    as in the reference, and the faint-highlight shortcut must not say otherwise."""
    rng = np.random.default_rng(15)
    points = deserno_points(99, R)
    positions, suns = states(rng, 300)
    ambient, diffuse, specular = np.array([0.1, 0.1]), np.array([0.5, 0.5]), np.array([0.3, np.nan])
    out = np.zeros((300, len(points)), dtype=bool)
    inspect_pairs(points, positions, suns, R, AU, out, True, np.stack([ambient, diffuse, specular], axis=1), 100.0,
                  0.05, 0.83)
    want = in_view(points, positions, R) & binary_lit(points, suns, R, AU) & blinn_phong_usable(
        points, R, positions, suns, ambient, diffuse, specular, 100.0, 0.05, 0.83)
    np.testing.assert_array_equal(out, want)
    assert not out.any()


def test_an_inspected_point_stays_inspected_and_others_are_untouched():
    points = deserno_points(99, R)
    positions = np.array([[0.0, 0.0, 1000.0], [0.0, 0.0, -1000.0]])
    suns = np.array([[0.0, 0.0, -1.0], [0.0, 0.0, -1.0]])  # lights the -z side: copy 0 sees only dark points
    inspected = np.zeros((2, 99), dtype=bool)
    inspected[0, :5] = True
    got = compiled(points, positions, suns, inspected, False)
    np.testing.assert_array_equal(got[0], inspected[0])
    assert got[1].sum() > 20


def test_the_camera_in_the_env_under_coloured_light_matches_the_references():
    """The sensor's own light constants (products, distinct channels) under a coloured light and
    material, stepped in the env: each step's newly inspected points are the references'."""
    import corl_inspect
    from corl_inspect.load import load_experiment

    light = {"ambient": [0.9, 1.0, 0.8], "diffuse": [1.0, 0.7, 1.0], "specular": [1.0, 1.0, 0.6]}
    material = {"ambient": [0.3, 0.4, 0.35], "diffuse": [0.2, 0.1, 0.3], "specular": [0.9, 1.0, 1.0], "shininess": 40.0}
    camera = "env.sensors.camera.illumination"
    experiment = load_experiment(EXPERIMENTS / "quickstart_blinn_phong.yaml", [
        f"{camera}.light={light}", f"{camera}.material={material}", f"{camera}.too_dark=0.25"])
    env = corl_inspect.make_env(experiment, num_envs=64, seed=0)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    ka, kd, ks = (np.multiply(material[k], light[k]) for k in ("ambient", "diffuse", "specular"))
    new_points = 0
    for _ in range(80):
        before = env.pipeline.last_signals["camera"]["inspected"].copy()
        env.step(rng.uniform(-1, 1, (64, 3)))
        signals = env.pipeline.last_signals
        sim, points = signals["sim"], signals["camera"]["points"][0]
        running = signals["episode"]["step"] > 0
        usable = (in_view(points, sim["position"], R) & binary_lit(points, sim["sun_direction"], R, AU)
                  & blinn_phong_usable(points, R, sim["position"], sim["sun_direction"], ka, kd, ks,
                                       material["shininess"], 0.25, 0.83))
        got = signals["camera"]["inspected"]
        np.testing.assert_array_equal(got[running], (before | usable)[running])
        new_points += (got & ~before)[running].sum()
    assert new_points > 100


def test_the_cameras_count_outputs_equal_their_numpy_statements_to_the_bit():
    """new_points, inspected_fraction, remaining and the paid-for count, computed in one compiled
    pass, are the numpy statements' (a start pays all it saw, the others what is new), and a
    copy that starts has its inspected row cleared, the others' rows untouched."""
    from plugins.inspection.camera_kernel import clear_started, count_outputs, count_outputs_reference

    rng = np.random.default_rng(3)
    for size, n in ((1, 99), (64, 99), (1024, 400)):
        count = rng.integers(0, n + 1, size).astype(float)
        rewarded = np.minimum(count, rng.integers(0, n + 1, size).astype(float))
        started = rng.random(size) < 0.3
        expected, paid = count_outputs_reference(count, started, rewarded, n)
        got = count_outputs(count, started, rewarded, n)  # writes rewarded in place
        for a, b in zip(got, expected):
            assert a.tobytes() == b.tobytes()
        assert rewarded.tobytes() == paid.tobytes()
        inspected = rng.random((size, n)) < 0.5
        before = inspected.copy()
        clear_started(inspected, started)
        assert not inspected[started].any() and np.array_equal(inspected[~started], before[~started])
