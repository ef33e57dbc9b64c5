"""The experiment's vector env as RLlib builds it inside each env runner.

`env_config` carries the resolved experiment (so remote workers need no files) and the current
values of run-time parameters (so a rebuilt runner starts from the curriculum's value).
"""
from __future__ import annotations

from typing import Any

from ray.tune.registry import register_env

from corl_inspect.load import load_experiment
from corl_inspect.vector_env import ExperimentVectorEnv

ENV_NAME = "corl_inspect_vector_env"


def create_env(env_config: dict[str, Any]) -> ExperimentVectorEnv:
    env = ExperimentVectorEnv(load_experiment(env_config["experiment"]), num_envs=int(env_config.get("num_envs", 1)),
                              info=env_config.get("info", "full"))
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
