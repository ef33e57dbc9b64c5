"""The batched episode bookkeeping against a plain per-copy, per-step statement of its rules."""
from __future__ import annotations

import numpy as np
import pytest

from corl_inspect.episodes import WALL_TIME_KEY, EpisodeAccumulator
from corl_inspect.schema import MetricSpec

REDUCERS = {"sum": sum, "mean": lambda xs: sum(xs) / len(xs), "max": max, "min": min, "last": lambda xs: xs[-1]}
# every reduce, two of one kind, and listed out of their group order (the columns keep this order)
METRICS = {"peak": "max", "total": "sum", "final": "last", "low": "min", "average": "mean", "total2": "sum",
           "count": "last"}


class Reference:
    """One copy's episode as lists of its steps' values (the first step's reward not counted)."""

    def __init__(self) -> None:
        self.rewards, self.seen = [], {name: [] for name in METRICS}

    def step(self, reward: float, values: dict[str, float], first: bool) -> None:
        if first:
            self.rewards, self.seen = [], {name: [] for name in METRICS}
        else:
            self.rewards.append(reward)
        for name, value in values.items():
            self.seen[name].append(value)

    def episode(self) -> dict[str, float]:
        # a start counts its step's value for last, max, min and mean's length, but adds 0 to sums
        out = {"r": float(sum(self.rewards)), "l": len(self.rewards)}
        for name, reduce in METRICS.items():
            xs = self.seen[name]
            if reduce in ("sum", "mean"):
                total = sum(xs[1:], 0.0)
                out[name] = total if reduce == "sum" else total / max(len(xs) - 1, 1)
            else:
                out[name] = REDUCERS[reduce](xs)
        return out


def specs() -> dict[str, MetricSpec]:
    return {name: MetricSpec(info=f"q_{name}", reduce=reduce) for name, reduce in METRICS.items()}


@pytest.mark.parametrize("num_envs", [1, 7])
def test_every_reduce_matches_a_per_copy_reference_through_starts_and_restarts(num_envs):
    rng = np.random.default_rng(4)
    acc, refs = EpisodeAccumulator(num_envs, specs()), [Reference() for _ in range(num_envs)]
    started = np.ones(num_envs, dtype=bool)
    for step in range(300):
        values = {f"q_{name}": rng.normal(size=num_envs) for name in METRICS}
        values["q_count"] = rng.integers(0, 50, num_envs)  # an integer quantity, read as float
        reward = rng.normal(size=num_envs)
        same_step = step % 17 == 5  # now and then a same-step restart of some copies, as SB3's wrapper does
        if same_step:
            mask = rng.random(num_envs) < 0.5
            mask[0] = True
            acc.restart(mask, values)
            for i in np.flatnonzero(mask):
                refs[i].step(0.0, {n: float(values[f"q_{n}"][i]) for n in METRICS}, first=True)
            started = np.zeros(num_envs, dtype=bool)
            continue
        acc.add(started, reward, values)
        for i in range(num_envs):
            refs[i].step(float(reward[i]), {n: float(values[f"q_{n}"][i]) for n in METRICS}, first=bool(started[i]))
        ended = rng.random(num_envs) < 0.1
        if ended.any():
            episode = acc.finished(ended)
            assert list(episode)[:3] == ["r", "l", WALL_TIME_KEY]
            assert list(episode)[3:3 + len(METRICS)] == list(METRICS)  # the experiment's order
            for key in list(episode)[:3 + len(METRICS)]:
                assert episode["_" + key] is ended
            assert episode["l"].dtype == np.int64 and episode["r"].dtype == np.float64
            for i in range(num_envs):
                want = refs[i].episode() if ended[i] else {k: 0 for k in ("r", "l", *METRICS)}
                for key, value in want.items():
                    assert episode[key][i] == pytest.approx(value, rel=1e-12, abs=1e-12), (step, i, key)
                assert episode[WALL_TIME_KEY][i] >= 0 if ended[i] else episode[WALL_TIME_KEY][i] == 0
        started = ended


def test_no_metrics_still_counts_return_and_length():
    acc = EpisodeAccumulator(3, {})
    acc.add(np.ones(3, dtype=bool), np.ones(3), {})
    acc.add(np.zeros(3, dtype=bool), np.array([1.0, 2.0, 3.0]), {})
    episode = acc.finished(np.array([True, False, True]))
    assert episode["r"].tolist() == [1.0, 0.0, 3.0] and episode["l"].tolist() == [1, 0, 1]


def test_the_wall_time_is_numpys_round_to_a_microsecond_and_zero_for_the_others():
    """`t`: numpy's round(now - start, 6) for the copies that ended (ties at half a microsecond,
    long and short episodes), 0 for the rest."""
    rng = np.random.default_rng(5)
    size = 4000
    acc = EpisodeAccumulator(size, {"count": MetricSpec(info="count", reduce="last")})
    elapsed = np.concatenate([rng.uniform(0, 5, size - 6), [0.0, 2.5e-6, 3.5e-6, 1.0000005, 86400.123456789, 1e-9]])
    acc._now = 1.7e9 + 0.25
    acc.started_at = acc._now - elapsed
    ended = rng.random(size) < 0.7
    ended[-6:] = True
    wall = acc.finished(ended)[WALL_TIME_KEY]
    want = np.where(ended, np.round(acc._now - acc.started_at, 6), 0.0)
    assert np.array_equal(wall.view(np.uint64), want.view(np.uint64))
