"""Per-episode metrics, accumulated batched inside the environment.

The experiment's `metrics:` section says which info key each metric reads and how an episode
reduces it (last, sum, mean, max, min); every reward term is summed as well (metric
`reward_<key>`). On the step an episode ends, `info["episode"]` holds what gymnasium's
`RecordEpisodeStatistics` writes there (`r`: return, `l`: length in steps, `t`: wall time in s
since the episode began) and, beside it, the metrics by name, masked (gymnasium's vector layout)
to the copies that ended.
"""
from __future__ import annotations

import time
from typing import Any, Mapping

import numpy as np
from numba import njit

from corl_inspect.schema import REDUCES, MetricSpec

# gymnasium's keys in info["episode"] -> the names of those episode columns in tables and files
GYMNASIUM_KEYS = {"r": "return", "l": "length"}
WALL_TIME_KEY = "t"  # wall time: not an episode column (it differs run to run)


class EpisodeAccumulator:
    """Running return, length, wall time and metrics of each copy's current episode.

    The metrics sit in one (metrics, E) float64 array, rows grouped by how they reduce (in
    `REDUCES`' order), so a step folds every metric in with a few whole-array operations (the
    same arithmetic, element by element, as one metric at a time); the episode's values are
    built only on the steps an episode ends (`finished`)."""

    def __init__(self, num_envs: int, metrics: Mapping[str, MetricSpec]) -> None:
        self.names = list(metrics)  # the columns' order in info["episode"]: the experiment's
        rows = sorted(self.names, key=lambda name: REDUCES.index(metrics[name].reduce))  # grouped by reduce
        self._row = {name: rows.index(name) for name in self.names}
        self._keys = [metrics[name].info for name in rows]
        counts = [sum(metrics[name].reduce == r for name in rows) for r in REDUCES]
        edges = np.cumsum([0, *counts])
        groups = {r: slice(int(edges[i]), int(edges[i + 1])) for i, r in enumerate(REDUCES)}
        summed = slice(groups["sum"].start, groups["mean"].stop)  # sum and mean: both add
        self._summed = summed if summed.stop > summed.start else None
        self._groups = {r: group for r, group in groups.items() if group.stop > group.start}  # those with rows
        self.returns = np.zeros(num_envs)
        self.lengths = np.zeros(num_envs, dtype=np.int64)
        self.started_at = np.full(num_envs, time.perf_counter())
        self.values = np.zeros((len(rows), num_envs))
        self._now = time.perf_counter()

    def _stacked(self, info: dict[str, Any]) -> np.ndarray:
        """This step's value of every metric, (metrics, E) float64, rows in `values`' order."""
        value = np.empty_like(self.values)
        for row, key in enumerate(self._keys):
            value[row] = info[key]  # as np.asarray(info[key], dtype=float), without the temporary
        return value

    def add(self, started: np.ndarray, reward: np.ndarray, info: dict[str, Any]) -> None:
        """Fold in one step: `started` copies begin anew from this step's values (`info`: the
        raw info quantities by name; their reward is not counted); the others add theirs."""
        self._now = time.perf_counter()
        value, acc, g = self._stacked(info), self.values, self._groups
        last, summed = g.get("last", slice(0, 0)), self._summed or slice(0, 0)
        # returns, lengths, last and summed rows, and the starts, in place in one compiled pass
        _fold_rows(np.ascontiguousarray(started, dtype=np.bool_), self._now, np.ascontiguousarray(reward, dtype=np.float64),
                   value, self.returns, self.lengths, self.started_at, acc, last.start, last.stop, summed.start,
                   summed.stop)
        # numpy's own max and min (their signed zeros and NaN as numpy has them); a start's rows
        # already hold this step's value, which max and min leave as it is
        if "max" in g:
            np.maximum(acc[g["max"]], value[g["max"]], out=acc[g["max"]])
        if "min" in g:
            np.minimum(acc[g["min"]], value[g["min"]], out=acc[g["min"]])

    def restart(self, mask: np.ndarray, info: dict[str, Any]) -> None:
        """Begin anew in the copies `mask` only, from this step's values; the other copies'
        episodes are left exactly as they are (a same-step restart, `Pipeline.restart`)."""
        self._now = time.perf_counter()
        self._begin(mask, self._stacked(info))

    def _begin(self, mask: np.ndarray, value: np.ndarray) -> None:
        """The copies `mask` start anew: return, length 0, the start time now, sums at 0 and the
        other metrics at this step's `value` (metrics, E); in place, one compiled pass."""
        summed = self._summed or slice(0, 0)
        _begin_rows(np.ascontiguousarray(mask, dtype=np.bool_), self._now, self.returns, self.lengths,
                    self.started_at, self.values, value, summed.start, summed.stop)

    def finished(self, ended: np.ndarray) -> dict[str, np.ndarray]:
        """`info["episode"]` for the copies `ended`: `r`, `l`, `t` and the metrics, each (E,)
        with 0 for the other copies, then each one's `_` mask (gymnasium's vector layout)."""
        mean = self._groups.get("mean", slice(0, 0))
        metrics, returns, lengths, wall = _finished_rows(np.ascontiguousarray(ended, dtype=np.bool_), self.values,
                                                         self.returns, self.lengths, mean.start, mean.stop, self._now,
                                                         self.started_at)
        out = {"r": returns, "l": lengths, WALL_TIME_KEY: wall}
        out |= {name: metrics[self._row[name]] for name in self.names}
        return out | {"_" + k: ended for k in out}


