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


def test_log_std_cap_bounds_the_noise_in_every_forward_and_leaves_the_mean():
    module = _module("algorithm.initial_log_std=-1.0")
    obs = torch.as_tensor(np.random.default_rng(2).normal(size=(32, 11)), dtype=torch.float32)
    with torch.no_grad():
        before = module.forward_train({Columns.OBS: obs})[Columns.ACTION_DIST_INPUTS]
        module.log_std_cap.fill_(-3.0)
        for forward in (module.forward_train, module.forward_exploration, module.forward_inference):
            after = forward({Columns.OBS: obs})[Columns.ACTION_DIST_INPUTS]
            np.testing.assert_array_equal(after[:, :3], before[:, :3])
            np.testing.assert_allclose(after[:, 3:], -3.0)
        module.log_std_cap.fill_(0.0)  # a cap above the noise changes nothing
        np.testing.assert_array_equal(module.forward_train({Columns.OBS: obs})[Columns.ACTION_DIST_INPUTS], before)
    assert "log_std_cap" in module.get_state()  # travels with the weights to env runners and checkpoints


def test_log_std_cap_schedule_is_flat_then_linear_then_flat():
    from corl_inspect.training_schema import LogStdSchedule

    cap = LogStdSchedule(start=-1.0, end=-5.0, start_steps=1000, end_steps=3000).cap_at
    assert [cap(0), cap(1000), cap(2000), cap(3000), cap(10_000)] == [-1.0, -1.0, -3.0, -5.0, -5.0]
    with pytest.raises(Exception, match="must be below end_steps"):
        load_experiment(["experiments/smoke.yaml"], overrides=[
            "algorithm.max_log_std={start: -1, end: -2, start_steps: 10, end_steps: 10}"])


@pytest.mark.parametrize("overrides", [[], ["algorithm.free_log_std=true"], ["algorithm.separate_critic=false"],
                                       ["algorithm.initial_log_std=-1.0"]], ids=["default", "free", "shared", "cap"])
def test_the_lean_deterministic_policy_is_rllibs_inference_to_the_last_bit(overrides):
    """The evaluation's policy against RLlib's own path (forward_inference, then the inference
    distribution made deterministic), on batches of several sizes; with a log-std cap too."""
    from corl_inspect.policy import deterministic_policy

    module = _module(*overrides)
    if overrides == ["algorithm.initial_log_std=-1.0"]:
        module.log_std_cap.fill_(-2.0)  # a cap below the noise: only the log-std changes
    dist_cls = module.get_inference_action_dist_cls()
    policy = deterministic_policy(module)
    rng = np.random.default_rng(3)
    for size in (1, 7, 100):
        obs = rng.normal(size=(size, 11)) * 2
        with torch.no_grad():
            out = module.forward_inference({Columns.OBS: torch.as_tensor(obs, dtype=torch.float32)})
            want = dist_cls.from_logits(out[Columns.ACTION_DIST_INPUTS]).to_deterministic().sample().numpy()
        got = policy(obs)
        assert got.shape == (size, 3) and got.dtype == want.dtype
        np.testing.assert_array_equal(got, want)


def test_the_module_skips_rllibs_mode_switches_only_where_no_layer_depends_on_the_mode():
    """Every forward gives what RLlib's own (switching) forward gives, and no forward touches the
    mode; a module with a dropout layer keeps RLlib's switches."""
    from ray.rllib.core.rl_module.torch.torch_rl_module import TorchRLModule

    from corl_inspect.training.ppo_module import mode_free

    module = _module("algorithm.initial_log_std=-1.0")
    assert module._mode_free and mode_free(module)
    obs = torch.as_tensor(np.random.default_rng(3).normal(size=(16, 11)), dtype=torch.float32)
    for name in ("forward_exploration", "forward_inference", "forward_train"):
        module.eval()
        ours = getattr(module, name)({Columns.OBS: obs})[Columns.ACTION_DIST_INPUTS]
        assert not module.training  # left as it was
        theirs = getattr(TorchRLModule, name)(module, {Columns.OBS: obs})[Columns.ACTION_DIST_INPUTS]
        np.testing.assert_array_equal(ours.detach().numpy(), theirs.detach().numpy())
    module.pi.net.mlp.append(torch.nn.Dropout(0.5))
    module._mode_free = mode_free(module)
    assert not module._mode_free and not mode_free(torch.nn.Sequential(torch.nn.Linear(2, 2), torch.nn.BatchNorm1d(2)))
    module.eval()
    module.forward_train({Columns.OBS: obs})
    assert module.training  # RLlib's switch, kept


def test_sampled_actions_follow_rllibs_distribution_and_their_seed():
    """`sampled_policy` against RLlib's exploration distribution for the same observations (its
    torch Normal's mean and standard deviation), a log-std cap included: the draws' mean and spread
    per action, reproducible for one seed, other for another, apart from torch's global state."""
    from corl_inspect.policy import sampled_policy

    module = _module("algorithm.initial_log_std=-1.0")
    module.log_std_cap.fill_(-1.5)
    obs = np.repeat(np.random.default_rng(4).normal(size=(2, 11)), 20_000, axis=0)  # two states, many draws
    with torch.no_grad():
        inputs = module.forward_exploration({Columns.OBS: torch.as_tensor(obs[[0, -1]], dtype=torch.float32)})
    dist = module.get_exploration_action_dist_cls().from_logits(inputs[Columns.ACTION_DIST_INPUTS])._dist
    draws = sampled_policy(module, seed=11)(obs).reshape(2, 20_000, 3)
    scale = dist.stddev.numpy()
    np.testing.assert_allclose(scale, np.exp(-1.5), rtol=1e-6)  # the cap, not the initial noise
    assert (np.abs(draws.mean(axis=1) - dist.mean.numpy()) < 4 * scale / np.sqrt(20_000)).all()
    np.testing.assert_allclose(draws.std(axis=1), scale, rtol=0.03)
    torch.manual_seed(0)
    again = sampled_policy(module, seed=11)(obs[:50])
    torch.manual_seed(1)  # torch's global state plays no part
    np.testing.assert_array_equal(sampled_policy(module, seed=11)(obs[:50]), again)
    assert not np.array_equal(sampled_policy(module, seed=12)(obs[:50]), again)
