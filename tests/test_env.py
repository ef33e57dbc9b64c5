"""The assembled environment: gymnasium conformance, determinism, resets, info, autoreset."""
import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import corl_inspect
from corl_inspect import ExperimentEnv, ExperimentVectorEnv, load_experiment, make_env
from tests.conftest import BINARY, BLINN_PHONG, EXPERIMENTS


@pytest.mark.parametrize("path", [BINARY, BLINN_PHONG])
def test_single_env_passes_gymnasium_checks(path):
    env = gym.make(corl_inspect.GYM_ID, experiment=str(path))
    check_env(env.unwrapped, skip_render_check=True)
    obs, info = env.reset(seed=3)
    assert obs.shape == (11,) and obs.dtype == np.float32 and env.observation_space.contains(obs)
    assert env.action_space.shape == (3,)
    assert set(info) >= {"position", "velocity", "sun_angle", "points_inspected", "delta_v", "reward_terms", "outcome"}


def test_vector_env_spaces_and_shapes(binary):
    env = make_env(binary, num_envs=5, seed=0)
    obs, info = env.reset(seed=0)
    assert obs.shape == (5, 11) and env.observation_space.contains(obs)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    assert reward.shape == terminated.shape == truncated.shape == (5,)
    assert info["position"].shape == (5, 3) and info["outcome"].shape == (5,)
    assert env.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP


def rollout(env, steps, seed, action_seed):
    rng = np.random.default_rng(action_seed)
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for _ in range(steps):
        obs, reward, term, trunc, _ = env.step(rng.uniform(-1, 1, (env.num_envs, 3)))
        out += [obs, reward, term, trunc]
    return out


@pytest.mark.parametrize("path", [BINARY, BLINN_PHONG])
def test_same_seed_same_episode_bit_for_bit(path):
    a = rollout(make_env(path, num_envs=8), 300, seed=11, action_seed=5)
    b = rollout(make_env(path, num_envs=8), 300, seed=11, action_seed=5)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)
    c = rollout(make_env(path, num_envs=8), 1, seed=12, action_seed=5)
    assert not np.array_equal(a[0], c[0])


def test_reset_options_set_the_initial_condition(binary):
    env = ExperimentEnv(binary)
    obs, info = env.reset(seed=0, options={"position": [60.0, 0.0, 0.0], "velocity": [0.0, 0.1, 0.0], "sun_angle": 1.0})
    np.testing.assert_array_equal(info["position"], [60.0, 0.0, 0.0])
    np.testing.assert_array_equal(info["velocity"], [0.0, 0.1, 0.0])
    assert info["sun_angle"] == 1.0
    np.testing.assert_allclose(obs[:7], [0.6, 0, 0, 0, 0.2, 0, 1.0 / (2 * np.pi)], rtol=1e-6)
    with pytest.raises(ValueError, match="unknown reset option 'pos'"):
        env.reset(options={"pos": [1, 2, 3]})


def test_vector_reset_options_per_copy(binary):
    env = make_env(binary, num_envs=3)
    positions = np.array([[50.0, 0, 0], [0, 70.0, 0], [0, 0, 90.0]])
    _, info = env.reset(seed=0, options={"position": positions})
    np.testing.assert_array_equal(info["position"], positions)


def test_initial_conditions_are_in_range(binary):
    env = make_env(binary, num_envs=2000)
    _, info = env.reset(seed=1)
    r = np.linalg.norm(info["position"], axis=1)
    s = np.linalg.norm(info["velocity"], axis=1)
    assert 50 <= r.min() and r.max() <= 100 and s.max() <= 0.3
    assert 0 <= info["sun_angle"].min() and info["sun_angle"].max() < 2 * np.pi
    # elevation uniform in angle (as the paper says): |z|/r is not uniform but sin of a uniform angle
    elevation = np.arcsin(info["position"][:, 2] / r)
    assert abs(np.mean(np.abs(elevation)) - np.pi / 4) < 0.05


