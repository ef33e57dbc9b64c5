"""Per-episode metrics over a vector env, batched: the experiment's `metrics:` section says
which info key each metric reads and how an episode reduces it (last, sum, mean, max, min)."""
from __future__ import annotations

from typing import Any, Mapping

import numpy as np

REDUCTIONS = ("last", "sum", "mean", "max", "min")


class EpisodeTracker:
    """Accumulates return, length and metrics per copy; `update` returns the episodes that ended.

    Works with NEXT_STEP autoreset: a step whose `episode_step` is 0 is a copy's reset, which
    starts a new episode instead of adding to the old one.
    """

    def __init__(self, num_envs: int, metrics: Mapping[str, tuple[str, str]]) -> None:
        self.num_envs, self.metrics = num_envs, dict(metrics)
        self.returns = np.zeros(num_envs)
        self.lengths = np.zeros(num_envs, dtype=np.int64)
        self.values = {name: np.zeros(num_envs) for name in self.metrics}

    def _value(self, info: dict[str, Any], key: str) -> np.ndarray:
        return np.asarray(info[key], dtype=float).reshape(self.num_envs)

    def start(self, info: dict[str, Any], mask: np.ndarray | None = None) -> None:
        mask = np.ones(self.num_envs, dtype=bool) if mask is None else mask
        self.returns[mask] = 0.0
        self.lengths[mask] = 0
        for name, (key, reduce) in self.metrics.items():
            first = self._value(info, key)
            self.values[name][mask] = first[mask] if reduce in ("last", "max", "min") else 0.0

    def update(self, reward, terminated, truncated, info: dict[str, Any]) -> list[dict[str, Any]]:
        restarted = np.asarray(info["episode_step"]) == 0
        if restarted.any():
            self.start(info, restarted)
        live = ~restarted
        self.returns[live] += np.asarray(reward)[live]
        self.lengths[live] += 1
        for name, (key, reduce) in self.metrics.items():
            v, acc = self._value(info, key), self.values[name]
            if reduce == "last":
                acc[live] = v[live]
            elif reduce in ("sum", "mean"):
                acc[live] += v[live]
            elif reduce == "max":
                acc[live] = np.maximum(acc, v)[live]
            else:
                acc[live] = np.minimum(acc, v)[live]
        ended = np.flatnonzero(live & (np.asarray(terminated) | np.asarray(truncated)))
        return [self._episode(i, info) for i in ended]

    def _episode(self, i: int, info: dict[str, Any]) -> dict[str, Any]:
        row: dict[str, Any] = {"copy": int(i), "outcome": str(info["outcome"][i]),
                               "length": int(self.lengths[i]), "return": float(self.returns[i])}
        for name, (_, reduce) in self.metrics.items():
            value = self.values[name][i]
            row[name] = float(value / max(self.lengths[i], 1) if reduce == "mean" else value)
        return row
