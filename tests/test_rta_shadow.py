"""The RTA filter's shadow modes: the plant gets the policy's own force, the filter says what it
would have done; `shadow_fraction` flies a share of whole episodes that way."""
import numpy as np
import pytest

from corl_inspect import ExperimentError, load_experiment, make_env
from tests.conftest import EXPERIMENTS
from tests.test_rta import RTA, dynamics_only, toward


def test_in_shadow_mode_the_plant_gets_the_policys_force_and_the_filter_says_what_it_would_do():
    """Shadow mode moves every copy exactly as with the filter switched off, reports no intervention,
    and its `proposed_correction` is the correction the guarding filter makes from the same state."""
    def env_with(*overrides):
        env = make_env(load_experiment(RTA, list(overrides)), num_envs=50, seed=0)
        return env, env.reset(seed=0)[0]

    (shadow, obs_s), (off, obs_o), (guard, obs_g) = (env_with("env.filters.rta.shadow=true"),
                                                     env_with("env.filters.rta.enabled=false"), env_with())
    np.testing.assert_array_equal(obs_s, obs_g)
    shadow.step(toward(obs_s))
    guard.step(toward(obs_g))  # the same state before the step: the same nearest allowed force
    proposed = shadow.pipeline.last_signals["rta"]["proposed_correction"]
    assert (proposed > 0).sum() > 10
    np.testing.assert_array_equal(proposed, guard.pipeline.last_signals["rta"]["correction"])
    shadow.reset(seed=0)
    proposed_any, outcomes = np.zeros(50, dtype=bool), set()
    for _ in range(200):
        obs_s, r_s, term_s, trunc_s, info = shadow.step(toward(obs_s))
        obs_o, r_o, term_o, trunc_o, _ = off.step(toward(obs_o))
        np.testing.assert_array_equal(obs_s, obs_o)
        np.testing.assert_array_equal(term_s | trunc_s, term_o | trunc_o)
        assert not info["rta_intervened"].any() and not info["rta_correction"].any()
        proposed_any |= shadow.pipeline.last_signals["rta"]["proposed_correction"] > 0
        outcomes |= set(info["outcome"][term_s | trunc_s])
    assert "crash" in outcomes and proposed_any.sum() > 10


def test_the_shadow_experiment_pays_the_penalty_on_the_proposed_correction():
    experiment = load_experiment(EXPERIMENTS / "ablation_quickstart_rta_shadow.yaml")
    assert experiment.parameter("filters.rta.shadow") is True
    env = make_env(experiment, num_envs=8, seed=0)
    obs, _ = env.reset(seed=0)
    for _ in range(20):
        moved = ~env.pipeline.needs_reset  # a copy that restarts this step is paid nothing
        obs, _, _, _, info = env.step(toward(obs))
        proposed = env.pipeline.last_signals["rta"]["proposed_correction"]
        np.testing.assert_allclose(info["reward_terms"]["meddling"], np.where(moved, -0.1 * proposed, 0.0))


