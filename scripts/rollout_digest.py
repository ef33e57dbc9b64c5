"""A fingerprint of what the env gives, to show a refactor or a speed-up changed nothing.

    .venv/bin/python scripts/rollout_digest.py [--steps 400] [EXPERIMENT ...]

For each experiment (default: a set covering both illumination models, both cluster methods and
the RTA filter), seeded random-action rollouts at E = 1, E = 64 and through `gymnasium.make`;
every observation, reward, termination, truncation and info array (keys and values, bytes and
dtypes; the episodes' wall time `t` by its key only) goes into one sha256 per case. Run it before and after a change and compare the lines.
The digests are this machine's: other CPUs may round differently in compiled code.
"""
from __future__ import annotations

import argparse
import hashlib
from pathlib import Path

import gymnasium as gym
import numpy as np

import corl_inspect
from corl_inspect.episodes import WALL_TIME_KEY
from corl_inspect.load import load_experiment

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = ("quickstart", "quickstart_blinn_phong", "quickstart_rta_penalty", "quickstart_blinn_phong_rta_penalty",
           "tuned_blinn_phong", "inspection_binary@env.sensors.cluster.method=incremental",
           "inspection_blinn_phong@env.sensors.cluster.method=incremental")


def _feed(h, value, parent: str = "") -> None:
    if isinstance(value, dict):
        for key in value:  # in the env's order: key order is part of what it gives
            h.update(repr(key).encode())
            if parent == "episode" and key in (WALL_TIME_KEY, "_" + WALL_TIME_KEY):
                continue  # the episode's wall time differs run to run
            _feed(h, value[key], key)
    elif isinstance(value, (list, tuple)):
        h.update(f"seq{len(value)}".encode())
        for item in value:
            _feed(h, item)
    else:
        array = np.asarray(value)
        h.update(f"{array.dtype}{array.shape}".encode())
        h.update(np.ascontiguousarray(array).tobytes() if array.dtype != object else repr(value).encode())


def vector_digest(experiment, num_envs: int, steps: int) -> str:
    env = corl_inspect.make_env(experiment, num_envs=num_envs, seed=0)
    h = hashlib.sha256()
    _feed(h, env.reset(seed=0))
    rng = np.random.default_rng(1)
    for _ in range(steps):
        action = rng.uniform(-1, 1, size=env.action_space.shape).astype(env.action_space.dtype)
        _feed(h, env.step(action))
    return h.hexdigest()[:16]


def single_digest(experiment, steps: int) -> str:
    env = gym.make(corl_inspect.GYM_ID, experiment=experiment)
    h = hashlib.sha256()
    _feed(h, env.reset(seed=0))
    rng = np.random.default_rng(1)
    for _ in range(steps):
        action = rng.uniform(-1, 1, size=env.action_space.shape).astype(env.action_space.dtype)
        out = env.step(action)
        _feed(h, out)
        if out[2] or out[3]:
            _feed(h, env.reset())
    return h.hexdigest()[:16]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("experiments", nargs="*", default=DEFAULT,
                        help="experiment names under experiments/, each optionally NAME@KEY=VALUE[@KEY=VALUE]")
    parser.add_argument("--steps", type=int, default=400)
    args = parser.parse_args()
    for spec in args.experiments:
        name, *overrides = spec.split("@")
        experiment = load_experiment(ROOT / "experiments" / f"{name}.yaml", overrides)
        print(spec, "E=1", vector_digest(experiment, 1, args.steps), "E=64", vector_digest(experiment, 64, args.steps),
              "single", single_digest(experiment, args.steps), flush=True)


if __name__ == "__main__":
    main()
