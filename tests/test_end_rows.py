"""The pipeline's compiled end-of-step passes against the numpy statements they replace, to the bit."""
import numpy as np
import pytest

from corl_inspect.end_rows import count_step, outcome_rows, summed_terms


@pytest.mark.parametrize("copies", [1, 7, 500])
@pytest.mark.parametrize("rows", [0, 1, 3])
def test_summed_terms_is_numpys_where_then_pythons_sum(copies, rows):
    rng = np.random.default_rng(copies + 10 * rows)
    terms = [rng.normal(0, 1, copies) * 10.0 ** rng.integers(-6, 6, copies) for _ in range(rows)]
    for term in terms:  # signed zeros, where 0 + -0.0 is 0.0
        term[rng.random(copies) < 0.2] = -0.0
    running = rng.random(copies) < 0.8
    want_terms = [np.where(running, term, 0.0) for term in terms]
    want = np.asarray(sum(want_terms) if want_terms else np.zeros(copies), dtype=np.float64)
    table = np.array(terms).reshape(rows, copies)
    got, finite = summed_terms(table, running)
    assert got.dtype == np.float64 and np.array_equal(got.view(np.uint64), want.view(np.uint64))
    for row, want_row in zip(table, want_terms):  # the rows are zeroed in place where not running
        assert np.array_equal(row.view(np.uint64), want_row.view(np.uint64))
    assert finite is True
    if rows and copies > 1:
        for bad in (np.nan, np.inf, -np.inf):
            broken = np.array(terms)
            broken[-1, int(np.flatnonzero(running)[0])] = bad
            assert summed_terms(broken, running)[1] is False
            broken = np.array(terms)  # a copy that does not run pays 0, whatever its term
            broken[0, int(np.flatnonzero(~running)[0])] = bad
            assert summed_terms(broken, running)[1] is True


@pytest.mark.parametrize("copies", [1, 9, 400])
def test_outcome_rows_is_the_first_done_that_fired_in_a_running_copy(copies):
    rng = np.random.default_rng(copies)
    fired = rng.random((4, copies)) < 0.15
    running = rng.random(copies) < 0.8
    truncates = np.array([False, False, True, False, True])  # by code: done 2 and done 4 are time limits
    flags = fired.copy()
    code, ended, terminated, truncated, any_ended = outcome_rows(flags, running, truncates)
    masked = [np.asarray(row, dtype=bool) & running for row in fired]  # the pipeline's numpy statements before
    assert np.array_equal(flags, np.array(masked))  # the rows, in place
    want = np.zeros(copies, dtype=np.int64)
    for i in range(3, -1, -1):
        want[masked[i]] = i + 1
    assert code.dtype == np.int64 and np.array_equal(code, want)
    assert np.array_equal(ended, want > 0) and any_ended is bool((want > 0).any())
    assert np.array_equal(truncated, (want > 0) & truncates[want])
    assert np.array_equal(terminated, (want > 0) & ~truncates[want])
    quiet = outcome_rows(np.ones((4, copies), dtype=bool), np.zeros(copies, dtype=bool), truncates)
    assert not quiet[0].any() and not quiet[1].any() and not quiet[2].any() and quiet[4] is False


OTHER_DTYPE_REWARDS = '''
import numpy as np
from corl_inspect.plugin import Reward


class HalfReward(Reward):
    """float32 terms: kept as float32 by np.where, then added as the sum promotes them."""
    name = "half_reward"

    def compute(self, signals, dones):
        return np.full(self.num_envs, 0.1, dtype=np.float32)


class CountReward(Reward):
    name = "count_reward"

    def compute(self, signals, dones):
        return signals["episode"]["step"] % 3


PLUGINS = (HalfReward, CountReward)
'''


def test_terms_of_other_dtypes_are_summed_as_numpy_sums_them(tmp_path):
    """A term that is not float64 keeps the pipeline's numpy statements (its own dtype in
    np.where, the sum's promotion), so the compiled pass changes nothing for it."""
    from corl_inspect import ExperimentVectorEnv, load_experiment
    from tests.conftest import EXPERIMENTS

    (tmp_path / "other_rewards.py").write_text(OTHER_DTYPE_REWARDS)
    path = tmp_path / "other.yaml"
    path.write_text(f"name: other\nextends: {EXPERIMENTS / 'smoke.yaml'}\nplugins: [other_rewards.py]\n"
                    "env:\n  rewards:\n    half: {plugin: half_reward}\n    count: {plugin: count_reward}\n")
    env = ExperimentVectorEnv(load_experiment(path), num_envs=3, seed=0)
    env.reset(seed=0)
    actions = np.random.default_rng(0).uniform(-1, 1, (60, 3, 3))
    for step, action in enumerate(actions):
        before = env.pipeline.steps.copy()
        started = env.pipeline.needs_reset.copy()
        _, reward, _, _, info = env.step(action)
        terms = info["reward_terms"]
        assert terms["half"].dtype == np.float32 and terms["count"].dtype == np.float64
        running = ~started
        assert np.array_equal(terms["count"], np.where(running, (before + 1) % 3, 0.0))
        want = np.asarray(sum(terms[k] for k in terms if not k.startswith("_")), dtype=np.float64)
        assert np.array_equal(reward.view(np.uint64), want.view(np.uint64))


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_all_finite_is_numpys_isfinite_all(dtype):
    from corl_inspect.end_rows import all_finite

    rng = np.random.default_rng(5)
    values = rng.normal(0, 1e30, (300, 11)).astype(dtype)
    assert all_finite(values) is True and all_finite(values[:1]) is True and all_finite(values[::3, ::2]) is True
    for bad in (np.nan, np.inf, -np.inf):
        for where in ((0, 0), (299, 10), (150, 4)):
            broken = values.copy()
            broken[where] = bad
            assert all_finite(broken) is False and all_finite(broken[where[0]:where[0] + 1]) is False
    assert all_finite(np.zeros(3)) is True and all_finite(np.array([1.0, np.nan])) is False  # not (E, K): numpy's


@pytest.mark.parametrize("copies", [1, 5, 1024])
def test_count_step_is_add_one_then_zero_where_started(copies):
    """The step counters after a step: `steps += 1; steps[started] = 0`, in place (the same
    array: info and signals hand it out)."""
    rng = np.random.default_rng(copies)
    steps = rng.integers(0, 1224, copies)
    started = rng.random(copies) < 0.3
    expected = steps + 1
    expected[started] = 0
    same = steps
    count_step(steps, started)
    assert steps is same and steps.dtype == np.int64 and np.array_equal(steps, expected)
