"""The pipeline's first pass over the actions, compiled: the copies that restart take zeros
(gymnasium's NEXT_STEP autoreset ignores their action), and whether every action is finite."""
from __future__ import annotations

import numpy as np
from numba import njit


def zeroed_where_started(actions: np.ndarray, started: np.ndarray) -> tuple[np.ndarray, bool]:
    """(a new (E, A) float64 array: `actions` with the rows `started` (E,) bool at 0.0, whether
    every value of `actions` is finite, started rows included): `np.where(started[:, None],
    0.0, actions)` and `np.isfinite(actions).all()` in one pass."""
    return _zeroed_where_started(actions, np.ascontiguousarray(started, dtype=np.bool_))


@njit(cache=True, nogil=True)
def _zeroed_where_started(actions, started):  # pragma: no cover - compiled
    out = np.empty(actions.shape)
    finite = True
    for e in range(actions.shape[0]):
        for j in range(actions.shape[1]):
            value = actions[e, j]
            finite &= np.isfinite(value)
            out[e, j] = 0.0 if started[e] else value
    return out, finite
