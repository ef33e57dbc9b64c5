"""Rewards, dones and run-time parameters by direct cases."""
import numpy as np
import pytest

from corl_inspect import ExperimentError, ExperimentEnv, load_experiment, make_env
from plugins.inspection.cw_dynamics import cw_free_motion
from plugins.inspection.points import deserno_points
from tests.conftest import BINARY, EXPERIMENTS

R = 10.0


def test_points_seen_at_reset_are_paid_with_the_first_step(binary):
    env = ExperimentEnv(binary)
    _, info0 = env.reset(seed=0, options={"position": [60.0, 0, 0], "velocity": [0, 0, 0], "sun_angle": 0.0})
    points = deserno_points(100, R)
    expected = ((points @ np.array([60.0, 0, 0]) >= R**2) & (points[:, 0] > 0)).sum()
    assert info0["points_inspected"] == expected > 0
    _, reward, _, _, info1 = env.step(np.zeros(3))
    assert info1["reward_terms"]["observed_points"] == pytest.approx(0.1 * info1["points_inspected"])
    _, _, _, _, info2 = env.step(np.zeros(3))
    new = info2["points_inspected"] - info1["points_inspected"]
    assert info2["reward_terms"]["observed_points"] == pytest.approx(0.1 * new)


def test_reward_is_the_sum_of_named_terms(binary):
    env = make_env(binary, num_envs=16, seed=0)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(50):
        _, reward, _, _, info = env.step(rng.uniform(-1, 1, (16, 3)))
        terms = info["reward_terms"]
        np.testing.assert_allclose(reward, terms["observed_points"] + terms["delta_v"] + terms["crash"])
        np.testing.assert_allclose(terms["delta_v"], -0.001 * info["delta_v"])


def test_delta_v_is_l1_thrust_over_mass_times_dt(binary):
    env = ExperimentEnv(binary)
    env.reset(seed=0, options={"position": [60.0, 0, 0], "velocity": [0, 0, 0]})
    _, _, _, _, info = env.step(np.array([0.5, -0.25, 1.0]))
    assert info["delta_v"] == pytest.approx(1.75 / 12.0 * 10.0)


def test_thruster_deadband_fires_only_commands_at_or_above_it():
    """Axes below the deadband give no force and cost no delta-V; the others pass unchanged."""
    experiment = load_experiment(BINARY, ["env.actuators.thrusters.deadband=0.1"])
    env = make_env(experiment, num_envs=2, seed=0)
    env.reset(seed=0, options={"position": [60.0, 0, 0], "velocity": [0, 0, 0]})
    _, _, _, _, info = env.step(np.array([[0.05, -0.1, 0.5], [-0.099, 2.0, 0.0]]))
    np.testing.assert_allclose(info["delta_v"], np.array([0.6, 1.0]) / 12.0 * 10.0)
    with pytest.raises(ExperimentError, match="less than 1"):
        load_experiment(BINARY, ["env.actuators.thrusters.deadband=1.0"])


def test_ramp_deadband_grows_from_zero_at_the_edge_to_full_thrust():
    experiment = load_experiment(BINARY, ["env.actuators.thrusters.deadband=0.2",
                                          "env.actuators.thrusters.deadband_shape=ramp"])
    env = make_env(experiment, num_envs=1, seed=0)
    env.reset(seed=0, options={"position": [60.0, 0, 0], "velocity": [0, 0, 0]})
    _, _, _, _, info = env.step(np.array([[0.1, -0.6, 1.0]]))  # |force| = 0, 0.5, 1 N
    np.testing.assert_allclose(info["delta_v"], np.array([1.5]) / 12.0 * 10.0)
    with pytest.raises(ExperimentError, match="step"):
        load_experiment(BINARY, ["env.actuators.thrusters.deadband_shape=smooth"])


def test_deadband_is_the_controllers_output_stage_on_the_papers_thrusters(binary):
    """A policy in an env with a deadband flies exactly as the same policy followed by the
    deadband in the paper's env (no deadband): the plant is unchanged."""
    with_deadband = make_env(load_experiment(BINARY, ["env.actuators.thrusters.deadband=0.2"]), num_envs=8, seed=3)
    paper = make_env(binary, num_envs=8, seed=3)
    policy = lambda obs: np.tanh(obs[:, 3:6] * 3.0 - obs[:, 0:3])  # noqa: E731  any state feedback
    obs_a, _ = with_deadband.reset(seed=3)
    obs_b, _ = paper.reset(seed=3)
    cut = 0
    for _ in range(200):
        a = policy(obs_a)
        cut += int((np.abs(a) < 0.2).sum())
        obs_a, r_a, done_a, _, _ = with_deadband.step(a)
        obs_b, r_b, done_b, _, _ = paper.step(np.where(np.abs(a) < 0.2, 0.0, a))
        np.testing.assert_array_equal(obs_a, obs_b)
        np.testing.assert_array_equal(r_a, r_b)
        np.testing.assert_array_equal(done_a, done_b)
    assert cut > 100  # the deadband did cut commands


