"""Stable-Baselines3 PPO on the same work, the second yardstick of `train_throughput.py`.

Its env wrapped as an SB3 user would: `num_envs` copies of `gymnasium.make(...)` in SB3's
DummyVecEnv ("gymnasium.make"), and, beside it, the batched env through `corl_inspect.sb3`
("SB3VecEnv": all copies in one call). The same network sizes (actor and critic 2 x 256 tanh,
separate), batch (n_steps x copies), minibatch, epochs, learning rate, gamma, lambda and clip; SB3
has no KL penalty. Needs the `bench` (or `sb3`) extra.
"""
from __future__ import annotations

import time

import gymnasium as gym
import torch


def run(experiment, num_envs: int, batch: int, minibatch: int, epochs: int, iterations: int, wrapper: str,
        seed: int = 0) -> float:
    """Env-steps per second over `iterations` PPO iterations (sampling and learning), after one."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv

    from corl_inspect import GYM_ID, make_env
    from corl_inspect.sb3 import SB3VecEnv

    if wrapper == "gymnasium.make":
        plain = experiment.to_plain()
        env = DummyVecEnv([lambda: gym.make(GYM_ID, experiment=plain)] * num_envs)
    else:
        env = SB3VecEnv(make_env(experiment, num_envs=num_envs, seed=seed, info="episode"))
    a = experiment.algorithm
    model = PPO("MlpPolicy", env, n_steps=batch // num_envs, batch_size=minibatch, n_epochs=epochs,
                learning_rate=a.lr, gamma=a.gamma, gae_lambda=a.lambda_, clip_range=a.clip_param,
                policy_kwargs={"net_arch": {"pi": list(a.hidden), "vf": list(a.hidden)},
                               "activation_fn": torch.nn.Tanh},
                seed=seed, device="cpu", verbose=0)
    model.learn(batch)  # warm-up: the first rollout and update
    start = time.perf_counter()
    model.learn(iterations * batch, reset_num_timesteps=False)
    return iterations * (batch // num_envs) * num_envs / (time.perf_counter() - start)