def test_single_and_vector_env_agree_step_by_step(binary):
    copies = 4
    rng = np.random.default_rng(7)
    positions = rng.uniform(40, 70, (copies, 3))
    velocities = rng.uniform(-0.1, 0.1, (copies, 3))
    suns = rng.uniform(0, 6, copies)
    actions = rng.uniform(-1, 1, (200, copies, 3))
    vec = make_env(binary, num_envs=copies)
    v_obs, _ = vec.reset(seed=0, options={"position": positions, "velocity": velocities, "sun_angle": suns})
    singles = [ExperimentEnv(binary) for _ in range(copies)]
    s_obs = [s.reset(seed=0, options={"position": positions[i], "velocity": velocities[i], "sun_angle": suns[i]})[0]
             for i, s in enumerate(singles)]
    np.testing.assert_array_equal(v_obs, np.stack(s_obs))
    for t in range(200):
        v_obs, v_rew, v_term, v_trunc, v_info = vec.step(actions[t])
        for i, s in enumerate(singles):
            obs, rew, term, trunc, info = s.step(actions[t, i])
            np.testing.assert_array_equal(v_obs[i], obs)
            assert v_rew[i] == rew and v_term[i] == term and v_trunc[i] == trunc
            assert v_info["outcome"][i] == info["outcome"]
        if v_term.any() or v_trunc.any():
            break  # after an end, each env draws its next start from its own stream


def test_autoreset_next_step(binary):
    env = make_env(binary, num_envs=2)
    env.reset(seed=0, options={"position": [[16.0, 0, 0], [60.0, 0, 0]], "velocity": [[-1.0, 0, 0], [0, 0, 0]]})
    obs, reward, term, trunc, info = env.step(np.zeros((2, 3)))
    assert term.tolist() == [True, False] and info["outcome"].tolist() == ["crash", ""]
    obs, reward, term, trunc, info = env.step(np.ones((2, 3)))  # copy 0 restarts, its action ignored
    assert reward[0] == 0.0 and not term[0] and info["episode_step"].tolist() == [0, 2]
    assert info["delta_v"][0] == 0.0 and 50 <= np.linalg.norm(info["position"][0]) <= 100


def test_nan_action_is_an_error(binary):
    env = make_env(binary, num_envs=3)
    env.reset(seed=0)
    actions = np.zeros((3, 3))
    actions[1, 2] = np.nan
    with pytest.raises(ValueError, match=r"NaN or inf in copies \[1\]"):
        env.step(actions)
    actions[1, 2] = np.inf
    with pytest.raises(ValueError, match="finite"):
        env.step(actions)


def test_out_of_range_action_is_clipped_per_axis(binary):
    env = ExperimentEnv(binary)
    env.reset(seed=0, options={"position": [60.0, 0, 0], "velocity": [0, 0, 0]})
    _, _, _, _, info = env.step(np.array([5.0, -0.5, 0.0]))
    assert info["delta_v"] == pytest.approx((1.0 + 0.5) / 12.0 * 10.0)


def test_non_finite_observation_names_the_slice():
    experiment = corl_inspect.load_experiment(BINARY, ["env.observation.velocity.scale=1.0e+300"])
    env = make_env(experiment, num_envs=2)
    with pytest.raises(corl_inspect.PluginOutputError,
                       match=r"env\.observation\.velocity \(plugin 'scaled'\) is NaN or inf \(as float32\) in copies \[1\]"):
        env.reset(seed=0, options={"velocity": [[0, 0, 0], [0.1, 0, 0]]})  # 0.1e300 overflows float32


def test_the_first_k_seeded_starts_do_not_depend_on_the_number_of_copies(binary):
    _, many = make_env(binary, num_envs=50).reset(seed=5)
    _, few = make_env(binary, num_envs=3).reset(seed=5)
    np.testing.assert_array_equal(many["position"][:3], few["position"])
    np.testing.assert_array_equal(many["sun_angle"][:3], few["sun_angle"])


