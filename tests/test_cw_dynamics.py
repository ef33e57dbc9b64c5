"""The exact CW step against independent references: a tight ODE integration and the closed form."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from plugins.inspection.cw_dynamics import cw_free_motion, cw_matrices, cw_step, zero_order_hold

N, MASS, DT = 0.001027, 12.0, 10.0


def random_states(rng, count):
    return np.concatenate([rng.uniform(-100, 100, (count, 3)), rng.uniform(-0.3, 0.3, (count, 3))], axis=1)


def test_matrices_have_the_cw_terms():
    a, b = cw_matrices(N, MASS)
    assert a[3, 0] == 3 * N**2 and a[3, 4] == 2 * N and a[4, 3] == -2 * N and a[5, 2] == -(N**2)
    np.testing.assert_array_equal(a[:3, 3:], np.eye(3))
    np.testing.assert_array_equal(b[3:], np.eye(3) / MASS)


def test_free_motion_matches_closed_form_over_an_episode():
    rng = np.random.default_rng(0)
    ad, bd = zero_order_hold(*cw_matrices(N, MASS), DT)
    x0 = random_states(rng, 16)
    x = x0.copy()
    for _ in range(1224):
        x = cw_step(x, np.zeros((16, 3)), ad, bd)
    expected = np.stack([cw_free_motion(s, N, 1224 * DT) for s in x0])
    np.testing.assert_allclose(x[:, :3], expected[:, :3], rtol=0, atol=1e-7)
    np.testing.assert_allclose(x[:, 3:], expected[:, 3:], rtol=0, atol=1e-10)


def test_thrusting_matches_tight_ode_integration_over_an_episode():
    rng = np.random.default_rng(1)
    a, b = cw_matrices(N, MASS)
    ad, bd = zero_order_hold(a, b, DT)
    steps = 1224
    x = random_states(rng, 1)
    forces = rng.uniform(-1, 1, (steps, 3))
    reference = x[0].copy()
    for k in range(steps):
        x = cw_step(x, forces[k][None], ad, bd)
        sol = solve_ivp(lambda t, s, u=forces[k]: a @ s + b @ u, (0, DT), reference, method="DOP853",
                        rtol=1e-12, atol=1e-12)
        reference = sol.y[:, -1]
    # about 160 km travelled under full random thrust; agreement to a micrometre
    np.testing.assert_allclose(x[0, :3], reference[:3], rtol=0, atol=1e-6)
    np.testing.assert_allclose(x[0, 3:], reference[3:], rtol=0, atol=1e-9)


def test_batch_step_equals_row_by_row_step():
    rng = np.random.default_rng(2)
    ad, bd = zero_order_hold(*cw_matrices(N, MASS), DT)
    x, u = random_states(rng, 64), rng.uniform(-1, 1, (64, 3))
    rows = np.stack([ad @ x[i] + bd @ u[i] for i in range(64)])
    np.testing.assert_allclose(cw_step(x, u, ad, bd), rows, rtol=1e-14, atol=1e-12)


def test_compiled_delta_v_equals_its_numpy_statement_to_the_bit():
    """The simulator's delta-V per step, (|Fx| + |Fy|) + |Fz| over the mass times the step, in
    one compiled pass: bit for bit the numpy statement, on strided and contiguous forces, signed
    zeros and magnitudes far from the thrusters'."""
    from plugins.inspection.simulator import delta_v_rows, delta_v_rows_reference

    rng = np.random.default_rng(5)
    forces = rng.uniform(-1.0, 1.0, (10_000, 6))
    for force in (forces[:, :3], np.ascontiguousarray(forces[:, 3:]), forces[:, :3] * 1e-300, forces[:, :3] * 1e300,
                  np.array([[-0.0, 0.0, -0.0], [1.0, -1.0, 0.5]]), forces[:0, :3]):
        for mass, step in ((12.0, 10.0), (0.3, 0.1)):
            assert delta_v_rows(force, mass, step).tobytes() == delta_v_rows_reference(force, mass, step).tobytes()


def test_the_simulator_hands_out_position_and_velocity_as_contiguous_copies_of_its_state():
    """`state_halves`: the (E, 3) halves of the (E, 6) states bit for bit, each C-contiguous, a
    new pair for every state (an array handed out before keeps its values after a step)."""
    import corl_inspect
    from plugins.inspection.simulator import state_halves
    from tests.conftest import BINARY

    rng = np.random.default_rng(6)
    for rows in (0, 1, 3, 1024):
        x = random_states(rng, rows) * rng.choice([1.0, -0.0, 1e-300], (rows, 6))
        position, velocity = state_halves(x)
        assert position.flags.c_contiguous and velocity.flags.c_contiguous
        assert position.tobytes() == x[:, :3].copy().tobytes() and velocity.tobytes() == x[:, 3:].copy().tobytes()
    env = corl_inspect.make_env(BINARY, num_envs=4, seed=0)
    env.reset(seed=0)
    sim = env.pipeline.simulator
    before = sim.state
    kept = before["position"].copy()
    env.step(np.ones((4, 3)))
    after = sim.state
    assert before["position"].tobytes() == kept.tobytes() and after["position"] is not before["position"]
    np.testing.assert_array_equal(after["velocity"], sim._x[:, 3:])


