"""The public entry points that take an experiment: a file's path or a loaded `Experiment`."""
from __future__ import annotations

from pathlib import Path

from corl_inspect.experiment import Experiment
from corl_inspect.load import load_experiment
from corl_inspect.vector_env import ExperimentVectorEnv

ExperimentLike = Experiment | str | Path


def as_experiment(experiment: ExperimentLike) -> Experiment:
    """A loaded experiment as it is; a path loaded (and checked completely)."""
    return experiment if isinstance(experiment, Experiment) else load_experiment(experiment)


def make_env(experiment: ExperimentLike, num_envs: int = 1, seed: int | None = None,
             info: str = "full") -> ExperimentVectorEnv:
    """The experiment's environment as a vector env of `num_envs` copies (`info="episode"`: only
    outcomes and finished episodes in info, what a trainer reads)."""
    return ExperimentVectorEnv(as_experiment(experiment), num_envs=num_envs, seed=seed, info=info)
