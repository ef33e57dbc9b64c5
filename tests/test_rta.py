"""The inspection RTA filter: its guarantee, its QP, its identity, and whole episodes that
would show any violation, checked from the raw state (not from the filter's own flags)."""
import numpy as np
import pytest

from corl_inspect import ExperimentError, load_experiment, make_env
from plugins.inspection.rta_model import ROWS
from plugins.inspection.rta_qp import nearest_allowed
from tests.conftest import EXPERIMENTS

RTA = EXPERIMENTS / "rta_binary.yaml"
R_CRASH, R_LOST, V0, V1, U_MAX = 15.0, 800.0, 0.2, 0.002054, 1.0


@pytest.fixture(scope="module")
def model():
    return make_env(RTA).pipeline.filters[0].plugin.model


def shell_states(model, count, rng):
    """States of the safe set, many near each of its walls: radii near 15 and 800 m, speeds near
    the limit, any directions."""
    kind = rng.integers(0, 3, count)
    r = np.select([kind == 0, kind == 1], [rng.uniform(15, 40, count), rng.uniform(760, 800, count)],
                  rng.uniform(15, 800, count))
    direction = rng.normal(size=(count, 3))
    heading = rng.normal(size=(count, 3))
    speed = model.speed_limit(r) * rng.uniform(0, 1, count) ** 0.2
    x = np.hstack([r[:, None] * direction / np.linalg.norm(direction, axis=1, keepdims=True),
                   speed[:, None] * heading / np.linalg.norm(heading, axis=1, keepdims=True)])
    return x[model.in_safe_set(x)]


def test_the_constants_of_the_paper_certify_the_safe_set(model):
    certificate = model.certificate()
    assert len(certificate) == 8 and min(certificate.values()) > 0, certificate
    assert (model.crash_radius, model.lost_radius, model.max_thrust) == (R_CRASH, R_LOST, U_MAX)  # from the file


def test_the_speed_limit_grows_by_2n_of_the_simulator_unless_the_file_says_otherwise(model):
    """v1 is not a second copy of the mean motion in the file: 2n of the simulator it guards,
    following a changed n; an explicit `speed_limit.per_distance` is the filter's own constant."""
    assert model.speed_per_distance == 2 * 0.001027 == V1
    faster = make_env(load_experiment(RTA, ["env.simulator.mean_motion=0.0011"])).pipeline.filters[0].plugin.model
    assert faster.speed_per_distance == 2 * 0.0011
    own = make_env(load_experiment(RTA, ["env.filters.rta.speed_limit.per_distance=0.003"])).pipeline.filters[0].plugin
    assert own.model.speed_per_distance == 0.003


def test_from_every_safe_state_the_backup_meets_every_constraint_and_stays_safe(model):
    """The invariance argument, checked on 300,000 states crowded at the walls of the safe set."""
    rng = np.random.default_rng(1)
    x = np.concatenate([shell_states(model, 250_000, rng) for _ in range(2)])
    assert len(x) > 200_000
    a, c, centre, radius = model.constraint_rows(x)
    backup = model.backup(x)
    slack = np.einsum("eij,ej->ei", a, backup) - c
    worst = slack.max(axis=0)
    assert (worst <= 0).all(), dict(zip(ROWS, worst))
    assert (np.linalg.norm(backup - centre, axis=1) <= radius).all()
    assert model.in_safe_set(x @ model.phi.T + backup @ model.gamma.T).all()


def test_an_allowed_command_keeps_the_next_state_in_the_safe_set(model):
    """Soundness: the nearest allowed command to any desired one leads into the safe set."""
    rng = np.random.default_rng(2)
    x = shell_states(model, 100_000, rng)
    desired = rng.uniform(-1, 1, (len(x), 3))
    force, status = nearest_allowed(desired, *model.constraint_rows(x))
    assert (status >= 0).all()
    assert model.in_safe_set(x @ model.phi.T + np.clip(force, -1, 1) @ model.gamma.T).all()