def test_the_simulators_clocks_pass_equals_its_statements_to_the_bit(monkeypatch):
    """After a step the Sun angle, its direction, the delta-V and the clock come from one
    compiled pass (`clocks.advanced_clocks`): bit for bit the statements it replaces (wrap of the
    turned angle, (cos, sin, 0) of it, the delta-V row pass, the clock's add), on angles across
    and far outside [0, 2 pi), signed zeros and forces far from the thrusters'; anything but
    float64 (E, 3) forces, or a pass whose trigonometry is one bit off numpy's on this machine,
    leaves it to those statements (None)."""
    from plugins.inspection import clocks
    from plugins.inspection.simulator import delta_v_rows_reference
    from plugins.inspection.sun import sun_direction_reference, wrap_angle_reference

    here = clocks.compiled_clocks_match()  # False where numpy's cos or sin round otherwise (an AVX-512 numpy)
    rng = np.random.default_rng(12)
    e = 5_000
    edges = np.array([0.0, -0.0, 2 * np.pi, np.nextafter(2 * np.pi, 0), 0.0102, 0.0103, -1e-300, 1e300])
    for angle in (rng.uniform(0.0, 2 * np.pi, e), rng.uniform(-50.0, 50.0, e), edges):
        force = rng.uniform(-1.0, 1.0, (angle.shape[0], 3)) * rng.choice([1.0, -0.0, 1e-300, 1e200], (angle.shape[0], 3))
        time = rng.uniform(0.0, 1e4, angle.shape[0])
        for turn, mass, step in ((N * DT, MASS, DT), (0.0, 0.3, 0.1)):
            got = clocks.advanced_clocks(angle, turn, force, mass, step, time)
            if not here:
                assert got is None  # the simulator runs the statements themselves
                continue
            wrapped = wrap_angle_reference(angle - turn)
            expected = (wrapped, sun_direction_reference(wrapped), delta_v_rows_reference(force, mass, step), time + step)
            for value, reference in zip(got, expected):
                assert value.tobytes() == reference.tobytes()
    angle, force, time = rng.uniform(0, 6, 3), rng.uniform(-1, 1, (3, 3)), np.zeros(3)
    assert clocks.advanced_clocks(angle, 0.01, force.astype(np.float32), 1.0, 1.0, time) is None
    assert clocks.advanced_clocks(angle, 0.01, force[:2], 1.0, 1.0, time) is None
    real = clocks._advance

    def one_bit_off(*args):
        real(*args)
        args[7][::9, 1] = np.nextafter(args[7][::9, 1], np.inf)  # the direction's sines

    monkeypatch.setattr(clocks, "_advance", one_bit_off)
    clocks.compiled_clocks_match.cache_clear()
    try:
        assert clocks.compiled_clocks_match() is False
        assert clocks.advanced_clocks(angle, 0.01, force, 1.0, 1.0, time) is None
    finally:
        clocks.compiled_clocks_match.cache_clear()


def test_the_simulator_steps_the_same_with_and_without_its_clocks_pass(monkeypatch):
    """Seeded rollouts (restarts included) give the same observations, rewards and info with the
    clocks pass and with the statements it replaces."""
    import corl_inspect
    from plugins.inspection import clocks
    from tests.conftest import BINARY

    def rollout():
        env = corl_inspect.make_env(BINARY, num_envs=3, seed=0)
        obs, _ = env.reset(seed=4)
        out = [obs.tobytes()]
        actions = np.random.default_rng(4).uniform(-1, 1, (300, 3, 3))
        for a in actions:
            obs, reward, terminated, truncated, info = env.step(a)
            out += [obs.tobytes(), reward.tobytes(), info["time"].tobytes(), info["sun_direction"].tobytes(),
                    info["delta_v"].tobytes()]
        return out

    if not clocks.compiled_clocks_match():
        pytest.skip("the clocks pass's trigonometry is not numpy's on this machine: the statements always run")
    with_pass = rollout()
    monkeypatch.setattr(clocks, "compiled_clocks_match", lambda: False)
    assert rollout() == with_pass
