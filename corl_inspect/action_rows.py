"""The pipeline's first pass over the actions, compiled: the copies that restart take zeros
(gymnasium's NEXT_STEP autoreset ignores their action), and whether every action is finite."""
from __future__ import annotations

import numpy as np
from numba import njit


PASSED_DTYPES = (np.dtype(np.float64), np.dtype(np.float32))  # the dtypes the compiled pass takes as they are


def zeroed_where_started(actions: np.ndarray, started: np.ndarray) -> tuple[np.ndarray, bool]:
    """(a new (E, A) float64 array: `actions` with the rows `started` (E,) bool at 0.0, whether
    every value of `actions` is finite, started rows included): `np.where(started[:, None],
    0.0, actions)` and `np.isfinite(actions).all()` in one pass. float32 actions are widened
    in the pass (exactly, as `astype(float64)` widens them); other types go through numpy first."""
    if type(actions) is not np.ndarray or actions.dtype not in PASSED_DTYPES:
        actions = np.asarray(actions, dtype=np.float64)
    out = np.empty(actions.shape)  # made here: a compiled function's new array costs more to hand back
    return out, _zeroed_where_started(actions, np.ascontiguousarray(started, dtype=np.bool_), out)


@njit(cache=True, nogil=True)
def _zeroed_where_started(actions, started, out):  # pragma: no cover - compiled
    finite = True
    for e in range(actions.shape[0]):
        for j in range(actions.shape[1]):
            value = actions[e, j]
            finite &= np.isfinite(value)
            out[e, j] = 0.0 if started[e] else value
    return finite
