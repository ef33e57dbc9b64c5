"""`ExperimentVectorEnv`: E copies of an experiment's environment, stepped together with numpy."""
from __future__ import annotations

from typing import Any

import numpy as np
import gymnasium as gym
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from corl_inspect.assembly import assemble
from corl_inspect.experiment import Experiment


class ExperimentVectorEnv(gym.vector.VectorEnv):
    """A native batched `gymnasium.vector.VectorEnv` (NEXT_STEP autoreset) of a loaded experiment.

    `reset(seed=S)` makes the episode sequence reproducible bit for bit; `options` may set
    the initial condition (keys the simulator names, e.g. position, velocity, sun_angle), as one
    value for all copies or one per copy. `set_parameter("rewards.delta_v.weight", w)` changes a
    tunable parameter on all copies from the next step on. `info="episode"` keeps only `outcome`,
    `episode_step` and the finished `episode` in info (what a trainer reads), which is cheaper
    to pass through per-copy info wrappers. `teacher="rta"` adds filter rta's imitation target to
    every step's info (`corl_inspect.teacher`, for `algorithm.imitation`). `info_layout="copy"`
    (one copy only) gives that copy's info as the single env does (no masks, Python numbers):
    what `corl_inspect.ExperimentEnv` uses. From a file: `corl_inspect.make_env(path, ...)`.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, experiment: Experiment, num_envs: int = 1, seed: int | None = None,
                 info: str = "full", teacher: str | None = None, info_layout: str = "vector") -> None:
        if not isinstance(experiment, Experiment):
            raise TypeError(f"ExperimentVectorEnv takes a loaded Experiment (corl_inspect.load_experiment), "
                            f"got {type(experiment).__name__}; corl_inspect.make_env also takes a path")
        self.experiment = experiment
        self.pipeline = assemble(experiment, num_envs, info_level=info, teacher=teacher, info_layout=info_layout)
        self.num_envs = num_envs
        self.single_observation_space = self.pipeline.observation_space
        self.single_action_space = self.pipeline.action_space
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._rng = np.random.default_rng(seed)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if seed is not None:
            self._rng = np.random.default_rng(seed)
            self.action_space.seed(seed)
        return self.pipeline.reset(self._rng, options)

    def step(self, actions):
        return self.pipeline.step(actions, self._rng)

    def restart(self, mask: np.ndarray):
        """Restart the copies `mask` now, without waiting for the next step (same-step autoreset,
        e.g. for Stable-Baselines3: `corl_inspect.sb3`). Returns (obs, info); only the rows of
        `mask` are new."""
        return self.pipeline.restart(np.asarray(mask, dtype=bool), self._rng)

    def state(self) -> dict[str, Any]:
        """Where the copies are: the pipeline (simulator, plugins, episodes under way) and the
        random streams of starts and of the action space, for pickling (a checkpoint's sampling
        state, `corl_inspect.training.sampling_state`)."""
        return {"num_envs": self.num_envs, "pipeline": self.pipeline, "rng": self._rng,
                "action_space": self.action_space}

    def restore(self, state: dict[str, Any]) -> None:
        """Go on from `state()` of an env of the same experiment and number of copies."""
        if state["num_envs"] != self.num_envs:
            raise ValueError(f"a state of {state['num_envs']} copies cannot restore an env of {self.num_envs}")
        self.pipeline, self._rng, self.action_space = state["pipeline"], state["rng"], state["action_space"]

    def set_parameter(self, path: str, value: Any) -> None:
        self.pipeline.set_parameter(path, value)

    def get_parameter(self, path: str) -> Any:
        return self.pipeline.get_parameter(path)