def test_a_partial_reset_places_the_starts_in_order_and_leaves_the_rest_and_what_was_handed_out(binary):
    """The simulator's reset of some copies: those copies take the sampled starts in copy order
    (checked against the options path, which writes given values), delta-V and time 0; the other
    copies and the arrays handed out before the reset are untouched; a mask of another shape or
    type is refused by name."""
    env = make_env(binary, num_envs=6, seed=0)
    env.reset(seed=4)
    env.step(np.full((6, 3), 0.5, np.float32))
    sim = env.pipeline.simulator
    before = {k: v.copy() for k, v in sim.state.items()}
    handed_out = sim.state
    mask = np.array([False, True, False, False, True, True])
    positions = np.array([[60.0, 0, 0], [0, 70.0, 0], [0, 0, 80.0]])
    velocities = np.array([[0.1, 0, 0], [0, 0.2, 0], [0, 0, 0.3]])
    suns = np.array([0.5, 1.5, 2.5])
    sim.reset(mask, np.random.default_rng(0), {"position": positions, "velocity": velocities, "sun_angle": suns})
    after = sim.state
    assert np.array_equal(after["position"][mask], positions) and np.array_equal(after["velocity"][mask], velocities)
    assert np.array_equal(after["sun_angle"][mask], suns)
    assert (after["delta_v"][mask] == 0).all() and (after["time"][mask] == 0).all()
    for key, value in before.items():
        assert np.array_equal(after[key][~mask], value[~mask]), key
        assert np.array_equal(handed_out[key], value), key
    for bad in (mask[:5], mask.astype(np.int64)):
        with pytest.raises(ValueError, match=r"reset mask must be \(6,\) bool"):
            sim.reset(bad, np.random.default_rng(0), None)


def _same_values(a, b):
    """Equal keys in the same order, equal types, equal values (arrays bit for bit)."""
    assert type(a) is type(b), (a, b)
    if isinstance(a, dict):
        assert list(a) == list(b)
        for key in a:
            _same_values(a[key], b[key])
    elif isinstance(a, np.ndarray):
        assert a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
    else:
        assert a == b or (a != a and b != b), (a, b)


@pytest.mark.parametrize("case", ["full", "episode", "teacher"])
def test_the_copy_info_layout_is_the_vector_layout_unbatched(case):
    """`info_layout="copy"` (what the single env uses) gives, step by step, what
    `unbatch_info` makes of the vector layout: the same keys, types and values."""
    from corl_inspect.episodes import WALL_TIME_KEY
    from corl_inspect.single_env import unbatch_info

    name = "quickstart_rta.yaml" if case == "teacher" else "quickstart.yaml"
    experiment = load_experiment(EXPERIMENTS / name, ["env.dones.timeout.steps=40"])  # episodes end often
    kwargs = {"info": "episode" if case == "episode" else "full", "teacher": "rta" if case == "teacher" else None}
    vector = ExperimentVectorEnv(experiment, 1, seed=3, **kwargs)
    copy = ExperimentVectorEnv(experiment, 1, seed=3, info_layout="copy", **kwargs)
    _same_values(unbatch_info(vector.reset(seed=3)[1]), copy.reset(seed=3)[1])
    actions = np.random.default_rng(3).uniform(-1, 1, (130, 1, 3))
    ended = 0
    for action in actions:
        want, got = vector.step(action)[4], copy.step(action)[4]
        if "episode" in want:  # the wall time differs between the two envs
            ended += 1
            want["episode"][WALL_TIME_KEY], got["episode"][WALL_TIME_KEY] = np.zeros(1), 0.0
        _same_values(unbatch_info(want), got)
    assert ended >= 2
    with pytest.raises(ValueError, match="info_layout"):
        ExperimentVectorEnv(experiment, 2, info_layout="copy")
