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

from corl_inspect.schema import MetricSpec

# gymnasium's keys in info["episode"] -> the names of those episode columns in tables and files
GYMNASIUM_KEYS = {"r": "return", "l": "length"}
WALL_TIME_KEY = "t"  # wall time: not an episode column (it differs run to run)


class EpisodeAccumulator:
    """Running return, length, wall time and metrics of each copy's current episode."""

    def __init__(self, num_envs: int, metrics: Mapping[str, MetricSpec]) -> None:
        self.metrics = {name: (spec.info, spec.reduce) for name, spec in metrics.items()}
        self.returns = np.zeros(num_envs)
        self.lengths = np.zeros(num_envs, dtype=np.int64)
        self.started_at = np.full(num_envs, time.perf_counter())
        self.values = {name: np.zeros(num_envs) for name in self.metrics}

    def add(self, started: np.ndarray, reward: np.ndarray, info: dict[str, Any]) -> dict[str, np.ndarray]:
        """Fold in one step: `started` copies begin anew from this step's values (`info`: the
        raw info quantities by name; their reward is not counted); the others add theirs.
        Returns the episode so far, per copy."""
        now = time.perf_counter()
        fresh = started.any()  # False on most steps: then every mask below is a no-op, and skipped
        self.returns = self.returns + reward
        self.lengths = self.lengths + 1
        if fresh:
            running = ~started
            self.returns = np.where(started, 0.0, self.returns)
            self.lengths = np.where(started, 0, self.lengths)
            self.started_at = np.where(started, now, self.started_at)
        out = {"r": self.returns, "l": self.lengths, WALL_TIME_KEY: np.round(now - self.started_at, 6)}
        for name, (key, reduce) in self.metrics.items():
            value, acc = np.asarray(info[key], dtype=float), self.values[name]
            if reduce == "last":
                acc = value
            elif reduce in ("sum", "mean"):
                acc = np.where(started, 0.0, acc + value) if fresh else acc + value
            elif reduce == "max":
                acc = np.where(running, np.maximum(acc, value), value) if fresh else np.maximum(acc, value)
            else:
                acc = np.where(running, np.minimum(acc, value), value) if fresh else np.minimum(acc, value)
            self.values[name] = acc
            out[name] = acc / np.maximum(self.lengths, 1) if reduce == "mean" else acc
        return out

    def restart(self, mask: np.ndarray, info: dict[str, Any]) -> dict[str, np.ndarray]:
        """Begin anew in the copies `mask` only, from this step's values; the other copies'
        episodes are left exactly as they are (a same-step restart, `Pipeline.restart`)."""
        now = time.perf_counter()
        self.returns = np.where(mask, 0.0, self.returns)
        self.lengths = np.where(mask, 0, self.lengths)
        self.started_at = np.where(mask, now, self.started_at)
        out = {"r": self.returns, "l": self.lengths, WALL_TIME_KEY: np.round(now - self.started_at, 6)}
        for name, (key, reduce) in self.metrics.items():
            start = 0.0 if reduce in ("sum", "mean") else np.asarray(info[key], dtype=float)
            self.values[name] = np.where(mask, start, self.values[name])
            out[name] = self.values[name] / np.maximum(self.lengths, 1) if reduce == "mean" else self.values[name]
        return out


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
