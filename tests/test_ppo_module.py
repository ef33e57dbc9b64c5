"""The policy's starting noise: `algorithm.initial_log_std` and `free_log_std` reach the module."""
import numpy as np
import pytest
import torch
from ray.rllib.core.columns import Columns

from corl_inspect.load import load_experiment
from corl_inspect.training.ppo_config import ppo_config
from corl_inspect.training.rllib_env import create_env


def _module(*overrides):
    """The module the experiment's PPO config builds, on the experiment's own spaces (no Ray)."""
    experiment = load_experiment(["experiments/smoke.yaml"], overrides=list(overrides))
    config = ppo_config(experiment)
    env = create_env(config.env_config)
    spec = config.rl_module_spec
    spec.observation_space, spec.action_space = env.single_observation_space, env.single_action_space
    return spec.build()


@pytest.mark.parametrize("free", [False, True])
def test_initial_log_std_is_the_start_noise_for_every_observation(free):
    module = _module("algorithm.initial_log_std=-1.25", f"algorithm.free_log_std={str(free).lower()}")
    obs = torch.as_tensor(np.random.default_rng(0).normal(size=(64, 11)) * 3, dtype=torch.float32)
    with torch.no_grad():
        inputs = module.forward_exploration({Columns.OBS: obs})[Columns.ACTION_DIST_INPUTS]
    dist = module.get_exploration_action_dist_cls().from_logits(inputs)
    np.testing.assert_allclose(dist._dist.stddev.numpy(), np.exp(-1.25), rtol=1e-6)
    assert inputs[:, :3].abs().max() > 0  # the means are untouched, still a function of the input


def test_without_initial_log_std_rllib_start_is_kept():
    module = _module()
    obs = torch.as_tensor(np.random.default_rng(1).normal(size=(64, 11)), dtype=torch.float32)
    with torch.no_grad():
        log_std = module.forward_exploration({Columns.OBS: obs})[Columns.ACTION_DIST_INPUTS][:, 3:]
    assert log_std.std() > 0 and log_std.abs().max() < 1  # a network output near 0, not a constant
