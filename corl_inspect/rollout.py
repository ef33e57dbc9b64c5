"""Run a policy on the vector env and collect finished episodes."""
from __future__ import annotations

import dataclasses
from collections import Counter
from typing import Any, Callable

import numpy as np

from corl_inspect.episodes import finished_episodes
from corl_inspect.experiment import Experiment
from corl_inspect.vector_env import ExperimentVectorEnv

Policy = Callable[[np.ndarray], np.ndarray]  # observations (E, d) -> actions (E, k)


def random_policy(action_space, seed: int) -> Policy:
    rng = np.random.default_rng(seed)
    return lambda obs: rng.uniform(action_space.low, action_space.high, (len(obs), *action_space.shape))


def rollout(experiment: Experiment, episodes: int, num_envs: int, seed: int,
            policy: Policy | None = None, max_steps: int = 10_000_000) -> list[dict[str, Any]]:
    """The first `episodes` episodes to finish (outcome, return, length, metrics), copies
    restarting as they end."""
    env = ExperimentVectorEnv(experiment, num_envs=num_envs, seed=seed)
    policy = policy or random_policy(env.single_action_space, seed)
    obs, _ = env.reset(seed=seed)
    done: list[dict[str, Any]] = []
    for _ in range(max_steps):
        obs, _, terminated, truncated, info = env.step(policy(obs))
        done += finished_episodes(info, terminated | truncated)
        if len(done) >= episodes:
            break
    return done[:episodes]


def first_episodes(experiment: Experiment, episodes: int, seed: int, policy: Policy,
                   options: dict[str, Any] | None = None) -> list[dict[str, Any]]:
    """Exactly one episode in each of `episodes` copies, from the initial conditions that
    `seed` (and `options`) give: the same set of starts every call. Ordered by copy."""
    env = ExperimentVectorEnv(experiment, num_envs=episodes, seed=seed)
    obs, info = env.reset(seed=seed, options=options)
    starts = start_columns(info)
    pending = np.ones(episodes, dtype=bool)
    rows: list[dict[str, Any]] = []
    while pending.any():
        obs, _, terminated, truncated, info = env.step(policy(obs))
        ended = (terminated | truncated) & pending
        rows += finished_episodes(info, ended)
        pending &= ~ended
    for row in rows:
        row.update({key: float(values[row["copy"]]) for key, values in starts.items()})
    return sorted(rows, key=lambda r: r["copy"])


def start_columns(info: dict[str, Any]) -> dict[str, np.ndarray]:
    """The raw info quantities at reset as per-copy columns: `start_<key>` for a scalar,
    `start_<key>_<i>` for each element of a vector (e.g. start_position_0)."""
    columns: dict[str, np.ndarray] = {}
    for key, value in info.items():
        if key.startswith("_") or isinstance(value, dict) or key in ("outcome", "episode_step"):
            continue
        value = np.asarray(value)
        if value.dtype.kind not in "fiub":
            continue
        if value.ndim == 1:
            columns[f"start_{key}"] = value
        elif value.ndim == 2:
            for i in range(value.shape[1]):
                columns[f"start_{key}_{i}"] = value[:, i]
    return columns


def summary(episodes: list[dict[str, Any]]) -> str:
    """A few lines: outcome counts and the mean and range of every numeric column."""
    lines = [f"{len(episodes)} episodes: " + ", ".join(f"{k} {v}" for k, v in sorted(Counter(e["outcome"] for e in episodes).items()))]
    keys = [k for k in episodes[0] if k not in ("copy", "outcome")] if episodes else []
    width = max(map(len, keys), default=0)
    for key in keys:
        values = np.array([e[key] for e in episodes], dtype=float)
        lines.append(f"  {key:<{width}} mean {values.mean():12.4g}   min {values.min():12.4g}   max {values.max():12.4g}")
    return "\n".join(lines)


def checked_steps(experiment: Experiment, steps: int = 30, num_envs: int = 2, seed: int = 0) -> int:
    """A short random rollout with every plugin output checked at every step (`env.check_outputs:
    always`), copies restarting as they end, with the teacher of `algorithm.imitation` where one
    is set (so that its checks and its actuators' `action_for` run here, as in training): what
    `corl-inspect check` runs after reading the file. Returns the number of steps; a bad output
    raises `PluginOutputError` naming the plugin."""
    env = ExperimentVectorEnv(dataclasses.replace(experiment, check_outputs="always"), num_envs=num_envs, seed=seed,
                              teacher=experiment.teacher)
    policy = random_policy(env.single_action_space, seed)
    obs, _ = env.reset(seed=seed)
    for _ in range(steps):
        obs, *_ = env.step(policy(obs))
    return steps
