"""A plugin's bad output (non-finite, wrong shape, wrong dtype) is one error naming the plugin and
the file that configured it; when the output checks run (first, always, never)."""
import re
import textwrap
from pathlib import Path

import numpy as np
import pytest

from corl_inspect import ExperimentError, ExperimentVectorEnv, PluginOutputError, load_experiment
from corl_inspect.cli import main
from tests.conftest import EXPERIMENTS


BAD_PLUGINS = '''
import numpy as np
from gymnasium import spaces
from corl_inspect.plugin import Done, Observation, Reward, Sensor


class NanReward(Reward):
    name = "nan_reward"

    def compute(self, signals, dones):
        out = np.zeros(self.num_envs)
        out[-1] = np.nan
        return out


class WideReward(Reward):
    name = "wide_reward"

    def compute(self, signals, dones):
        return np.zeros((self.num_envs, 1))


class ShortSensor(Sensor):
    name = "short_sensor"

    def output_spaces(self):
        return {"value": spaces.Box(-1.0, 1.0, (3,), np.float64)}

    def measure(self, signals, started):
        return {"value": np.zeros((self.num_envs, 5))}


class LateBadSensor(Sensor):
    """Within its bounds for three measurements, then outside them."""
    name = "late_bad_sensor"

    def __init__(self, params, context):
        super().__init__(params, context)
        self.calls = 0

    def output_spaces(self):
        return {"value": spaces.Box(-1.0, 1.0, (1,), np.float64)}

    def measure(self, signals, started):
        self.calls += 1
        return {"value": np.full((self.num_envs, 1), 0.0 if self.calls <= 3 else 5.0)}


class FlatObservation(Observation):
    """One copy's worth of values, (2,), where (E, 2) is due."""
    name = "flat_observation"

    def space(self):
        return spaces.Box(-1.0, 1.0, (2,), np.float32)

    def observe(self, signals):
        return np.zeros(2)


class FloatDone(Done):
    name = "float_done"

    def check(self, signals):
        return np.zeros(self.num_envs)


class ColumnDone(Done):
    """(E, 1) flags where (E,) is due."""
    name = "column_done"

    def check(self, signals):
        return np.zeros((self.num_envs, 1), dtype=bool)


class HugeReward(Reward):
    """Finite, and large enough that two of it overflow."""
    name = "huge_reward"

    def compute(self, signals, dones):
        return np.full(self.num_envs, 1e308)


PLUGINS = (NanReward, WideReward, ShortSensor, LateBadSensor, FlatObservation, FloatDone, ColumnDone, HugeReward)
'''

BAD_CASES = {
    "nan": ("rewards", "nan_reward", r"env\.rewards\.bad \(plugin 'nan_reward'\) returned a non-finite reward"),
    "wide": ("rewards", "wide_reward", r"env\.rewards\.bad \(plugin 'wide_reward'\) returned an array of shape \(2, 1\)"),
    "short": ("sensors", "short_sensor", r"env\.sensors\.bad \(plugin 'short_sensor'\), field 'value' has shape \(2, 5\); "
              r"it declares \(3,\) per copy"),
    "float_done": ("dones", "float_done", r"env\.dones\.bad \(plugin 'float_done'\) returned an array of shape \(2,\) "
                   r"and dtype float64; a done returns \(2,\) bool"),
}


def _experiment_with(folder: Path, name: str, section: str, key: str, plugin: str, base: str = "smoke.yaml") -> Path:
    """folder/<name>.yaml: experiments/<base> with one of BAD_PLUGINS added under env.<section>.<key>."""
    (folder / "bad_plugins.py").write_text(BAD_PLUGINS)
    path = folder / f"{name}.yaml"
    path.write_text(textwrap.dedent(f"""\
        name: {name}
        extends: {EXPERIMENTS / base}
        plugins: [bad_plugins.py]
        env:
          {section}:
            {key}: {{plugin: {plugin}}}
        """))
    return path


def _bad_experiment(folder: Path, case: str) -> Path:
    section, plugin, _ = BAD_CASES[case]
    return _experiment_with(folder, f"bad_{case}", section, "bad", plugin)


@pytest.mark.parametrize("case", sorted(BAD_CASES))
def test_a_bad_plugin_output_is_one_error_naming_the_plugin(case, tmp_path, capsys):
    path = _bad_experiment(tmp_path, case)
    message = BAD_CASES[case][2]
    assert main(["check", str(path)]) == 2  # check steps the env with every output checked
    errors = [line for line in capsys.readouterr().err.splitlines() if not line.startswith("#")]  # "#": the imports
    assert len(errors) == 1 and errors[0].startswith(f"error: {path}: "), errors  # the file that configured it
    assert re.search(message, errors[0]), errors
    env = ExperimentVectorEnv(load_experiment(path), num_envs=2)
    with pytest.raises(PluginOutputError, match=message):
        env.reset(seed=0)
        env.step(np.zeros((2, 3)))


def test_a_non_finite_reward_is_refused_even_with_output_checks_off(tmp_path):
    path = _bad_experiment(tmp_path, "nan")
    env = ExperimentVectorEnv(load_experiment(path, ["env.check_outputs=never"]), num_envs=2)
    env.reset(seed=0)
    with pytest.raises(PluginOutputError, match=r"nan_reward.*copies \[1\]"):
        env.step(np.zeros((2, 3)))