def test_every_start_of_the_paper_lies_in_the_safe_set(model):
    """docs/safety.md's premise for the guarantee from the first step: 200,000 starts drawn as the
    simulator draws them (rta_binary's initial conditions) are all in S."""
    from plugins.inspection.initial_conditions import sample_initial_conditions

    initial = load_experiment(RTA).simulator.params.initial
    position, velocity, _ = sample_initial_conditions(np.random.default_rng(7), 200_000, initial.radius,
                                                      initial.speed, initial.sun_angle)
    x = np.hstack([position, velocity])
    margins = {k: float(v.min()) for k, v in model.safe_set_margins(x).items()}
    assert model.in_safe_set(x).all() and min(margins.values()) > 0, margins


def independent_qp(a, c, centre, radius, desired):
    """Per state, (the nearest allowed force by Clarabel (interior point), polished by SciPy's
    SLSQP where it is not within 1e-7 of `near`, or None where Clarabel finds no allowed force)."""
    clarabel = pytest.importorskip("clarabel")
    from scipy import sparse
    from scipy.optimize import minimize

    settings = clarabel.DefaultSettings()
    settings.verbose = False
    for key in ("tol_gap_abs", "tol_gap_rel", "tol_feas"):
        setattr(settings, key, 1e-12)
    cones = [clarabel.NonnegativeConeT(len(ROWS)), clarabel.SecondOrderConeT(4)]

    def solve(e: int, near: np.ndarray):
        rows = sparse.csc_matrix(np.vstack([a[e], np.zeros((1, 3)), -np.eye(3)]))
        b = np.concatenate([c[e], [radius[e]], -centre[e]])
        solution = clarabel.DefaultSolver(sparse.csc_matrix(np.eye(3)), -desired[e], rows, b, cones, settings).solve()
        if "Infeasible" in str(solution.status):
            return None
        reference = np.array(solution.x)
        if np.abs(reference - near).max() > 1e-7:
            constraints = [{"type": "ineq", "fun": lambda u: c[e] - a[e] @ u, "jac": lambda u: -a[e]},
                           {"type": "ineq", "fun": lambda u: radius[e] ** 2 - np.sum((u - centre[e]) ** 2),
                            "jac": lambda u: -2 * (u - centre[e])}]
            reference = minimize(lambda u: np.sum((u - desired[e]) ** 2), reference, method="SLSQP",
                                 jac=lambda u: 2 * (u - desired[e]), constraints=constraints,
                                 options={"ftol": 1e-16, "maxiter": 200}).x
        return reference

    return solve


def test_the_compiled_unit_rows_are_numpys_normalisation_to_the_bit():
    """The QP's rows to unit normals (`_unit_rows`, inside the compiled solve) against numpy's
    `a / np.linalg.norm(a)`, `c / norm` on random rows over 600 orders of magnitude, with rows of
    no normal (zero, below 1e-300, NaN) met by every command and `0 <= c` for c < 0 or NaN void."""
    from plugins.inspection.rta_qp import _unit_rows

    rng = np.random.default_rng(5)
    a = rng.normal(size=(4000, 16, 3)) * 10.0 ** rng.uniform(-300, 300, (4000, 16, 1))
    c = rng.normal(size=(4000, 16)) * 10.0 ** rng.uniform(-300, 300, (4000, 16))
    a[::7, 3], a[1::7, 5] = 0.0, 1e-301  # no normal
    a[2::7, 9, 1], c[3::7, 2], c[::7, 3] = np.nan, np.nan, -1.0
    c[1::14, 5] = np.nan  # a row with no normal and c NaN: void
    with np.errstate(over="ignore", invalid="ignore"):  # rows near 1e300 overflow to inf, as in the kernel
        norm = np.linalg.norm(a, axis=2)
        degenerate = ~(norm > 1e-300)
        safe = np.where(degenerate, 1.0, norm)
        expected_a = np.where(degenerate[..., None], np.array([1.0, 0.0, 0.0]), a / safe[..., None])
        expected_c = np.where(degenerate, 1e300, c / safe)
    expected_void = (degenerate & ~(c >= 0)).any(axis=1)
    a_unit, c_unit = np.empty((16, 3)), np.empty(16)
    for e in range(len(a)):
        void = _unit_rows(a[e], c[e], a_unit, c_unit)
        assert void == expected_void[e]
        assert np.array_equal(a_unit, expected_a[e], equal_nan=True) and np.array_equal(c_unit, expected_c[e], equal_nan=True)
    assert 0 < expected_void.sum() < len(a) and degenerate.sum() > 1000


