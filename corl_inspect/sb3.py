"""`SB3VecEnv`: the batched vector env as a Stable-Baselines3 `VecEnv` (needs the `sb3` extra).

SB3 expects what its DummyVecEnv does: a copy whose episode ends is reset in the same step, its
last observation under `info["terminal_observation"]` and `info["TimeLimit.truncated"]` set on a
truncation. The vector env's own autoreset is gymnasium's NEXT_STEP (the copy restarts on the
following step, whose action it ignores), which SB3 would learn a made-up transition from; this
adapter restarts ended copies at once instead (`ExperimentVectorEnv.restart`), so every
transition SB3 stores is one the plant made. All E copies still step in one batched call.

    from corl_inspect import make_env
    from corl_inspect.sb3 import SB3VecEnv
    env = SB3VecEnv(make_env("experiments/quickstart.yaml", num_envs=16, info="episode"))
    model = stable_baselines3.PPO("MlpPolicy", env).learn(100_000)
"""
from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvStepReturn

from corl_inspect.single_env import unbatch_info
from corl_inspect.vector_env import ExperimentVectorEnv


class SB3VecEnv(VecEnv):
    """E copies of an experiment's env, stepped together, with SB3's same-step autoreset."""

    def __init__(self, env: ExperimentVectorEnv) -> None:
        if not isinstance(env, ExperimentVectorEnv):
            raise TypeError(f"SB3VecEnv wraps an ExperimentVectorEnv (corl_inspect.make_env), got {type(env).__name__}")
        self.env = env
        super().__init__(env.num_envs, env.single_observation_space, env.single_action_space)
        self._actions: np.ndarray | None = None

    def reset(self) -> np.ndarray:
        seed = self._seeds[0]  # one generator draws every copy's starts: SB3's first seed sets it
        obs, info = self.env.reset(seed=seed, options=self._options[0] or None)
        self.reset_infos = [unbatch_info(info, i) for i in range(self.num_envs)]
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)  # (E, A): the env refuses any other shape

    def step_wait(self) -> VecEnvStepReturn:
        obs, reward, terminated, truncated, info = self.env.step(self._actions)
        ended = terminated | truncated
        infos = [unbatch_info(info, i) for i in range(self.num_envs)]
        if ended.any():
            fresh, fresh_info = self.env.restart(ended)
            for i in np.flatnonzero(ended):
                infos[i]["terminal_observation"] = obs[i]
                infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
                self.reset_infos[i] = unbatch_info(fresh_info, int(i))
            obs = np.where(ended[:, None], fresh, obs)
        return obs, reward.astype(np.float32), ended, infos

    def close(self) -> None:
        self.env.close()

    # --- the per-copy attribute API: one batched env holds every copy ---------------------------
    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return [getattr(self.env, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        if len(list(self._get_indices(indices))) != self.num_envs:
            raise ValueError("the copies share one env: an attribute is set for all of them or none")
        setattr(self.env, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices: VecEnvIndices = None, **method_kwargs) -> list[Any]:
        """`env_method("set_parameter", "rewards.delta_v.weight", 0.05)` sets it on every copy."""
        if len(list(self._get_indices(indices))) != self.num_envs:
            raise ValueError("the copies share one env: a method is called for all of them at once")
        return [getattr(self.env, method_name)(*method_args, **method_kwargs)] * self.num_envs

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> Sequence[bool]:
        return [False for _ in self._get_indices(indices)]
