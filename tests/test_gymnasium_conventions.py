"""The ecosystem's conventions: gymnasium's env checker, `info["episode"]` as gymnasium's
`RecordEpisodeStatistics` writes it (checked against that wrapper itself), and Stable-Baselines3
PPO training on `gymnasium.make(...)` (the optional `sb3` extra)."""
import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.wrappers.vector import RecordEpisodeStatistics

from corl_inspect import GYM_ID, ExperimentVectorEnv, load_experiment
from tests.conftest import EXPERIMENTS

SMOKE = EXPERIMENTS / "smoke.yaml"


def test_the_single_env_passes_gymnasiums_env_checker():
    env = gym.make(GYM_ID, experiment=str(SMOKE))
    check_env(env.unwrapped, skip_render_check=True)


def test_info_episode_is_what_record_episode_statistics_writes():
    """Run beside gymnasium's own wrapper (under another key): the same r and l, episode by
    episode, and t a wall time like the wrapper's."""
    env = RecordEpisodeStatistics(ExperimentVectorEnv(load_experiment(SMOKE), num_envs=4), stats_key="reference")
    env.reset(seed=3)
    rng = np.random.default_rng(0)
    compared = 0
    for _ in range(200):
        _, _, term, trunc, info = env.step(rng.uniform(-1, 1, (4, 3)))
        assert ("episode" in info) == ("reference" in info)
        if "episode" in info:
            ended = info["_episode"]
            np.testing.assert_array_equal(ended, info["_reference"])
            np.testing.assert_array_equal(ended, term | trunc)
            ours, theirs = info["episode"], info["reference"]
            np.testing.assert_allclose(ours["r"][ended], theirs["r"][ended], rtol=1e-12)
            np.testing.assert_array_equal(ours["l"][ended], theirs["l"][ended])
            assert np.all(np.abs(ours["t"][ended] - theirs["t"][ended]) < 0.5)
            assert "delta_v" in ours and "reward_delta_v" in ours  # the metrics beside r, l, t
            compared += int(ended.sum())
    assert compared >= 8


def test_the_single_env_refuses_actions_of_another_shape():
    env = gym.make(GYM_ID, experiment=str(SMOKE)).unwrapped
    env.reset(seed=0)
    for bad in (np.zeros((3, 1)), np.zeros((1, 3)), np.zeros((1, 1, 3)), np.zeros(2), 0.0):
        with pytest.raises(ValueError, match=r"an action must have shape \(3,\)"):
            env.step(bad)
    env.step(np.zeros(3))


def test_the_vector_env_refuses_actions_whose_size_fits_but_shape_does_not():
    env = ExperimentVectorEnv(load_experiment(SMOKE), num_envs=4)
    env.reset(seed=0)
    for shape in ((12,), (2, 6), (6, 2), (3, 4), (4, 1, 3), (3, 3), (4,), (4, 3, 1)):
        with pytest.raises(ValueError, match=r"actions must have shape \(4, 3\)"):
            env.step(np.zeros(shape))
    env.step(np.zeros((4, 3)))


def test_stable_baselines3_ppo_trains_on_gymnasium_make():
    """SB3 as its users run it: PPO on the registered env (its Monitor and DummyVecEnv around
    it), a few thousand steps, its episode statistics read from info."""
    sb3 = pytest.importorskip("stable_baselines3", reason="the sb3 extra: pip install -e '.[sb3]'")
    env = gym.make(GYM_ID, experiment=str(SMOKE))
    model = sb3.PPO("MlpPolicy", env, n_steps=512, batch_size=128, n_epochs=2, seed=0, device="cpu", verbose=0)
    model.learn(total_timesteps=2048)
    assert model.num_timesteps >= 2048
    episodes = list(model.ep_info_buffer)
    assert len(episodes) >= 20 and all({"r", "l", "t"} <= set(e) for e in episodes)
    assert all(1 <= e["l"] <= 60 and np.isfinite(e["r"]) for e in episodes)  # smoke: 60-step timeout
    action, _ = model.predict(env.reset(seed=1)[0], deterministic=True)
    assert action.shape == (3,)