def test_the_qp_agrees_with_an_independent_solver_on_10000_states(model):
    """Inside the safe set (where an allowed force always exists), to 1e-6."""
    rng = np.random.default_rng(3)
    x = shell_states(model, 40_000, rng)[:10_000]
    assert len(x) == 10_000
    desired = np.where(rng.random((len(x), 1)) < 0.8, rng.uniform(-1.5, 1.5, (len(x), 3)),
                       rng.uniform(-0.2, 0.2, (len(x), 3)))
    rows = model.constraint_rows(x)
    ours, status = nearest_allowed(desired, *rows)
    assert (status == 0).sum() > 7_000 and (status == 1).sum() > 500  # both paths exercised
    solve = independent_qp(*rows, desired)
    worst = max(float(np.abs(solve(e, ours[e]) - ours[e]).max()) for e in range(len(x)))
    assert worst < 1e-6


def test_outside_the_safe_set_the_qp_agrees_on_which_states_have_an_allowed_force(model):
    """2,000 states outside S (too fast, or beyond a wall): where the QP finds no allowed force
    Clarabel proves there is none, and elsewhere the two agree to 1e-6."""
    rng = np.random.default_rng(11)
    r = rng.uniform(10, 820, 6000)
    direction, heading = rng.normal(size=(6000, 3)), rng.normal(size=(6000, 3))
    speed = model.speed_limit(r) * rng.uniform(0.5, 1.6, 6000)
    x = np.hstack([r[:, None] * direction / np.linalg.norm(direction, axis=1, keepdims=True),
                   speed[:, None] * heading / np.linalg.norm(heading, axis=1, keepdims=True)])
    x = x[~model.in_safe_set(x)][:2000]
    assert len(x) == 2000
    desired = rng.uniform(-1.5, 1.5, (len(x), 3))
    rows = model.constraint_rows(x)
    ours, status = nearest_allowed(desired, *rows)
    assert (status < 0).sum() > 200 and (status >= 0).sum() > 1000  # both cases exercised
    solve = independent_qp(*rows, desired)
    references = [solve(e, ours[e]) for e in range(len(x))]
    assert [ref is None for ref in references] == list(status < 0)
    worst = max(float(np.abs(ref - ours[e]).max()) for e, ref in enumerate(references) if ref is not None)
    assert worst < 1e-6


def test_far_from_every_constraint_the_filter_is_the_identity(model):
    """100 to 700 m out, at most half the speed limit and 0.4 m/s (braking then takes under half
    the thrust), and commands of at most 0.05 N: passed on unchanged."""
    rng = np.random.default_rng(4)
    count = 20_000
    r = rng.uniform(100, 700, count)
    direction = rng.normal(size=(count, 3))
    heading = rng.normal(size=(count, 3))
    speed = np.minimum(0.5 * model.speed_limit(r), 0.4) * rng.random(count)
    x = np.hstack([r[:, None] * direction / np.linalg.norm(direction, axis=1, keepdims=True),
                   speed[:, None] * heading / np.linalg.norm(heading, axis=1, keepdims=True)])
    desired = rng.uniform(-0.05, 0.05, (count, 3))
    force, status = nearest_allowed(desired, *model.constraint_rows(x))
    assert (status == 1).all()
    np.testing.assert_array_equal(force, desired)  # bit for bit


def test_near_the_walls_a_safe_command_passes_the_filter_unchanged(model):
    """The filter as the env runs it, on states crowded at the walls of S: every force of the
    thrusters whose next state is in S comes out bit for bit, flagged as no intervention; every
    other one is replaced."""
    rng = np.random.default_rng(6)
    x = shell_states(model, 12_000, rng)[:4000]
    env = make_env(load_experiment(RTA), num_envs=len(x), seed=0)
    env.reset(seed=0, options={"position": x[:, :3], "velocity": x[:, 3:]})
    action = rng.uniform(-1, 1, (len(x), 3)) * rng.random((len(x), 1)) ** 3  # from gentle to full thrust
    env.step(action)
    desired, out = env.pipeline.last_signals["thrusters"]["force"], env.pipeline.last_signals["rta"]
    safe = model.in_safe_set(x @ model.phi.T + desired @ model.gamma.T)
    assert 500 < safe.sum() < len(x) - 500  # both kinds, near the walls
    np.testing.assert_array_equal(out["force"][safe], desired[safe])
    assert not out["intervened"][safe].any() and out["intervened"][~safe].all()
    assert (out["force"][~safe] != desired[~safe]).any(axis=1).all()


