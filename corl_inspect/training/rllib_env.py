"""The experiment's vector env as RLlib builds it inside each env runner.

`env_config` carries the resolved experiment (so remote workers need no files) and the current
values of run-time parameters (so a rebuilt runner starts from the curriculum's value); a trial's
own keys ride along: its grid variant and seed, and the checkpoint a resumed seed starts from
(`trial_key`, `CONTINUE_FROM`).
`experiment_of(env_config)` loads that experiment once per process: the trainer, the curriculum
and every env built in the same process share one immutable `Experiment`.
"""
from __future__ import annotations

import json
from functools import lru_cache
from typing import Any

from ray.tune.registry import register_env

from corl_inspect.experiment import Experiment
from corl_inspect.load import load_experiment
from corl_inspect.vector_env import ExperimentVectorEnv

ENV_NAME = "corl_inspect_vector_env"
VARIANT, SEED, CONTINUE_FROM = "variant", "seed", "continue_from"  # a trial's keys in env_config


def trial_key(config: dict[str, Any]) -> tuple[str, int]:
    """(variant, seed) of a trial's configuration: a grid's trials carry both in env_config,
    others only the seed, at the top."""
    env = config.get("env_config", {})
    return str(env.get(VARIANT, "")), int(env.get(SEED, config.get("seed", 0)))


@lru_cache(maxsize=64)  # the driver of a grid (or of experiments trained together) reads one per variant
def _load_resolved(text: str) -> Experiment:
    return load_experiment(json.loads(text))


def experiment_of(env_config: dict[str, Any]) -> Experiment:
    """The experiment an env_config carries, loaded (and checked) once per process and content."""
    return _load_resolved(json.dumps(env_config["experiment"]))


def create_env(env_config: dict[str, Any]) -> ExperimentVectorEnv:
    env = ExperimentVectorEnv(experiment_of(env_config), num_envs=int(env_config.get("num_envs", 1)),
                              info=env_config.get("info", "full"), teacher=env_config.get("teacher"))
    for path, value in env_config.get("parameters", {}).items():
        env.set_parameter(path, value)
    return env


def register() -> str:
    """Register the creator with Ray (needed in every process that builds envs); returns its name."""
    register_env(ENV_NAME, create_env)
    return ENV_NAME


def set_on_all_runners(algorithm, values: dict[str, float]) -> list[dict[str, float]]:
    """Set run-time parameters on the envs of every env runner (local and remote) and read
    them back from the env side; returns one dict per runner that has an env."""

    def apply(runner):
        if getattr(runner, "env", None) is None:  # the local runner has none when sampling is remote
            return None
        env = runner.env.unwrapped
        for path, value in values.items():
            env.set_parameter(path, value)
        return {path: env.get_parameter(path) for path in values}

    seen = algorithm.env_runner_group.foreach_env_runner(apply, local_env_runner=True)
    return [s for s in seen if s is not None]
