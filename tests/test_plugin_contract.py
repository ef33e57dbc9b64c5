"""The plugin contract is checked when a plugin is registered or built, never at its first step;
the experiment owns its derived facts; the promised checks of a file are made at load."""
import textwrap

import numpy as np
import pytest

from corl_inspect import ExperimentError, ExperimentVectorEnv, load_experiment, make_env
from corl_inspect.builtin_plugins import Scaled, ScaledParams
from corl_inspect.plugin import BuildContext, interface_members, missing_members
from corl_inspect.registry import Registry
from plugins.inspection.chief import SphericalChief
from tests.conftest import BINARY, EXPERIMENTS


def plugin_module(tmp_path, monkeypatch, name, body):
    (tmp_path / f"{name}.py").write_text(textwrap.dedent(body))
    monkeypatch.syspath_prepend(str(tmp_path))
    return name


def child(tmp_path, body, name="child.yaml"):
    path = tmp_path / name
    path.write_text(f"extends: {BINARY}\n" + textwrap.dedent(body))
    return path


def test_a_plugin_missing_a_method_is_refused_when_registered(tmp_path, monkeypatch):
    module = plugin_module(tmp_path, monkeypatch, "half_sensor", """
        from corl_inspect.plugin import Sensor
        class HalfSensor(Sensor):
            name = "half_sensor"
            def output_spaces(self):
                return {}
        PLUGINS = (HalfSensor,)
    """)
    with pytest.raises(ExperimentError) as info:
        Registry.from_modules([module])
    text = str(info.value)
    assert "sensor plugin 'half_sensor' does not implement measure" in text
    assert "half_sensor.HalfSensor" in text and "corl_inspect.plugin.Sensor" in text


def test_a_plugin_on_a_simulator_without_a_chief_is_an_error_naming_it(tmp_path, monkeypatch):
    plugin_module(tmp_path, monkeypatch, "bare_sim", """
        import numpy as np
        from gymnasium import spaces
        from corl_inspect.plugin import Simulator
        SHAPES = {"position": (3,), "velocity": (3,), "sun_angle": (), "sun_direction": (3,), "delta_v": (),
                  "time": ()}
        class Bare(Simulator):
            '''The inspection simulator's state arrays, but no chief and no points.'''
            name = "bare"
            def __init__(self, params, context):
                super().__init__(params, context)
                self._x = {k: np.zeros((context.num_envs, *s)) for k, s in SHAPES.items()}
            def state_spaces(self):
                return {k: spaces.Box(-np.inf, np.inf, s, np.float64) for k, s in SHAPES.items()}
            @property
            def state(self):
                return self._x
            def control_spaces(self):
                return {"force": spaces.Box(-1, 1, (3,), np.float64)}
            def reset(self, mask, rng, options):
                self._x["position"][mask] = 50.0
            def step(self, controls):
                self._x["position"] = self._x["position"] + controls["force"]
        PLUGINS = (Bare,)
    """)
    # the binary experiment with its simulator block replaced whole (no inherited CW parameters)
    data = load_experiment(BINARY).to_plain()
    data["plugins"] = ["plugins.inspection", "bare_sim"]
    data["env"]["simulator"] = {"plugin": "bare"}
    with pytest.raises(ExperimentError) as info:
        load_experiment(data)
    err = info.value
    assert err.key == "env.sensors.camera.plugin"
    assert "inspection_camera needs a simulator with SphericalChief's attributes" in str(err)
    assert "'bare' lacks chief_radius, points, sun_distance" in str(err)


def test_the_chief_interface_lists_what_the_inspection_plugins_read(binary):
    assert interface_members(SphericalChief) == ["chief_radius", "points", "sun_distance"]
    simulator = make_env(binary).pipeline.simulator
    assert missing_members(simulator, SphericalChief) == []


def test_an_observation_slice_computes_its_space_once_when_built(binary):
    pipeline = make_env(binary).pipeline
    context = BuildContext(num_envs=2, simulator=pipeline.simulator, signal_spaces=pipeline.signal_spaces)
    part = Scaled(ScaledParams(source="camera.inspected_count", scale="high"), context)
    signals = {"camera": {"inspected_count": np.array([0.0, 99.0])}}
    np.testing.assert_allclose(part.observe(signals), [[0.0], [1.0]])  # no space() call needed first
    assert part.space() is part.space() and part.space().shape == (1,)


