"""The pipeline's compiled pass over the actions against its numpy statements, to the bit."""
import numpy as np
import pytest

from corl_inspect.action_rows import zeroed_where_started


@pytest.mark.parametrize("layout", ["contiguous", "strided", "one copy"])
def test_zeroed_where_started_is_numpys_where_and_isfinite(layout):
    rng = np.random.default_rng(4)
    actions = rng.uniform(-2, 2, (500, 6))
    actions[rng.random(actions.shape) < 0.05] = -0.0
    started = rng.random(500) < 0.1
    if layout == "strided":
        actions = actions[::2, ::2]
        started = started[::2]
    elif layout == "one copy":
        actions, started = actions[:1], np.array([False])
    before = actions.copy()
    got, finite = zeroed_where_started(actions, started)
    assert np.array_equal(actions.view(np.uint64), before.view(np.uint64))  # the input is not written
    want = np.where(started[:, None], 0.0, actions)
    assert got.dtype == np.float64 and np.array_equal(got.view(np.uint64), want.view(np.uint64))
    assert finite and got is not actions
    for bad in (np.nan, np.inf, -np.inf):  # anywhere, a started copy's row too
        for row in (int(np.flatnonzero(~started)[0]), *np.flatnonzero(started)[:1].tolist()):
            broken = np.array(actions)
            broken[row, -1] = bad
            assert zeroed_where_started(broken, started)[1] is False
