"""The pipeline's compiled passes at the end of a step: the reward terms summed, and the done
flags turned into outcome codes, each one pass over the copies in place of a few numpy calls
per term or per done (which at E = 1 cost more than the arithmetic)."""
from __future__ import annotations

import numpy as np
from numba import njit


def summed_terms(terms: np.ndarray, running: np.ndarray) -> tuple[np.ndarray, bool]:
    """(the (E,) reward, whether it is finite) of `terms` (R, E) float64, one term a row, each
    row first set to 0.0 in place where `running` (E,) bool is False: the rows become
    `np.where(running, term, 0.0)` and the reward their sum in row order from 0, as Python's
    `sum` of those arrays adds them, with `np.isfinite(reward).all()`."""
    return _summed_terms(terms, np.ascontiguousarray(running, dtype=np.bool_))


@njit(cache=True, nogil=True)
def _summed_terms(terms, running):  # pragma: no cover - compiled
    rows, size = terms.shape
    reward = np.empty(size)
    finite = True
    for e in range(size):
        total = 0.0  # sum(): 0 + the first term, then each next one (-0.0 + 0 is 0.0, as there)
        for r in range(rows):
            if not running[e]:
                terms[r, e] = 0.0
            total = total + terms[r, e]
        reward[e] = total
        finite &= np.isfinite(total)
    return reward, finite


def outcome_rows(flags: np.ndarray, truncates: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                                                   bool]:
    """(code (E,) int64, ended, terminated, truncated (E,) bool, whether any copy ended) of the
    done flags `flags` (D, E) bool, one done a row in the experiment's order: code is i + 1 for
    the first done i that fired in a copy (0: none), ended where code > 0, truncated where that
    done is a time limit (`truncates` (D + 1,) bool by code, its entry 0 False), terminated
    where it ended otherwise."""
    return _outcome_rows(flags, truncates)


@njit(cache=True, nogil=True)
def _outcome_rows(flags, truncates):  # pragma: no cover - compiled
    dones, size = flags.shape
    code = np.zeros(size, dtype=np.int64)
    ended_rows = np.zeros(size, dtype=np.bool_)
    terminated = np.zeros(size, dtype=np.bool_)
    truncated = np.zeros(size, dtype=np.bool_)
    ended = False
    for e in range(size):
        for d in range(dones):
            if flags[d, e]:
                code[e] = d + 1
                ended_rows[e] = True
                truncated[e] = truncates[d + 1]
                terminated[e] = not truncates[d + 1]
                ended = True
                break
    return code, ended_rows, terminated, truncated, ended