@pytest.mark.parametrize("dtype", [np.float64, np.float32, np.int64, np.bool_])
def test_an_observation_slice_scales_as_its_factor_array_would(binary, dtype):
    """One factor for every element is applied as a float64 number: the same values and dtype as
    the factor array (a float32 signal is scaled in float64, not in float32)."""
    from gymnasium import spaces

    pipeline = make_env(binary).pipeline
    box = spaces.Box(-1e6, 1e6, (3,), np.float64)
    context = BuildContext(num_envs=4, simulator=pipeline.simulator, signal_spaces={"s": {"v": box}})
    uniform = Scaled(ScaledParams(source="s.v", scale=0.01), context)
    mixed = Scaled(ScaledParams(source="s.v", scale=[0.01, 0.01, 0.02]), context)
    value = (np.random.default_rng(0).normal(size=(4, 3)) * 100).astype(dtype)
    got = uniform.observe({"s": {"v": value}})
    want = value.reshape(4, -1) * np.full(3, 0.01)
    assert got.dtype == want.dtype == np.float64 and np.array_equal(got, want)
    np.testing.assert_array_equal(mixed.observe({"s": {"v": value}}), value * np.array([0.01, 0.01, 0.02]))


def test_the_experiment_owns_its_derived_facts(binary):
    assert binary.outcomes == ("crash", "lost", "success", "timeout")
    assert binary.episode_columns == ("return", "length", "inspected_fraction", "points_inspected", "delta_v",
                                      "duration", "reward_observed_points", "reward_delta_v", "reward_crash")
    assert binary.measure("reward_delta_v").label == "reward: delta_v"
    assert binary.reported_columns == ("inspected_fraction", "points_inspected", "delta_v", "duration", "return")
    measure = binary.measure("inspected_fraction")
    assert (measure.label, measure.scale) == ("inspected [%]", 100.0)
    assert binary.measure("return").label == "total reward" and binary.measure("length").scale == 1.0
    assert binary.parameter("rewards.delta_v.weight") == 0.001
    assert binary.parameter("env.dones.timeout.steps") == 1224
    assert binary.evaluation_overrides == ("env.rewards.delta_v.weight=0.1",) and binary.evaluation_seed == 1000
    with pytest.raises(ExperimentError, match="no rewards entry of this name"):
        binary.parameter("rewards.fuel.weight")
    with pytest.raises(ExperimentError, match="has no such parameter"):
        binary.parameter("rewards.delta_v.wieght")


@pytest.mark.parametrize("key, value, problem", [
    ("position", "positon", "an info key that env.info does not define"),
    ("progress", "inspected", "an info key that env.info does not define"),
    ("points_done", "camera.seen", "a signal the env does not have"),
    ("points", "chief.points", "a signal the env does not have"),
])
def test_the_episode_figure_keys_are_checked_at_load(tmp_path, key, value, problem):
    path = child(tmp_path, f"report: {{episode: {{{key}: {value}}}}}\n")
    with pytest.raises(ExperimentError) as info:
        load_experiment(path)
    err = info.value
    assert err.key == f"report.episode.{key}" and problem in str(err) and "child.yaml" in str(err)
    assert err.given == value and err.allowed


def test_the_vector_env_takes_a_loaded_experiment_and_make_env_a_path_too(binary):
    with pytest.raises(TypeError, match="takes a loaded Experiment"):
        ExperimentVectorEnv(str(BINARY))
    assert make_env(BINARY).experiment.name == make_env(binary).experiment.name == "inspection_binary"


def test_the_info_level_is_one_of_two(binary):
    assert "reward_terms" not in ExperimentVectorEnv(binary, info="episode").reset(seed=0)[1]
    with pytest.raises(ValueError, match="info must be one of full, episode"):
        ExperimentVectorEnv(binary, info="episodes")


def test_the_resolved_experiment_is_loaded_once_per_process_and_content():
    from corl_inspect.training.ppo_config import env_config
    from corl_inspect.training.rllib_env import experiment_of

    smoke = load_experiment(EXPERIMENTS / "smoke.yaml")
    config = env_config(smoke)
    assert experiment_of(config) is experiment_of(env_config(load_experiment(EXPERIMENTS / "smoke.yaml")))
    assert experiment_of(config).to_yaml() == smoke.to_yaml()
    other = env_config(load_experiment(EXPERIMENTS / "smoke.yaml", ["env.dones.timeout.steps=61"]))
    assert experiment_of(other) is not experiment_of(config)