def test_delta_v_weight_set_at_run_time_on_all_copies(binary):
    env = make_env(binary, num_envs=4, seed=0)
    env.reset(seed=0)
    env.set_parameter("rewards.delta_v.weight", 0.05)
    assert env.get_parameter("env.rewards.delta_v.weight") == 0.05
    _, _, _, _, info = env.step(np.full((4, 3), 0.5))
    np.testing.assert_allclose(info["reward_terms"]["delta_v"], -0.05 * 1.5 / 12.0 * 10.0)
    with pytest.raises(ExperimentError, match="greater than or equal to 0"):
        env.set_parameter("rewards.delta_v.weight", -1.0)
    with pytest.raises(ExperimentError, match="cannot change this parameter"):
        env.set_parameter("rewards.delta_v.source", "sim.time")
    with pytest.raises(ExperimentError, match="no rewards entry"):
        env.set_parameter("rewards.fuel.weight", 0.1)


def test_crash_ends_with_penalty(binary):
    env = ExperimentEnv(binary)
    env.reset(seed=0, options={"position": [15.5, 0, 0], "velocity": [-0.1, 0, 0]})
    _, reward, term, trunc, info = env.step(np.zeros(3))
    assert term and not trunc and info["outcome"] == "crash"
    assert info["reward_terms"]["crash"] == -1.0


def test_lost_beyond_800_m(binary):
    env = ExperimentEnv(binary)
    env.reset(seed=0, options={"position": [799.5, 0, 0], "velocity": [0, 0, 0]})
    _, _, term, _, info = env.step(np.array([1.0, 0, 0]))
    assert term and info["outcome"] == "lost" and info["reward_terms"]["crash"] == 0.0


def test_timeout_is_a_truncation():
    experiment = load_experiment(BINARY, overrides=["env.dones.timeout.steps=5"])
    env = ExperimentEnv(experiment)
    env.reset(seed=0, options={"position": [80.0, 0, 0], "velocity": [0, 0, 0]})
    for step in range(1, 6):
        _, _, term, trunc, info = env.step(np.zeros(3))
        assert term is False and trunc == (step == 5)
    assert info["outcome"] == "timeout" and info["episode_step"] == 5


def test_success_when_every_point_is_inspected():
    """Two points, (+r, 0, 0) and (-r, 0, 0). The Sun turns half a circle per step (n dt = pi), and
    the deputy is launched from +x so that the closed-form CW motion puts it at -x one step later:
    it sees +x lit at reset and -x lit after the step."""
    n = np.pi / 10.0
    experiment = load_experiment(BINARY, overrides=["env.simulator.num_points=1", f"env.simulator.mean_motion={n!r}"])
    start, target = np.array([60.0, 0, 0]), np.array([-60.0, 0, 0])
    phi = np.stack([cw_free_motion(unit, n, 10.0) for unit in np.eye(6)], axis=1)
    velocity = np.linalg.solve(phi[:3, 3:], target - phi[:3, :3] @ start)
    env = ExperimentEnv(experiment)
    _, info = env.reset(seed=0, options={"position": start, "velocity": velocity, "sun_angle": 0.0})
    assert info["points_inspected"] == 1
    _, reward, term, trunc, info = env.step(np.zeros(3))
    np.testing.assert_allclose(info["position"], target, atol=1e-6)
    assert term and not trunc and info["outcome"] == "success" and info["points_inspected"] == 2
    assert info["reward_terms"]["observed_points"] == pytest.approx(0.2)


def test_sun_turns_at_minus_n(binary):
    env = ExperimentEnv(binary)
    env.reset(seed=0, options={"position": [60.0, 0, 0], "sun_angle": 0.005})
    _, _, _, _, info = env.step(np.zeros(3))
    assert info["sun_angle"] == pytest.approx(2 * np.pi + 0.005 - 0.01027)


def test_inspected_points_never_decrease(binary):
    env = make_env(binary, num_envs=32, seed=4)
    _, info = env.reset(seed=4)
    last = info["points_inspected"]
    rng = np.random.default_rng(1)
    for _ in range(200):
        _, _, term, trunc, info = env.step(rng.uniform(-1, 1, (32, 3)))
        restarted = info["episode_step"] == 0
        assert np.all(info["points_inspected"][~restarted] >= last[~restarted])
        last = info["points_inspected"]