@njit(cache=True, nogil=True)
def _fold_rows(started, now, reward, value, returns, lengths, started_at, values, last_start, last_stop, summed_start,
               summed_stop):  # pragma: no cover - compiled
    """`EpisodeAccumulator.add` but max and min, in place: a copy that starts begins anew
    (`_begin_copy`: return and length 0, start time `now`, summed rows 0, the others this step's
    `value`); every other copy adds its reward and a step, takes `value` in the last rows
    [last_start, last_stop) and adds it in the summed rows [summed_start, summed_stop)."""
    size = started.shape[0]
    for e in range(size):
        if started[e]:
            _begin_copy(e, now, returns, lengths, started_at, values, value, summed_start, summed_stop)
        else:
            returns[e] = returns[e] + reward[e]
            lengths[e] = lengths[e] + 1
    # the metric rows one at a time, along the copies (contiguous: vector instructions); a copy
    # that started already holds what `_begin_copy` gave it, which these statements give again
    for m in range(last_start, last_stop):
        for e in range(size):
            values[m, e] = value[m, e]
    for m in range(summed_start, summed_stop):
        for e in range(size):
            values[m, e] = 0.0 if started[e] else values[m, e] + value[m, e]


@njit(cache=True, nogil=True)
def _begin_rows(mask, now, returns, lengths, started_at, values, value, summed_start, summed_stop):  # pragma: no cover
    """`EpisodeAccumulator._begin` in place: `_begin_copy` for each copy e in `mask`."""
    for e in range(mask.shape[0]):
        if mask[e]:
            _begin_copy(e, now, returns, lengths, started_at, values, value, summed_start, summed_stop)


@njit(cache=True, nogil=True, inline="always")
def _begin_copy(e, now, returns, lengths, started_at, values, value, summed_start, summed_stop):  # pragma: no cover
    """Copy e begins anew: returns[e] = 0, lengths[e] = 0, started_at[e] = now, values[:, e] =
    value[:, e], then 0 in the summed rows [summed_start, summed_stop)."""
    returns[e] = 0.0
    lengths[e] = 0
    started_at[e] = now
    for m in range(values.shape[0]):
        values[m, e] = 0.0 if summed_start <= m < summed_stop else value[m, e]


@njit(cache=True, nogil=True)
def _finished_rows(ended, values, returns, lengths, mean_start, mean_stop, now, started_at):  # pragma: no cover
    """The ended copies' metrics (metrics, E), returns, lengths and wall times since
    `started_at` (E,), 0 for the others; the mean rows [mean_start, mean_stop) divided by
    max(length, 1); the wall time rounded to 1e-6 s as numpy's round(x, 6) does (x * 1e6, rint,
    / 1e6)."""
    size = ended.shape[0]
    metrics = np.zeros(values.shape)
    out_returns, out_lengths, wall = np.zeros(size), np.zeros(size, dtype=np.int64), np.zeros(size)
    for e in range(size):
        if ended[e]:
            out_returns[e], out_lengths[e] = returns[e], lengths[e]
            wall[e] = np.rint((now - started_at[e]) * 1e6) / 1e6
            for m in range(values.shape[0]):
                metrics[m, e] = values[m, e] / max(lengths[e], 1) if mean_start <= m < mean_stop else values[m, e]
    return metrics, out_returns, out_lengths, wall


def episode_columns(episode: Mapping[str, Any]) -> dict[str, Any]:
    """An `info["episode"]` entry (one copy's values, masks dropped) by its column names:
    `r` and `l` as return and length, the wall time left out, the metrics as they are."""
    return {GYMNASIUM_KEYS.get(k, k): v for k, v in episode.items() if k != WALL_TIME_KEY and not k.startswith("_")}


def finished_episodes(info: dict[str, Any], ended: np.ndarray) -> list[dict[str, Any]]:
    """The episodes that ended this step, as plain dicts (copy, outcome, return, length, metrics)."""
    if not ended.any():
        return []
    episode = info["episode"]
    rows = []
    for i in np.flatnonzero(ended):
        row: dict[str, Any] = {"copy": int(i), "outcome": str(info["outcome"][i])}
        row.update(episode_columns({name: value[i].item() for name, value in episode.items()}))
        rows.append(row)
    return rows
