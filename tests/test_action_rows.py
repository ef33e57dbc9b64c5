"""The pipeline's compiled pass over the actions against its numpy statements, to the bit."""
import numpy as np
import pytest

from corl_inspect.action_rows import zeroed_where_started


@pytest.mark.parametrize("dtype", [np.float64, np.float32, np.int64])
@pytest.mark.parametrize("layout", ["contiguous", "strided", "one copy"])
def test_zeroed_where_started_is_numpys_where_and_isfinite(layout, dtype):
    rng = np.random.default_rng(4)
    actions = (rng.uniform(-2, 2, (500, 6)) * (3 if dtype == np.int64 else 1)).astype(dtype)
    actions[rng.random(actions.shape) < 0.05] = -0.0
    started = rng.random(500) < 0.1
    if layout == "strided":
        actions = actions[::2, ::2]
        started = started[::2]
    elif layout == "one copy":
        actions, started = actions[:1], np.array([False])
    before = actions.copy()
    got, finite = zeroed_where_started(actions, started)
    assert actions.tobytes() == before.tobytes()  # the input is not written
    want = np.where(started[:, None], 0.0, actions.astype(np.float64))  # the pipeline's asarray, then where
    assert got.dtype == np.float64 and np.array_equal(got.view(np.uint64), want.view(np.uint64))
    assert finite and got is not actions
    if dtype == np.int64:
        return
    for bad in (np.nan, np.inf, -np.inf):  # anywhere, a started copy's row too
        for row in (int(np.flatnonzero(~started)[0]), *np.flatnonzero(started)[:1].tolist()):
            broken = np.array(actions)
            broken[row, -1] = bad
            assert zeroed_where_started(broken, started)[1] is False