def test_episode_metrics_at_the_end_match_a_step_by_step_tally():
    experiment = load_experiment(BINARY, overrides=["env.dones.timeout.steps=40"])
    env = ExperimentEnv(experiment)
    env.reset(seed=3, options={"position": [70.0, 0, 0], "velocity": [0, 0, 0]})
    rng = np.random.default_rng(0)
    total_reward = total_dv = 0.0
    term_sums: dict[str, float] = {}
    for step in range(1, 41):
        _, reward, term, trunc, info = env.step(rng.uniform(-0.2, 0.2, 3))
        total_reward += reward
        total_dv += info["delta_v"]
        for key, value in info["reward_terms"].items():
            term_sums[key] = term_sums.get(key, 0.0) + value
        assert ("episode" in info) == (term or trunc)
    episode = info["episode"]
    assert episode["l"] == 40 and episode["duration"] == 400.0  # gymnasium's r, l, t beside the metrics
    assert episode["r"] == pytest.approx(total_reward) and episode["delta_v"] == pytest.approx(total_dv)
    assert 0.0 <= episode["t"] < 60.0
    assert episode["inspected_fraction"] == info["inspected_fraction"]
    # every reward term, summed over the episode under reward_<key>, without any YAML for it
    assert set(term_sums) == {c.key for c in experiment.section("rewards")}
    for key, total in term_sums.items():
        assert episode[f"reward_{key}"] == pytest.approx(total)


def test_first_episodes_are_the_same_starts_every_call(binary):
    from corl_inspect.rollout import first_episodes

    zero = lambda obs: np.zeros((len(obs), 3))  # noqa: E731
    a = first_episodes(binary, 4, seed=9, policy=zero)
    b = first_episodes(binary, 4, seed=9, policy=zero)
    assert a == b and [r["copy"] for r in a] == [0, 1, 2, 3]


def test_action_magnitude_shares_split_the_l1_sum_by_command_size():
    from scripts.action_magnitudes import shares

    actions = np.array([[0.005, -0.02, 0.5], [1.0, -0.0, 0.075]])
    np.testing.assert_allclose(shares(actions), np.array([0.005, 0.02, 0.075, 0.0, 1.5]) / 1.6)


@pytest.mark.parametrize("above", [0.0, 0.5])
def test_signal_above_ends_the_episode_on_the_first_step_the_signal_exceeds_its_bound(above):
    """The wall of tuned_binary_rta_shadow_wall: each episode ends, terminal and with its -1, on
    the first step whose proposed correction (read from info, the raw signal) exceeds `above`,
    and not before; switched off (the evaluations), it never fires."""
    path = EXPERIMENTS / "tuned_binary_rta_shadow_wall.yaml"
    wall = [f"env.dones.unsafe.above={above}", "env.info.proposed=rta.proposed_correction"]
    env = make_env(load_experiment(path, wall), num_envs=16, seed=3)
    env.reset(seed=3)
    rng, ended, resetting = np.random.default_rng(3), 0, np.zeros(16, dtype=bool)
    for _ in range(40):
        _, _, terminated, truncated, info = env.step(rng.normal(0, 0.2, (16, 3)))
        stepped = ~resetting  # gymnasium's next-step autoreset: a copy that ended only restarts now
        exceeds = info["proposed"] > above
        unsafe = info["outcome"] == "unsafe"
        earlier = np.isin(info["outcome"], ["crash", "lost", "success"])  # named first where both fire
        np.testing.assert_array_equal(unsafe[stepped], (exceeds & ~earlier)[stepped])
        assert terminated[unsafe].all() and not truncated[unsafe].any()
        # paid wherever the done fires, also where an earlier done names the outcome
        np.testing.assert_array_equal(info["reward_terms"]["unsafe"], np.where(exceeds & stepped, -1.0, 0.0))
        ended += unsafe.sum()
        resetting = terminated | truncated
    assert ended > 0
    off = make_env(load_experiment(path, [*wall, "env.dones.unsafe.enabled=false"]), num_envs=16, seed=3)
    off.reset(seed=3)
    rng = np.random.default_rng(3)
    for _ in range(40):
        _, _, _, _, info = off.step(rng.normal(0, 0.2, (16, 3)))
        assert not (info["outcome"] == "unsafe").any()


def test_signal_above_refuses_a_nan_bound():
    with pytest.raises(ExperimentError, match="above"):
        make_env(load_experiment(EXPERIMENTS / "tuned_binary_rta_shadow_wall.yaml", ["env.dones.unsafe.above=.nan"]))
