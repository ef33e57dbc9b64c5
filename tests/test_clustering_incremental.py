"""The incremental cluster method against a plain-Python statement of its rule, its invariants
along random inspection orders, and the sensor in the env (exact stays the default)."""
import numpy as np
import pytest

from plugins.inspection.clustering import largest_cluster_direction
from plugins.inspection.clustering_kernel import full_set_clusters, incremental_rows, incremental_update
from plugins.inspection.points import deserno_points
from tests.conftest import EXPERIMENTS

PPC = 10


class Reference:
    """The rule in plain Python (dicts of member sets, centroids recomputed from the members)."""

    def __init__(self, points, labels):
        self.points = points
        self.members = {}
        for i, j in enumerate(labels):
            self.members.setdefault(int(j), set()).add(i)

    def centroid(self, j):
        return self.points[sorted(self.members[j])].mean(axis=0)

    def update(self, uninspected):
        for m in self.members.values():
            m.intersection_update(np.flatnonzero(uninspected).tolist())
        self.members = {j: m for j, m in self.members.items() if m}
        target = -(-int(uninspected.sum()) // PPC)
        while len(self.members) > target:
            smallest = min(self.members, key=lambda j: (len(self.members[j]), j))
            leaving = sorted(self.members.pop(smallest))
            for i in leaving:  # one at a time: each join moves its cluster's centroid
                d = {j: float(((self.points[i] - self.centroid(j)) ** 2).sum()) for j in sorted(self.members)}
                to = min(d, key=lambda j: (d[j], j))
                self.members[to].add(i)
        if not self.members:
            return np.zeros(3)
        largest = max(self.members, key=lambda j: (len(self.members[j]), -j))
        c = self.centroid(largest)
        return c / np.linalg.norm(c)


def run_kernel(points, masks, started):
    """Apply a sequence of (E, N) uninspected masks; the directions (T, E, 3) and final state."""
    labels0, sums0, counts0 = full_set_clusters(points, PPC, 100)
    e, n, k = masks.shape[1], len(points), len(counts0)
    labels, sums, counts = np.full((e, n), -1), np.zeros((e, k, 3)), np.zeros((e, k), dtype=np.int64)
    out = []
    for t, mask in enumerate(masks):
        o = np.empty((e, 3))
        incremental_rows(points, ~mask, started[t], np.arange(e), labels0, sums0, counts0, PPC, labels, sums, counts, o)
        out.append(o)
    return np.stack(out), (labels, sums, counts)


def random_orders(points, copies, steps, rng):
    """Masks along random inspection orders: points leave in bursts of 0-12, all by the end."""
    masks = np.ones((steps, copies, len(points)), dtype=bool)
    for c in range(copies):
        order = rng.permutation(len(points))
        cuts = np.minimum(np.cumsum(rng.integers(0, 13, steps)), len(points))
        cuts[-1] = len(points)
        for t in range(steps):
            masks[t, c, order[:cuts[t]]] = False
    return masks


def episodes(num_points, copies, steps, seed):
    """Chief points, masks along random inspection orders (T, copies, N), and the start flags
    (T, copies): every copy starts at the first step."""
    points = deserno_points(num_points, 10.0)
    masks = random_orders(points, copies, steps, np.random.default_rng(seed))
    started = np.zeros((steps, copies), dtype=bool)
    started[0] = True
    return points, masks, started


@pytest.mark.parametrize("num_points", [100, 400])
def test_agrees_with_the_plain_python_rule_along_random_orders(num_points):
    steps = 40 if num_points == 100 else 60
    points, masks, started = episodes(num_points, 6, steps, num_points)
    got, _ = run_kernel(points, masks, started)
    labels0, _, _ = full_set_clusters(points, PPC, 100)
    for c in range(6):
        ref = Reference(points, labels0)
        for t in range(steps):
            np.testing.assert_allclose(got[t, c], ref.update(masks[t, c]), atol=1e-9, err_msg=f"copy {c}, step {t}")


def test_the_state_is_a_partition_of_the_uninspected_points_with_k_clusters():
    points, masks, started = episodes(400, 8, 50, 1)
    for t in (5, 20, 49):
        _, (labels, sums, counts) = run_kernel(points, masks[:t + 1], started[:t + 1])
        for c in range(8):
            mask = masks[t, c]
            assert (labels[c][~mask] == -1).all() and (labels[c][mask] >= 0).all()
            filled = np.flatnonzero(counts[c])
            assert len(filled) <= -(-mask.sum() // PPC)  # never more than k = ceil(n / 10)
            np.testing.assert_array_equal(np.bincount(labels[c][mask], minlength=counts.shape[1]), counts[c])
            for j in filled:  # the running sums are the members' sums
                np.testing.assert_allclose(sums[c, j], points[labels[c] == j].sum(axis=0), atol=1e-9)


def test_a_fresh_start_is_the_exact_clustering_and_a_restart_forgets_the_past():
    points, masks, started = episodes(100, 4, 10, 2)
    masks[0] = True  # the first step: nothing inspected yet
    masks[-1] = True  # the last step restarts every copy with nothing inspected
    started[-1] = True
    got, _ = run_kernel(points, masks, started)
    exact = largest_cluster_direction(points, np.ones((1, len(points)), dtype=bool), PPC, 100)[0]
    np.testing.assert_allclose(got[0], np.broadcast_to(exact, (4, 3)), atol=1e-9)
    np.testing.assert_allclose(got[-1], np.broadcast_to(exact, (4, 3)), atol=1e-9)


def test_only_the_given_rows_change():
    points = deserno_points(100, 10.0)
    labels0, sums0, counts0 = full_set_clusters(points, PPC, 100)
    labels, sums = np.full((3, 99), -1), np.zeros((3, len(counts0), 3))
    counts = np.zeros((3, len(counts0)), dtype=np.int64)
    inspected = np.zeros((3, 99), dtype=bool)
    inspected[1, :30] = True
    incremental_rows(points, inspected, np.array([False, True, False]), np.array([1]), labels0, sums0, counts0, PPC,
                     labels, sums, counts, np.empty((1, 3)))
    assert (labels[[0, 2]] == -1).all() and not counts[[0, 2]].any() and counts[1].sum() == 69


def test_the_sensors_pass_updates_exactly_the_changed_copies_as_the_rows_kernel_does():
    """`incremental_update` (what the sensor calls) finds the copies that started or whose count
    changed, updates those as `incremental_rows` does, leaves the others' rows and the given
    array as they were, and hands back the given array itself when nothing changed."""
    points, masks, started = episodes(100, 8, 30, 3)
    labels0, sums0, counts0 = full_set_clusters(points, PPC, 100)
    e, n, k = 8, len(points), len(counts0)
    state_rows = [np.full((e, n), -1), np.zeros((e, k, 3)), np.zeros((e, k), dtype=np.int64)]
    state_update = [a.copy() for a in state_rows]
    direction, last = np.zeros((e, 3)), np.full(e, -1.0)
    for t in range(30):
        inspected = ~masks[t]
        count = inspected.sum(axis=1).astype(float)
        changed = started[t] | (count != last)
        expected = direction.copy()
        rows = np.flatnonzero(changed)
        out = np.empty((len(rows), 3))
        incremental_rows(points, inspected, started[t], rows, labels0, sums0, counts0, PPC, *state_rows, out)
        expected[rows] = out
        before = direction.copy()
        got = incremental_update(points, inspected, started[t], count, last, labels0, sums0, counts0, PPC,
                                 *state_update, direction)
        assert np.array_equal(got, expected) and np.array_equal(direction, before)
        assert (got is direction) == (not changed.any())
        assert np.array_equal(last, count)
        for a, b in zip(state_rows, state_update):
            assert np.array_equal(a, b)
        direction = got
    assert not changed.any()  # the last steps inspect nothing new: the same array comes back


def test_the_sensor_in_the_env_exact_by_default_and_incremental_as_informative():
    """Same trajectories (the actions are fixed ahead, so both methods see the same uninspected
    sets). The clusters hold about ten points each, so which is largest is a near-tie and the two
    methods often name different ones; what the observation is for is to point at uninspected
    points, and the incremental direction has about as many within 30 degrees as the exact one."""
    import corl_inspect
    from corl_inspect.load import load_experiment

    path = EXPERIMENTS / "quickstart.yaml"
    cluster, = [c for c in load_experiment(path).section("sensors") if c.key == "cluster"]
    assert cluster.params.method == "exact"
    actions = np.random.default_rng(0).uniform(-0.3, 0.3, (150, 16, 3))
    near = {}
    for method in ("exact", "incremental"):
        env = corl_inspect.make_env(load_experiment(path, [f"env.sensors.cluster.method={method}"]), num_envs=16, seed=0)
        env.reset(seed=0)
        counts = []
        for a in actions:
            env.step(a)
            signals = env.pipeline.last_signals
            uninspected = ~signals["camera"]["inspected"]
            points = signals["camera"]["points"][0]
            cosine = signals["cluster"]["direction"] @ (points / np.linalg.norm(points, axis=1, keepdims=True)).T
            within = ((cosine > np.cos(np.radians(30))) & uninspected).sum(axis=1)
            assert (within[uninspected.any(axis=1)] > 0).all()  # never points where nothing is left
            counts.append(within)
        near[method] = np.mean(counts)
    assert near["incremental"] >= 0.8 * near["exact"], near
