"""The ecosystem's conventions: gymnasium's env checker, `info["episode"]` as gymnasium's
`RecordEpisodeStatistics` writes it (checked against that wrapper itself), strict action shapes,
the same-step restart SB3 expects (checked against the NEXT_STEP env), and Stable-Baselines3 PPO
training on `gymnasium.make(...)` and on the vector env through `corl_inspect.sb3` (the optional
`sb3` extra; gymnasium 1.2 has no checker for vector envs)."""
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


def _stream(env, policy, steps, same_step):
    """(obs, reward, done) per copy per transition; the NEXT_STEP reset steps left out."""
    obs, _ = env.reset(seed=5)
    out, waiting = [], np.zeros(env.num_envs, dtype=bool)
    for _ in range(steps):
        actions = policy(obs)
        new, reward, term, trunc, _ = env.step(actions)
        ended = term | trunc
        out.append([(None if waiting[i] else (obs[i].copy(), float(reward[i]), bool(ended[i])))
                    for i in range(env.num_envs)])
        if same_step and ended.any():
            fresh, _ = env.restart(ended)
            new = np.where(ended[:, None], fresh, new)
        waiting = ended if not same_step else waiting
        obs = new
    return out


def test_a_same_step_restart_gives_the_next_step_episodes_without_their_reset_step():
    """One copy: restarting at once (SB3's autoreset) gives, transition for transition, the
    NEXT_STEP env's stream with its reset steps removed (its independent reference)."""
    experiment = load_experiment(SMOKE, ["env.dones.timeout.steps=15"])

    def policy(obs):
        return np.tanh(obs[:, :3] * 0.05)

    same = [row[0] for row in _stream(ExperimentVectorEnv(experiment, 1), policy, 100, True)]
    nxt = [row[0] for row in _stream(ExperimentVectorEnv(experiment, 1), policy, 107, False) if row[0] is not None]
    assert sum(d for _, _, d in same) >= 5 and len(nxt) >= len(same)
    for (o1, r1, d1), (o2, r2, d2) in zip(same, nxt[:len(same)]):
        np.testing.assert_array_equal(o1, o2)
        assert (r1, d1) == (r2, d2)


def test_a_same_step_restart_leaves_the_other_copies_as_they_were():
    """Lockstep with the NEXT_STEP env: up to the step after the first episode ends, every copy
    that did not end sees exactly the same, and the restarted copy starts where the NEXT_STEP env
    restarts it one step later."""
    experiment = load_experiment(SMOKE)
    a, b = ExperimentVectorEnv(experiment, 4), ExperimentVectorEnv(experiment, 4)
    obs_a, _ = a.reset(seed=2)
    obs_b, _ = b.reset(seed=2)
    rng = np.random.default_rng(1)
    for _ in range(60):
        actions = rng.uniform(-1, 1, (4, 3))
        obs_a, ra, ta, ua, info_a = a.step(actions)
        obs_b, rb, tb, ub, _ = b.step(actions)
        np.testing.assert_array_equal(obs_a, obs_b)
        ended = ta | ua
        if ended.any():
            break
    assert ended.any() and not ended.all()
    fresh, info = a.restart(ended)
    assert (info["episode_step"][ended] == 0).all()
    actions = rng.uniform(-1, 1, (4, 3))
    obs_a, ra, ta, ua, info_a = a.step(actions)
    obs_b, rb, tb, ub, _ = b.step(actions)  # b: the ended copies restart now, the others move
    np.testing.assert_array_equal(fresh[ended], obs_b[ended])
    np.testing.assert_array_equal(obs_a[~ended], obs_b[~ended])
    np.testing.assert_array_equal(ra[~ended], rb[~ended])
    assert (info_a["episode_step"][ended] == 1).all()


def test_stable_baselines3_ppo_trains_on_the_vector_env_through_the_adapter():
    sb3 = pytest.importorskip("stable_baselines3", reason="the sb3 extra: pip install -e '.[sb3]'")
    from stable_baselines3.common.vec_env import VecEnv

    from corl_inspect import make_env
    from corl_inspect.sb3 import SB3VecEnv

    env = SB3VecEnv(make_env(SMOKE, num_envs=8, info="episode"))
    assert isinstance(env, VecEnv) and env.num_envs == 8
    model = sb3.PPO("MlpPolicy", env, n_steps=64, batch_size=128, n_epochs=2, seed=0, device="cpu", verbose=0)
    model.learn(total_timesteps=2048)
    assert model.num_timesteps >= 2048
    episodes = list(model.ep_info_buffer)
    assert len(episodes) >= 20 and all({"r", "l", "t"} <= set(e) and 1 <= e["l"] <= 60 for e in episodes)
    # the SB3 side of the conventions: terminal observations, truncation flags, parameters on every copy
    env.seed(3)
    obs = env.reset()
    for _ in range(80):
        obs, rewards, dones, infos = env.step(np.zeros((8, 3)))
        if dones.any():
            i = int(np.flatnonzero(dones)[0])
            assert infos[i]["terminal_observation"].shape == obs[i].shape
            assert infos[i]["TimeLimit.truncated"] == (infos[i]["outcome"] == "timeout")
            assert env.reset_infos[i]["episode_step"] == 0
            break
    assert dones.any()
    env.env_method("set_parameter", "rewards.delta_v.weight", 0.05)
    assert env.env.get_parameter("rewards.delta_v.weight") == 0.05


def test_gymnasium_make_vec_builds_the_batched_env():
    import gymnasium as gym

    from corl_inspect import GYM_ID

    env = gym.make_vec(GYM_ID, num_envs=4, vectorization_mode="vector_entry_point", experiment=str(EXPERIMENTS / "smoke.yaml"))
    assert isinstance(env.unwrapped, ExperimentVectorEnv) and env.num_envs == 4
    obs, _ = env.reset(seed=0)
    assert obs.shape == (4, 11)


def test_the_single_env_names_a_non_finite_action_without_copies():
    import gymnasium as gym

    from corl_inspect import GYM_ID

    env = gym.make(GYM_ID, experiment=str(EXPERIMENTS / "smoke.yaml")).unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"^the action contains NaN or inf \(\[0\.0, nan, 0\.0\]\)") as err:
        env.step(np.array([0.0, np.nan, 0.0]))
    assert "copies" not in str(err.value)