def test_a_shadow_fraction_flies_that_share_of_the_episodes_alone_whole_and_reproducibly():
    """`shadow_fraction`: each copy's episode is guarded or in shadow as a whole; about that share
    of (copy, episode) pairs are in shadow; 1 is `shadow: true` bit for bit; the same seeds give the
    same choice; a curriculum may set it, within [0, 1]."""
    def run(*overrides, steps=300):
        env = make_env(dynamics_only(*overrides), num_envs=64, seed=0)
        obs, _ = env.reset(seed=0)
        rng, trace = np.random.default_rng(0), []
        for _ in range(steps):
            beginning = env.pipeline.steps == 0
            obs, *_ = env.step(rng.uniform(-1, 1, (64, 3)))
            out = env.pipeline.last_signals["rta"]
            trace.append((beginning, out["force"].copy(), env.pipeline.last_signals["thrusters"]["force"].copy(),
                          out["intervened"].copy(), out["proposed_correction"].copy(), obs))
        return env, trace

    _, half = run("env.filters.rta.shadow_fraction=0.5")
    episode = np.full(64, -1)
    kinds: dict[tuple[int, int], set[str]] = {}  # (copy, episode) -> how its unsafe forces were treated
    for beginning, force, desired, intervened, proposed, _ in half:
        episode += beginning
        for c in np.flatnonzero(proposed > 0):
            kinds.setdefault((c, episode[c]), set()).add("corrected" if intervened[c] else "passed")
        assert ((force != desired).any(axis=1) == intervened).all()  # a correction, where flagged, only there
    assert all(len(k) == 1 for k in kinds.values())  # an episode is guarded or in shadow, as a whole
    share = sum(k == {"passed"} for k in kinds.values()) / len(kinds)
    assert len(kinds) > 80 and 0.35 < share < 0.65, (len(kinds), share)
    _, all_shadow = run("env.filters.rta.shadow_fraction=1.0", steps=60)
    _, flag = run("env.filters.rta.shadow=true", steps=60)
    for a, b in zip(all_shadow, flag):
        for x, y in zip(a, b):
            np.testing.assert_array_equal(x, y)
    _, again = run("env.filters.rta.shadow_fraction=0.5", steps=60)
    for a, b in zip(half[:60], again):
        np.testing.assert_array_equal(a[1], b[1])
    env = make_env(load_experiment(RTA), num_envs=2, seed=0)
    env.set_parameter("filters.rta.shadow_fraction", 0.3)
    assert env.get_parameter("filters.rta.shadow_fraction") == 0.3
    with pytest.raises(ExperimentError):
        env.set_parameter("filters.rta.shadow_fraction", 1.5)
    # a change while episodes run (a curriculum, after an iteration) applies from each copy's next episode
    env = make_env(dynamics_only("env.dones.timeout.steps=30"), num_envs=64, seed=0)
    obs, _ = env.reset(seed=0)
    rng, episode, kinds = np.random.default_rng(1), np.full(64, -1), {}
    for step in range(90):
        if step == 10:
            env.set_parameter("filters.rta.shadow_fraction", 1.0)
        episode += env.pipeline.steps == 0
        obs, *_ = env.step(rng.uniform(-1, 1, (64, 3)))
        out = env.pipeline.last_signals["rta"]
        for c in np.flatnonzero(out["proposed_correction"] > 0):
            kinds.setdefault((c, episode[c]), set()).add("corrected" if out["intervened"][c] else "passed")
    assert all(len(k) == 1 for k in kinds.values())  # no episode switched mode
    assert any(k == {"corrected"} for (c, e), k in kinds.items() if e == 0)  # the first episodes stay guarded
    assert all(k == {"passed"} for (c, e), k in kinds.items() if e >= 1)  # from the next, alone


def test_shadow_switched_off_while_episodes_run_leaves_each_to_its_own_draw():
    """`shadow: true`, then false (a curriculum, or set_parameter) with `shadow_fraction` 0.5: the
    episodes under way are guarded or alone as the draw at their beginning said, about half each,
    not all guarded."""
    env = make_env(dynamics_only("env.filters.rta.shadow=true", "env.filters.rta.shadow_fraction=0.5",
                                 "env.dones.timeout.steps=400"), num_envs=64, seed=0)
    env.reset(seed=0)
    rng, episode, kinds = np.random.default_rng(2), np.full(64, -1), {}
    for step in range(60):
        if step == 20:
            env.set_parameter("filters.rta.shadow", False)
        episode += env.pipeline.steps == 0
        env.step(rng.uniform(-1, 1, (64, 3)))
        out = env.pipeline.last_signals["rta"]
        if step >= 20:
            for c in np.flatnonzero(out["proposed_correction"] > 0):
                kinds.setdefault((c, episode[c]), set()).add("corrected" if out["intervened"][c] else "passed")
    assert all(len(k) == 1 for k in kinds.values())  # each episode in one mode after the switch
    first = [k for (c, e), k in kinds.items() if e == 0]  # begun while shadow was on
    share = sum(k == {"passed"} for k in first) / len(first)
    assert len(first) > 20 and 0.25 < share < 0.75, (len(first), share)

