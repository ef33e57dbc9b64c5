"""The framework's safety-filter stage: between the actuators and the simulator, logged by name."""
import textwrap

import numpy as np
import pytest

from corl_inspect import ExperimentError, load_experiment, make_env
from corl_inspect.rollout import first_episodes
from tests.conftest import BINARY

HALF_THRUST = """
    import numpy as np
    from gymnasium import spaces
    from pydantic import Field
    from corl_inspect.plugin import Filter, Params

    class HalfParams(Params):
        control: str = Field(description="the control it guards")
        limit: float = Field(gt=0, description="largest |control| per axis, N")

    class HalfThrust(Filter):
        '''Clips each axis of a control to +-limit: a stand-in for a real safety filter.'''
        name = "clip_control"
        Params = HalfParams
        correction_label = "summed correction [N]"

        @classmethod
        def inputs(cls, params):
            return {"control": params.control}

        def filtered_controls(self):
            return (self.params.control.split(".")[1],)

        def output_spaces(self):
            name = self.filtered_controls()[0]
            return {name: spaces.Box(-self.params.limit, self.params.limit, (3,), np.float64),
                    "intervened": spaces.Box(0, 1, (), np.bool_), "correction": spaces.Box(0, np.inf, (), np.float64)}

        def apply(self, signals):
            source, name = self.params.control.split(".")
            desired = signals[source][name]
            safe = np.clip(desired, -self.params.limit, self.params.limit)
            change = np.linalg.norm(safe - desired, axis=1)
            return {name: safe, "intervened": change > 0, "correction": change}

    PLUGINS = (HalfThrust,)
"""


@pytest.fixture()
def clip_module(tmp_path, monkeypatch):
    (tmp_path / "clip_filter.py").write_text(textwrap.dedent(HALF_THRUST))
    monkeypatch.syspath_prepend(str(tmp_path))
    return "clip_filter"


def with_filter(tmp_path, body="", name="filtered.yaml"):
    path = tmp_path / name
    path.write_text(f"extends: {BINARY}\nplugins: [plugins.inspection, clip_filter]\n" + textwrap.dedent(body))
    return path


FILTER = """
env:
  filters:
    half: {plugin: clip_control, control: thrusters.force, limit: 0.5}
"""


def test_the_simulator_gets_the_filtered_controls(tmp_path, clip_module):
    filtered = make_env(load_experiment(with_filter(tmp_path, FILTER)), num_envs=4, seed=3)
    halved = make_env(BINARY, num_envs=4, seed=3)  # the reference: the same starts, commands pre-clipped
    filtered.reset(seed=3)
    halved.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(30):
        actions = rng.uniform(-1, 1, (4, 3))
        _, _, _, _, a = filtered.step(actions)
        _, _, _, _, b = halved.step(np.clip(actions, -0.5, 0.5))
        np.testing.assert_array_equal(a["position"], b["position"])
        np.testing.assert_array_equal(a["delta_v"], b["delta_v"])  # delta-V counts what was fired
        np.testing.assert_array_equal(a["half_intervened"], (np.abs(actions) > 0.5).any(axis=1))
        np.testing.assert_allclose(a["half_correction"], np.linalg.norm(actions - np.clip(actions, -0.5, 0.5), axis=1))


def test_interventions_are_episode_metrics_without_any_yaml(tmp_path, clip_module):
    experiment = load_experiment(with_filter(tmp_path, FILTER))
    assert {"half_interventions", "half_correction"} <= set(experiment.episode_columns)
    assert experiment.measure("half_correction").label == "half: summed correction [N]"
    full = lambda obs: np.ones((len(obs), 3))  # noqa: E731 - every step intervenes
    rows = first_episodes(experiment, 3, seed=5, policy=full)
    for row in rows:
        assert row["half_interventions"] == row["length"]  # every step but the reset
        assert row["half_correction"] == pytest.approx(row["length"] * np.sqrt(3) * 0.5)
    none = first_episodes(experiment, 3, seed=5, policy=lambda obs: np.zeros((len(obs), 3)))
    assert all(r["half_interventions"] == 0 and r["half_correction"] == 0 for r in none)


def test_a_penalty_on_interventions_is_a_weighted_signal(tmp_path, clip_module):
    path = with_filter(tmp_path, FILTER + "  rewards:\n    meddling: {plugin: weighted_signal, source: half.intervened, "
                                          "weight: -0.01}\n")
    env = make_env(load_experiment(path), num_envs=2, seed=0)
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([[1.0, 0, 0], [0.1, 0, 0]]))
    np.testing.assert_array_equal(info["reward_terms"]["meddling"], [-0.01, 0.0])


def test_without_filters_the_plant_and_the_logs_are_as_before(binary):
    """No filter stage: the simulator steps with exactly the actuators' force (each step's state
    is the exact step of the last one under the thrusters' output, bit for bit), and nothing
    about interventions is logged."""
    from plugins.inspection.cw_dynamics import cw_step

    assert binary.section("filters") == () and not any("interventions" in c for c in binary.episode_columns)
    env = make_env(binary, num_envs=3, seed=0)
    assert env.pipeline.filters == []
    env.reset(seed=0)
    sim, rng, checked = env.pipeline.simulator, np.random.default_rng(0), 0
    for _ in range(60):
        before, restarting = sim._x.copy(), env.pipeline.needs_reset.copy()
        _, _, _, _, info = env.step(rng.uniform(-1, 1, (3, 3)))
        force = env.pipeline.last_signals["thrusters"]["force"]
        moved = ~restarting
        np.testing.assert_array_equal(sim._x[moved], cw_step(before, force, sim._ad, sim._bd)[moved])
        assert "interventions" not in info and "rta" not in env.pipeline.last_signals
        checked += int(moved.sum())
    assert checked > 150


def test_a_filter_whose_control_no_actuator_provides_is_refused(tmp_path, clip_module):
    err = pytest.raises(ExperimentError, load_experiment, with_filter(tmp_path, FILTER.replace(
        "thrusters.force", "sim.position"))).value
    assert err.key == "env.filters.half.plugin" and "which no actuator provides" in str(err) and "force" in err.allowed and err.given == "position"


def test_a_filter_reading_an_unknown_signal_is_refused(tmp_path, clip_module):
    err = pytest.raises(ExperimentError, load_experiment, with_filter(tmp_path, FILTER.replace(
        "thrusters.force", "thrusters.torque"))).value
    assert err.key == "env.filters.half.control" and "has no field 'torque'" in str(err)


def test_two_components_cannot_name_one_signal_source(tmp_path, clip_module):
    path = with_filter(tmp_path, FILTER.replace("half:", "camera:"))
    err = pytest.raises(ExperimentError, load_experiment, path).value
    assert "two components name the same signal source" in str(err) and err.key == "env.sensors.camera"


def test_a_filters_log_names_are_its_own(tmp_path, clip_module):
    path = with_filter(tmp_path, FILTER + "  info: {half_intervened: sim.time}\n")
    err = pytest.raises(ExperimentError, load_experiment, path).value
    assert err.key == "env.info.half_intervened" and "logs under these names itself" in str(err)
