"""Training curves of a run: per-seed `progress.csv` columns against env steps, and their IQM
with a 95 % stratified-bootstrap interval over seeds (rliable, one bootstrap for all points)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from corl_inspect.run_folder import SeedFolder
from corl_inspect.evaluation.statistics import curve_intervals


@dataclass(frozen=True)
class Curve:
    column: str
    steps: np.ndarray  # (P,) env steps of the IQM points (the seeds' mean at each shared iteration)
    per_seed: dict[int, tuple[np.ndarray, np.ndarray]]  # seed -> (steps, values), every row
    iqm: np.ndarray  # (P,)
    low: np.ndarray
    high: np.ndarray


def seed_series(rows: list[dict[str, str]], column: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(iterations, env steps, values) of the rows where `column` has a value."""
    rows = [r for r in rows if r.get(column, "") != ""]
    return (np.array([int(r["iteration"]) for r in rows], dtype=int), np.array([float(r["env_steps"]) for r in rows]),
            np.array([float(r[column]) for r in rows]))


def curve(progress: dict[int, list[dict[str, str]]], column: str, reps: int = 1000, max_points: int = 60) -> Curve:
    """IQM over seeds at up to `max_points` iterations (evenly spread) that every seed has."""
    series = {seed: seed_series(rows, column) for seed, rows in progress.items()}
    shared = sorted(set.intersection(*(set(it.tolist()) for it, _, _ in series.values()))) if series else []
    if len(shared) > max_points:
        shared = [shared[int(i)] for i in np.linspace(0, len(shared) - 1, max_points).round()]
    if not shared:
        empty = np.array([])
        return Curve(column, empty, {s: (st, v) for s, (_, st, v) in series.items()}, empty, empty, empty)
    values = np.empty((len(series), len(shared)))
    steps = np.empty((len(series), len(shared)))
    for row, (it, st, val) in enumerate(series.values()):
        where = np.searchsorted(it, shared)
        values[row], steps[row] = val[where], st[where]
    iqm, low, high = curve_intervals(values, reps=reps)
    return Curve(column, steps.mean(axis=0), {s: (st, v) for s, (_, st, v) in series.items()}, iqm, low, high)


def progress_of(seeds: list[SeedFolder]) -> dict[int, list[dict[str, str]]]:
    return {s.seed: s.progress() for s in seeds}
