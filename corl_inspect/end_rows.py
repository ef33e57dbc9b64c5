"""The pipeline's compiled passes over the copies' bookkeeping: the step counters advanced, the
done flags turned into outcome codes and the reward terms summed, each one pass over the copies
in place of a few numpy calls per done or per term (which at E = 1 cost more than the arithmetic). The outputs are allocated by
the callers and filled here: an array a compiled function makes and returns costs more to hand
back than numpy takes to make it."""
from __future__ import annotations

import numpy as np
from numba import njit


def outcome_rows(flags: np.ndarray, running: np.ndarray,
                 truncates: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, bool]:
    """(code (E,) int64, ended, terminated, truncated (E,) bool, whether any copy ended) of the
    done flags `flags` (D, E) bool, one done a row in the experiment's order, each row first
    set to `flag & running` in place (a copy that starts now ends nothing): code is i + 1 for
    the first done i that fired in a copy (0: none), ended where code > 0, truncated where that
    done is a time limit (`truncates` (D + 1,) bool by code, its entry 0 False), terminated
    where it ended otherwise."""
    size = flags.shape[1]
    code, ended = np.empty(size, dtype=np.int64), np.empty(size, dtype=np.bool_)
    terminated, truncated = np.empty(size, dtype=np.bool_), np.empty(size, dtype=np.bool_)
    any_ended = _outcome_rows(flags, np.ascontiguousarray(running, dtype=np.bool_), truncates, code, ended, terminated,
                              truncated)
    return code, ended, terminated, truncated, any_ended


@njit(cache=True, nogil=True)
def _outcome_rows(flags, running, truncates, code, ended, terminated, truncated):  # pragma: no cover - compiled
    dones, size = flags.shape
    any_ended = False
    for e in range(size):
        first = 0
        for d in range(dones):
            fired = flags[d, e] and running[e]
            flags[d, e] = fired
            if fired and first == 0:
                first = d + 1
        code[e] = first
        ended[e] = first > 0
        truncated[e] = first > 0 and truncates[first]
        terminated[e] = first > 0 and not truncates[first]
        any_ended |= first > 0
    return any_ended


def summed_terms(terms: np.ndarray, running: np.ndarray) -> tuple[np.ndarray, bool]:
    """(the (E,) reward, whether it is finite) of `terms` (R, E) float64, one term a row, each
    row first set to 0.0 in place where `running` (E,) bool is False: the rows become
    `np.where(running, term, 0.0)` and the reward their sum in row order from 0, as Python's
    `sum` of those arrays adds them, with `np.isfinite(reward).all()`."""
    reward = np.empty(terms.shape[1])
    return reward, _summed_terms(terms, np.ascontiguousarray(running, dtype=np.bool_), reward)


@njit(cache=True, nogil=True)
def _summed_terms(terms, running, reward):  # pragma: no cover - compiled
    rows, size = terms.shape
    finite = True
    for e in range(size):
        total = 0.0  # sum(): 0 + the first term, then each next one (-0.0 + 0 is 0.0, as there)
        for r in range(rows):
            if not running[e]:
                terms[r, e] = 0.0
            total = total + terms[r, e]
        reward[e] = total
        finite &= np.isfinite(total)
    return finite


def all_finite(values: np.ndarray) -> bool:
    """`np.isfinite(values).all()` for an (E, K) array (the step's float32 observation), in one
    compiled pass without the (E, K) temporary."""
    return _all_finite(values) if values.ndim == 2 else bool(np.isfinite(values).all())


@njit(cache=True, nogil=True)
def _all_finite(values):  # pragma: no cover - compiled
    finite = True
    for e in range(values.shape[0]):
        for k in range(values.shape[1]):
            finite &= np.isfinite(values[e, k])
    return finite


def count_step(steps: np.ndarray, started: np.ndarray) -> None:
    """The episode step counters (E,) int64 after a step, in place: +1, 0 in the copies `started`
    (E,) bool (their new episode's first), as `steps += 1; steps[started] = 0`."""
    _count_step(steps, np.ascontiguousarray(started, dtype=np.bool_))


@njit(cache=True, nogil=True)
def _count_step(steps, started):  # pragma: no cover - compiled
    for e in range(steps.shape[0]):
        steps[e] = 0 if started[e] else steps[e] + 1