def toward(obs):  # full thrust at the chief: the position is the first slice of the observation
    p = obs[:, :3]
    return -p / np.abs(p).max(axis=1, keepdims=True)


def away(obs):
    return -toward(obs)


def along_velocity(obs):
    v = obs[:, 3:6] + 1e-9
    return v / np.abs(v).max(axis=1, keepdims=True)


def random_thrust(seed):
    rng = np.random.default_rng(seed)
    return lambda obs: rng.uniform(-1, 1, (len(obs), 3))


def dynamics_only(*overrides):
    """rta_binary without the camera and what reads it: the filter and the constraints concern the
    dynamics alone, and the episodes run several times faster. The paper's starts and time limit."""
    data = load_experiment(RTA, list(overrides)).to_plain()
    env = data["env"]
    for section, keys in {"sensors": ("camera", "cluster"), "observation": ("inspected", "cluster"),
                          "dones": ("success",), "rewards": ("observed_points",)}.items():
        for key in keys:
            del env[section][key]
    env["info"] = {k: v for k, v in env["info"].items() if not v.startswith("camera.")}
    data["metrics"] = {k: m for k, m in data["metrics"].items() if m["info"] in env["info"]}
    data["report"] = {}
    data.pop("training"), data.pop("algorithm")
    return load_experiment(data)


def violations(env, policy, options=None, max_steps=None):
    """Run one episode in every copy; count the steps (each copy's, start included) where the raw
    state breaks an enforced constraint, the force leaves the box, or the episode crashes or is
    lost. Returns (violations, episodes, steps checked)."""
    obs, _ = env.reset(seed=0, options=options)
    pending = np.ones(env.num_envs, dtype=bool)
    bad, checked, steps = 0, 0, 0

    def check(mask):
        sim = env.pipeline.last_signals["sim"]
        p, v = sim["position"][mask], sim["velocity"][mask]
        distance = np.linalg.norm(p, axis=1)
        speed_ok = np.linalg.norm(v, axis=1) <= V0 + V1 * distance
        return int((~((distance >= R_CRASH) & (distance <= R_LOST) & speed_ok)).sum()), int(mask.sum())

    count, n = check(pending)
    bad, checked = bad + count, checked + n
    while pending.any() and (max_steps is None or steps < max_steps):
        obs, _, terminated, truncated, info = env.step(policy(obs))
        steps += 1
        force = env.pipeline.last_signals["rta"]["force"]
        bad += int((np.abs(force[pending]) > U_MAX).any(axis=1).sum())
        ended = (terminated | truncated) & pending
        bad += int(np.isin(info["outcome"][ended], ["crash", "lost"]).sum())
        # every copy that ran this step, its last step included (autoreset is the next step's)
        count, n = check(pending)
        bad, checked = bad + count, checked + n
        pending &= ~ended
    return bad, env.num_envs, checked


@pytest.mark.parametrize("policy", [random_thrust(0), toward, away, along_velocity],
                         ids=["random", "toward_chief", "away_from_chief", "along_velocity"])
def test_2500_whole_episodes_per_policy_break_no_constraint(policy):
    """10,000 whole episodes from the paper's initial conditions over the four policies."""
    env = make_env(dynamics_only(), num_envs=2500, seed=0)
    bad, episodes, checked = violations(env, policy)
    assert episodes == 2500 and checked > 2500 * 50
    assert bad == 0


def test_starts_on_the_edge_of_the_safe_set_break_no_constraint(model):
    rng = np.random.default_rng(5)
    x = shell_states(model, 30_000, rng)
    margins = np.stack(list(model.safe_set_margins(x).values())).min(axis=0)
    edge = x[np.argsort(margins)[:1000]]  # the thousand states closest to a wall of the set
    assert np.stack(list(model.safe_set_margins(edge).values())).min(axis=0).max() < 0.05
    env = make_env(dynamics_only("env.dones.timeout.steps=200"), num_envs=len(edge), seed=0)
    for policy in (toward, away, along_velocity, random_thrust(1)):
        bad, _, checked = violations(env, policy, options={"position": edge[:, :3], "velocity": edge[:, 3:]})
        assert bad == 0 and checked > 1000 * 100


