"""`ExperimentVectorEnv`: E copies of an experiment's environment, stepped together with numpy."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import gymnasium as gym
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from corl_inspect.assembly import assemble
from corl_inspect.experiment import Experiment
from corl_inspect.load import load_experiment


def as_experiment(experiment: Experiment | str | Path) -> Experiment:
    return experiment if isinstance(experiment, Experiment) else load_experiment(experiment)


class ExperimentVectorEnv(gym.vector.VectorEnv):
    """A native batched `gymnasium.vector.VectorEnv` (NEXT_STEP autoreset).

    `reset(seed=S)` makes the episode sequence reproducible bit for bit; `options` may set
    the initial condition (keys the simulator names, e.g. position, velocity, sun_angle), as one
    value for all copies or one per copy. `set_parameter("rewards.delta_v.weight", w)` changes a
    tunable parameter on all copies from the next step on. `info="episode"` keeps only `outcome`,
    `episode_step` and the finished `episode` in info (what a trainer reads), which is cheaper
    to pass through per-copy info wrappers.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, experiment: Experiment | str | Path, num_envs: int = 1, seed: int | None = None,
                 info: str = "full") -> None:
        self.experiment = as_experiment(experiment)
        self.pipeline = assemble(self.experiment, num_envs)
        self.pipeline.info_level = info
        self.num_envs = num_envs
        self.single_observation_space = self.pipeline.observation_space
        self.single_action_space = self.pipeline.action_space
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._rng = np.random.default_rng(seed)
        self._seed = seed

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if seed is not None:
            self._rng = np.random.default_rng(seed)
            self.action_space.seed(seed)
        return self.pipeline.reset(self._rng, options)

    def step(self, actions):
        return self.pipeline.step(actions, self._rng)

    def set_parameter(self, path: str, value: Any) -> None:
        self.pipeline.set_parameter(path, value)

    def get_parameter(self, path: str) -> Any:
        return self.pipeline.get_parameter(path)


def make_env(experiment: Experiment | str | Path, num_envs: int = 1, seed: int | None = None) -> ExperimentVectorEnv:
    """The experiment's environment as a vector env of `num_envs` copies."""
    return ExperimentVectorEnv(experiment, num_envs=num_envs, seed=seed)
