"""`ExperimentEnv`: the single gymnasium environment, the E = 1 case of the batched pipeline."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import gymnasium as gym

from corl_inspect.api import as_experiment
from corl_inspect.experiment import Experiment
from corl_inspect.vector_env import ExperimentVectorEnv


def unbatch_info(info: dict[str, Any], copy: int = 0) -> dict[str, Any]:
    """One copy of a vector-layout info: masks dropped (with what they mask out), a copy's
    scalars as Python numbers."""
    out: dict[str, Any] = {}
    for key, value in info.items():
        if key[0] == "_":
            continue  # masks
        mask = info.get("_" + key)
        if mask is not None and not mask[copy]:
            continue  # values absent for this copy
        if type(value) is dict:
            out[key] = unbatch_info(value, copy)
        elif value.ndim == 1:
            out[key] = value.item(copy)
        else:
            out[key] = value[copy]
    return out


class ExperimentEnv(gym.Env):
    """One copy of the experiment's environment; with `gymnasium.make` as
    `gymnasium.make("corl_inspect/Inspection-v0", experiment="experiments/inspection_binary.yaml")`."""

    metadata = {"render_modes": []}

    def __init__(self, experiment: Experiment | str | Path, render_mode: str | None = None) -> None:
        self._vec = ExperimentVectorEnv(as_experiment(experiment), num_envs=1, info_layout="copy")  # info unbatched
        self.experiment = self._vec.experiment
        self.observation_space = self._vec.single_observation_space
        self.action_space = self._vec.single_action_space
        self._action_shape = self.action_space.shape  # read every step (Box.shape is a property)
        self.render_mode = render_mode

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        obs, info = self._vec.reset(seed=seed, options=options)
        return obs[0], info

    def step(self, action):
        action = np.asarray(action)
        if action.shape != self._action_shape:
            raise ValueError(f"an action must have shape {self._action_shape}, got {action.shape}")
        try:  # the pipeline refuses a non-finite action before anything moves; said here without copies
            obs, reward, terminated, truncated, info = self._vec.step(action[None])
        except ValueError:
            if np.isfinite(action).all():
                raise
            raise ValueError(f"the action contains NaN or inf ({action.tolist()}); actions must be finite numbers, "
                             f"nominally in [{self.action_space.low[0]}, {self.action_space.high[0]}]") from None
        return obs[0], reward.item(0), terminated.item(0), truncated.item(0), info

    def set_parameter(self, path: str, value: Any) -> None:
        self._vec.set_parameter(path, value)

    def get_parameter(self, path: str) -> Any:
        return self._vec.get_parameter(path)
