"""IQM and its confidence interval against independent computations."""
import numpy as np
import pytest
from scipy import stats

from corl_inspect.evaluation.statistics import iqm, iqm_interval


def test_iqm_by_hand():
    # 8 scores: the middle 50 % are the 3rd to 6th smallest: (3 + 4 + 5 + 6) / 4
    assert iqm(np.array([[1, 2, 3, 4], [5, 6, 7, 100]])) == pytest.approx(4.5)


def test_iqm_is_the_25_percent_trimmed_mean():
    rng = np.random.default_rng(0)
    scores = rng.normal(size=(10, 100))
    assert iqm(scores) == pytest.approx(stats.trim_mean(scores.ravel(), 0.25), rel=1e-12)


def _stratified_bootstrap(scores, reps, rng):
    """Independent implementation: resample seeds (rows) within each episode (column)."""
    n, m = scores.shape
    out = np.empty(reps)
    for r in range(reps):
        rows = rng.integers(0, n, size=(n, m))
        out[r] = stats.trim_mean(np.take_along_axis(scores, rows, axis=0).ravel(), 0.25)
    return np.percentile(out, [2.5, 97.5])


def test_interval_matches_an_independent_stratified_bootstrap():
    rng = np.random.default_rng(1)
    scores = rng.gamma(2.0, 1.0, size=(8, 30)) + rng.normal(size=(8, 1))  # seeds differ
    estimate = iqm_interval(scores, reps=4000, seed=3)
    low, high = _stratified_bootstrap(scores, 4000, np.random.default_rng(9))
    width = high - low
    assert estimate.low == pytest.approx(low, abs=0.08 * width) and estimate.high == pytest.approx(high, abs=0.08 * width)
    assert estimate.low < estimate.value < estimate.high


def test_interval_covers_the_truth_about_95_percent_of_the_time():
    rng = np.random.default_rng(2)
    true_iqm = stats.trim_mean(rng.normal(size=2_000_000), 0.25)  # about 0 for a symmetric law
    hits = 0
    for trial in range(60):
        scores = rng.normal(size=(10, 20))
        e = iqm_interval(scores, reps=600, seed=trial)
        hits += e.low <= true_iqm <= e.high
    assert 0.85 <= hits / 60 <= 1.0


def test_same_seed_same_interval_and_constant_scores():
    scores = np.random.default_rng(4).normal(size=(5, 10))
    assert iqm_interval(scores, reps=500, seed=7) == iqm_interval(scores, reps=500, seed=7)
    flat = iqm_interval(np.full((4, 6), 2.5), reps=200)
    assert (flat.value, flat.low, flat.high) == (2.5, 2.5, 2.5)


def test_curve_intervals_agree_with_pointwise_rliable_iqm():
    from corl_inspect.evaluation.statistics import curve_intervals, iqm_interval

    values = np.random.default_rng(5).normal(size=(7, 4)).cumsum(axis=1)
    point, low, high = curve_intervals(values, reps=400)
    for p in range(4):
        alone = iqm_interval(values[:, p:p + 1], reps=400)
        assert point[p] == pytest.approx(alone.value)
        assert low[p] <= point[p] <= high[p]


@pytest.mark.parametrize("shape, kind", [((10, 100), "normal"), ((2, 100), "normal"), ((4, 37), "gamma"),
                                         ((3, 1), "normal"), ((10, 100), "integers"), ((6, 50), "constant seed")])
def test_the_vectorised_bootstrap_gives_rliables_numbers_to_the_last_bit(shape, kind):
    """The library's own computation (one Python call per resample) is the reference: the same
    point, low and high exactly, including ties (integer scores) and a seed of constant scores;
    and numpy's global generator is left as it was."""
    from rliable import library as rly
    from rliable import metrics

    rng = np.random.default_rng(len(kind) + shape[1])
    scores = {"normal": lambda: rng.normal(size=shape) * 5 + 10, "gamma": lambda: rng.gamma(2.0, 1.0, size=shape),
              "integers": lambda: rng.integers(0, 5, shape).astype(float),
              "constant seed": lambda: np.vstack([np.full((1, shape[1]), 3.0),
                                                  rng.normal(size=(shape[0] - 1, shape[1]))])}[kind]()
    np.random.seed(123)
    state = np.random.get_state()[1].copy()
    got = iqm_interval(scores, reps=3000, seed=11, chunk=700)  # a chunk that does not divide the reps
    assert (np.random.get_state()[1] == state).all()
    np.random.seed(11)
    point, interval = rly.get_interval_estimates({"s": scores}, lambda x: np.array([metrics.aggregate_iqm(x)]),
                                                 reps=3000, confidence_interval_size=0.95)
    assert (got.value, got.low, got.high) == (point["s"][0], interval["s"][0, 0], interval["s"][1, 0])