@pytest.mark.parametrize("copies", [1, 3])
@pytest.mark.parametrize("section, plugin, message", [
    ("dones", "column_done", r"env\.dones\.bad \(plugin 'column_done'\) returned an array of shape \((1|3), 1\).*"
                             r"a done returns \(E,\) bool"),
    ("rewards", "wide_reward", r"env\.rewards\.bad \(plugin 'wide_reward'\) returned an array of shape "
                               r"\((1|3), 1\).*a reward returns \(E,\) floats"),
])
def test_a_done_or_reward_not_one_per_copy_is_refused_even_with_output_checks_off(tmp_path, copies, section, plugin,
                                                                                   message):
    """Never spread over or cut across the copies, E = 1 included (a (1, 1) array fits one copy's slot)."""
    path = _experiment_with(tmp_path, f"bad_{plugin}", section, "bad", plugin)
    env = ExperimentVectorEnv(load_experiment(path, ["env.check_outputs=never"]), num_envs=copies)
    with pytest.raises(PluginOutputError, match=message):
        env.reset(seed=0)
        env.step(np.zeros((copies, 3)))


def test_a_reward_whose_finite_terms_overflow_is_refused(tmp_path):
    path = _experiment_with(tmp_path, "huge", "rewards", "huge", "huge_reward")
    path.write_text(path.read_text() + "    huge_too: {plugin: huge_reward}\n")
    env = ExperimentVectorEnv(load_experiment(path), num_envs=2)
    with pytest.raises(PluginOutputError, match=r"env\.rewards\.huge, env\.rewards\.huge_too are finite but "
                                                r"their sum overflows \(to inf\) in copies \[0, 1\]"):
        env.reset(seed=0)
        env.step(np.zeros((2, 3)))


def test_a_mis_shaped_observation_slice_is_refused_even_with_output_checks_off(tmp_path):
    """Never broadcast into every copy: a (2,) slice for 4 copies is an error naming the slice."""
    path = _experiment_with(tmp_path, "flat", "observation", "flat", "flat_observation")
    env = ExperimentVectorEnv(load_experiment(path, ["env.check_outputs=never"]), num_envs=4)
    with pytest.raises(PluginOutputError, match=r"env\.observation\.flat \(plugin 'flat_observation'\) has shape "
                                                r"\(2,\); it declares \(2,\) per copy, so \(4, 2\)"):
        env.reset(seed=0)


def test_output_checks_first_checks_once_always_every_step(tmp_path):
    env = ExperimentVectorEnv(load_experiment(EXPERIMENTS / "smoke.yaml", ["env.check_outputs=always"]), num_envs=2)
    assert env.pipeline.checks.mode == "always"
    env.reset(seed=0)
    assert all(env.pipeline.checks.due(w) for w in ("sensors.camera", "sensors.camera"))
    first = ExperimentVectorEnv(load_experiment(EXPERIMENTS / "smoke.yaml"), num_envs=2)
    first.reset(seed=0)  # the reset produced every plugin's first output: none is due again
    assert not first.pipeline.checks.due("sensors.camera") and not first.pipeline.checks.due("rewards.delta_v")
    with pytest.raises(ExperimentError, match="check_outputs"):
        load_experiment(EXPERIMENTS / "smoke.yaml", ["env.check_outputs=sometimes"])


def test_a_plugin_going_bad_later_is_caught_by_always_and_not_by_first(tmp_path):
    """`first` stops checking once every plugin's first output was checked (the filter's first
    real one comes with the first step, after the idle reset); `always` checks every step."""
    path = _experiment_with(tmp_path, "late", "sensors", "late", "late_bad_sensor", base="quickstart_rta.yaml")
    first = ExperimentVectorEnv(load_experiment(path), num_envs=2)
    first.reset(seed=0)
    assert first.pipeline.checks.pending  # the filter has not produced a checked output yet
    first.step(np.zeros((2, 3)))
    assert not first.pipeline.checks.pending
    for _ in range(4):
        first.step(np.zeros((2, 3)))  # the sensor's bad value is no longer looked at
    always = ExperimentVectorEnv(load_experiment(path, ["env.check_outputs=always"]), num_envs=2)
    always.reset(seed=0)
    always.step(np.zeros((2, 3)))
    always.step(np.zeros((2, 3)))
    with pytest.raises(PluginOutputError, match=r"env\.sensors\.late \(plugin 'late_bad_sensor'\).*outside"):
        always.step(np.zeros((2, 3)))



def _approach_slices(p, v):
    distance = np.sqrt((p * p).sum(axis=1))
    return distance / 100, 2.0 * (p * v).sum(axis=1) / distance


def _closest_slices(p, v):
    t = np.clip(-(p * v).sum(axis=1) / (v * v).sum(axis=1), 0.0, 300.0)
    return np.linalg.norm(p + v * t[:, None], axis=1) / 100, t / 300


@pytest.mark.parametrize("experiment, expected", [("tuned_binary_rta_shadow_approach.yaml", _approach_slices),
                                                  ("tuned_binary_rta_shadow_closest.yaml", _closest_slices)])
def test_approach_sensors_observe_the_raw_state(experiment, expected):
    """The approach and closest-approach sensors' observation slices (the last two), against a
    direct statement of range and range rate, and of the coasting line's closest point, from the
    raw state in info."""
    from corl_inspect.api import make_env
    env = make_env(EXPERIMENTS / experiment, num_envs=4)
    obs, info = env.reset(seed=5)
    for _ in range(20):
        obs, _, _, _, info = env.step(np.tile(env.single_action_space.sample(), (4, 1)))
    for column, want in zip(obs[:, -2:].T, expected(info["position"], info["velocity"])):
        np.testing.assert_allclose(column, want, rtol=1e-5, atol=1e-7)
