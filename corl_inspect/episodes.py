"""Per-episode metrics, accumulated batched inside the environment.

The experiment's `metrics:` section says which info key each metric reads and how an episode
reduces it (last, sum, mean, max, min). On the step an episode ends, `info["episode"]` holds
its return, length and metrics, masked (gymnasium's vector layout) to the copies that ended.
"""
from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from corl_inspect.schema import MetricSpec


class EpisodeAccumulator:
    """Running return, length and metrics of each copy's current episode."""

    def __init__(self, num_envs: int, metrics: Mapping[str, MetricSpec]) -> None:
        self.metrics = {name: (spec.info, spec.reduce) for name, spec in metrics.items()}
        self.returns = np.zeros(num_envs)
        self.lengths = np.zeros(num_envs, dtype=np.int64)
        self.values = {name: np.zeros(num_envs) for name in self.metrics}

    def add(self, started: np.ndarray, reward: np.ndarray, info: dict[str, Any]) -> dict[str, np.ndarray]:
        """Fold in one step: `started` copies begin anew from this step's values (`info`: the
        raw info quantities by name; their reward is not counted); the others add theirs.
        Returns the episode so far, per copy."""
        running = ~started
        self.returns = np.where(started, 0.0, self.returns + reward)
        self.lengths = np.where(started, 0, self.lengths + 1)
        out = {"return": self.returns, "length": self.lengths}
        for name, (key, reduce) in self.metrics.items():
            value, acc = np.asarray(info[key], dtype=float), self.values[name]
            if reduce == "last":
                acc = value
            elif reduce in ("sum", "mean"):
                acc = np.where(started, 0.0, acc + value)
            elif reduce == "max":
                acc = np.where(running, np.maximum(acc, value), value)
            else:
                acc = np.where(running, np.minimum(acc, value), value)
            self.values[name] = acc
            out[name] = acc / np.maximum(self.lengths, 1) if reduce == "mean" else acc
        return out


def finished_episodes(info: dict[str, Any], ended: np.ndarray) -> list[dict[str, Any]]:
    """The episodes that ended this step, as plain dicts (copy, outcome, return, length, metrics)."""
    episode = info["episode"]
    names = [k for k in episode if not k.startswith("_")]
    rows = []
    for i in np.flatnonzero(ended):
        row: dict[str, Any] = {"copy": int(i), "outcome": str(info["outcome"][i])}
        row.update({name: episode[name][i].item() for name in names})
        rows.append(row)
    return rows