def test_outside_the_safe_set_it_recovers_where_it_can_and_brakes_where_it_cannot(model):
    """Starts too fast for their distance: there the constraints, which suffice for the next state
    to be safe from any state, may still admit a command (then it is back in the safe set after
    one step); where none is left the filter brakes as hard as the box allows. Both are flagged."""
    env = make_env(RTA, num_envs=3, seed=0)
    start = {"position": [[40.0, 0, 0], [60.0, 0, 0], [16.0, 0, 0]],
             "velocity": [[-0.6, 0, 0], [0.0, 0.1, 0], [-1.5, 0, 0]]}
    x = np.hstack([start["position"], start["velocity"]])
    assert list(model.in_safe_set(x)) == [False, True, False]
    env.reset(seed=0, options=start)
    _, _, _, _, info = env.step(np.array([[-1.0, 0, 0], [0.0, 0, 0], [-1.0, 0, 0]]))
    signals = env.pipeline.last_signals["rta"]
    assert list(signals["outside"]) == [True, False, True] and signals["intervened"][[0, 2]].all()
    assert model.in_safe_set(np.hstack([info["position"], info["velocity"]]))[:2].all()  # recovered in one step
    np.testing.assert_allclose(signals["force"][2], np.clip(model.brake(x[2:]), -1, 1)[0])  # no command left: brake


def test_a_command_whose_next_state_is_safe_passes_the_plugin_unchanged():
    """Starts 200-400 m out at 0.05 m/s, small commands for 30 steps: never touched. (From the paper's own starts
    some copies must slow down at once: 0.3 m/s inward at 50 m is over the limit 3 m further in.)"""
    rng = np.random.default_rng(6)
    direction = rng.normal(size=(64, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    env = make_env(RTA, num_envs=64, seed=0)
    env.reset(seed=0, options={"position": rng.uniform(200, 400, (64, 1)) * direction,
                               "velocity": 0.05 * np.roll(direction, 1, axis=1)})
    for _ in range(30):
        desired = rng.uniform(-0.02, 0.02, (64, 3))
        _, _, _, _, info = env.step(desired)
        np.testing.assert_array_equal(env.pipeline.last_signals["rta"]["force"], desired)
        assert not info["rta_intervened"].any() and not info["rta_correction"].any()


def test_the_filter_joins_any_experiment_from_its_file_and_can_be_switched_off():
    """`--set env.filters=@experiments/parts/rta.yaml` (evaluating a policy trained without it) and
    `--set env.filters.rta.enabled=false` (a policy trained with it, alone): the same plant."""
    added = load_experiment(EXPERIMENTS / "inspection_binary.yaml", [f"env.filters=@{EXPERIMENTS / 'parts/rta.yaml'}"])
    assert added.to_plain()["env"] == load_experiment(RTA).to_plain()["env"]
    with pytest.raises(ExperimentError, match="file not found"):
        load_experiment(RTA, ["env.filters=@no/such/file.yaml"])
    outcomes = {}
    for enabled in (True, False):
        env = make_env(load_experiment(RTA, [f"env.filters.rta.enabled={str(enabled).lower()}"]), num_envs=50, seed=0)
        obs, _ = env.reset(seed=0)
        seen = set()
        for _ in range(200):
            obs, _, terminated, truncated, info = env.step(toward(obs))
            seen |= set(info["outcome"][terminated | truncated])
        outcomes[enabled] = seen
    assert "crash" in outcomes[False] and "crash" not in outcomes[True]


def test_the_compiled_rows_are_the_models_rows(model):
    from plugins.inspection.rta_rows_kernel import constraint_rows_compiled

    x = shell_states(model, 100_000, np.random.default_rng(7))
    x = np.concatenate([x, np.random.default_rng(8).normal(0, 300, (2000, 6))])  # and states outside the set
    for reference, compiled in zip(model.constraint_rows(x), constraint_rows_compiled(model, x)):
        np.testing.assert_allclose(compiled, reference, rtol=1e-12, atol=1e-9)


def test_a_row_without_a_normal_is_no_loophole(model):
    """At the origin the rows' directions are undefined: the solver must not count them as met."""
    x = np.zeros((1, 6))
    force, status = nearest_allowed(np.array([[0.3, 0.0, 0.0]]), *model.constraint_rows(x))
    assert status[0] == -1
