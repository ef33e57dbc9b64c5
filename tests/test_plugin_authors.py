"""What a plugin author meets: plugins from a file outside the package, end to end; their reward
terms and dones in every log; bad plugin outputs and bad experiment files refused with one error
naming the file, the key or the plugin."""
import csv
import json
import os
import re
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pytest

from corl_inspect import ExperimentError, ExperimentVectorEnv, PluginOutputError, load_experiment
from corl_inspect.cli import main
from tests.conftest import EXPERIMENTS
from tests.test_training import _event_tags

CLI = [sys.executable, "-m", "corl_inspect.cli"]


def _run(args, cwd):
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}  # nothing on the path but the package
    done = subprocess.run([*CLI, *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    return done


def test_a_plugin_file_outside_the_package_from_check_to_report(tmp_path):
    """experiments/ copied elsewhere (its own_plugins folder names speed.py by file): check,
    rollout, train, evaluate and report, without PYTHONPATH; the user's reward term and done
    appear by name in progress.csv, TensorBoard, the in-training and the final evaluation."""
    shutil.copytree(EXPERIMENTS, tmp_path / "exp")
    experiment = "exp/own_plugins/speed_limit.yaml"
    checked = _run(["check", experiment, "--list-modules"], tmp_path)
    assert str(tmp_path / "exp/own_plugins/speed.py") in checked.stdout
    assert "over_speed" in _run(["check", experiment], tmp_path).stdout
    assert "reward_over_speed" in _run(["rollout", experiment, "--episodes", "4"], tmp_path).stdout
    _run(["train", experiment, "--output", "runs"], tmp_path)
    run = tmp_path / "runs" / "speed_limit"
    _run(["evaluate", str(run), "--episodes", "4"], tmp_path)
    _run(["report", str(run), "--episodes", "0"], tmp_path)

    with (run / "seed_0" / "progress.csv").open() as f:
        rows = list(csv.DictReader(f))
    for column in ("train/reward_over_speed", "eval/reward_over_speed", "train/reward_delta_v", "train/rate_too_fast",
                   "eval/rate_too_fast"):
        assert rows[-1][column] != "", column
    assert float(rows[-1]["train/reward_over_speed"]) <= 0.0
    tags = _event_tags(run / "seed_0")
    assert {"train/reward_over_speed", "eval/reward_over_speed", "train/rate_too_fast"} <= set(tags)
    summary = json.loads((run / "eval" / "summary.json").read_text())
    assert "reward_over_speed" in summary["reward_terms"] and "too_fast" in summary["outcome_rates"]
    assert "reward_over_speed" not in summary["metrics"]  # the IQM table keeps the experiment's own metrics
    assert "| over_speed |" in (run / "eval" / "summary.md").read_text()
    with (run / "eval" / "episodes.csv").open() as f:
        episodes = list(csv.DictReader(f))
    assert len(episodes) == 4 and all(float(e["reward_over_speed"]) <= 0.0 for e in episodes)
    assert (run / "report" / "train_curves.png").is_file()


def test_a_metric_may_be_built_on_a_reward_term():
    experiment = load_experiment(EXPERIMENTS / "smoke.yaml", [
        "metrics.fuel_cost={info: reward_terms.delta_v, reduce: mean, label: mean delta-V term}"])
    env = ExperimentVectorEnv(experiment, num_envs=2)
    env.reset(seed=0)
    for _ in range(60):
        _, _, term, trunc, info = env.step(np.full((2, 3), 0.5))
        if "episode" in info:
            break
    episode, ended = info["episode"], info["_episode"]
    assert ended.any() and (episode["l"][~ended] == 0).all()  # gymnasium's layout: 0 where no episode ended
    np.testing.assert_allclose(episode["fuel_cost"][ended], episode["reward_delta_v"][ended] / episode["l"][ended])
    with pytest.raises(ExperimentError, match="reward term") as err:
        load_experiment(EXPERIMENTS / "smoke.yaml", ["metrics.x={info: reward_terms.fuel, reduce: sum}"])
    assert "reward_terms.delta_v" in str(err.value)
    with pytest.raises(ExperimentError, match="metrics.reward_crash: the reward term 'crash' is summed"):
        load_experiment(EXPERIMENTS / "smoke.yaml", ["metrics.reward_crash={info: delta_v, reduce: sum}"])


BAD_PLUGINS = '''
import numpy as np
from gymnasium import spaces
from corl_inspect.plugin import Done, Reward, Sensor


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


class FloatDone(Done):
    name = "float_done"

    def check(self, signals):
        return np.zeros(self.num_envs)


PLUGINS = (NanReward, WideReward, ShortSensor, FloatDone)
'''

BAD_CASES = {
    "nan": ("rewards", "nan_reward", r"env\.rewards\.bad \(plugin 'nan_reward'\) returned a non-finite reward"),
    "wide": ("rewards", "wide_reward", r"env\.rewards\.bad \(plugin 'wide_reward'\) returned an array of shape \(2, 1\)"),
    "short": ("sensors", "short_sensor", r"env\.sensors\.bad \(plugin 'short_sensor'\), field 'value' has shape \(2, 5\); "
              r"it declares \(3,\) per copy"),
    "float_done": ("dones", "float_done", r"env\.dones\.bad \(plugin 'float_done'\) returned an array of shape \(2,\) "
                   r"and dtype float64; a done returns \(2,\) bool"),
}


def _bad_experiment(folder: Path, case: str) -> Path:
    (folder / "bad_plugins.py").write_text(BAD_PLUGINS)
    section, plugin, _ = BAD_CASES[case]
    path = folder / f"{case}.yaml"
    path.write_text(textwrap.dedent(f"""\
        name: bad_{case}
        extends: {EXPERIMENTS / 'smoke.yaml'}
        plugins: [bad_plugins.py]
        env:
          {section}:
            bad: {{plugin: {plugin}}}
        """))
    return path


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


# --- the episode figure ---------------------------------------------------------------------------

def test_the_episode_figure_is_laid_out_without_overlap():
    """Title inside the figure, no two panels' (labels included) boxes overlapping, the 3-D
    scene's z label clear of the panels, and the last action held to the end, not dropped to 0."""
    from corl_inspect.evaluation.episode_figure import draw_episode
    from corl_inspect.evaluation.episode_record import record_episodes

    experiment = load_experiment(EXPERIMENTS / "quickstart_rta.yaml", ["env.dones.timeout.steps=40"])
    rng = np.random.default_rng(0)
    record = record_episodes(experiment, lambda obs: rng.uniform(-0.3, 0.3, (len(obs), 3)), [0], 1000)[0]
    fig = draw_episode(record, "quickstart_rta, seed 0")
    renderer = fig.canvas.get_renderer()
    fig.draw(renderer)
    page = fig.bbox
    title = fig._suptitle.get_window_extent(renderer)
    assert page.x0 <= title.x0 and title.x1 <= page.x1 and page.y0 <= title.y0 and title.y1 <= page.y1
    boxes = [ax.get_tightbbox(renderer) for ax in fig.axes]
    assert len(boxes) == 6  # the scene; inspected, position, velocity, action, rta
    for i in range(len(boxes)):
        for j in range(i + 1, len(boxes)):
            assert not boxes[i].overlaps(boxes[j]), (fig.axes[i].get_ylabel(), fig.axes[j].get_ylabel())
    for box in boxes:
        assert page.x0 - 1 <= box.x0 and box.x1 <= page.x1 + 1 and page.y0 - 1 <= box.y0 and box.y1 <= page.y1 + 1
    action_lines = fig.axes[4].get_lines()
    assert fig.axes[4].get_ylabel() == "action" and len(action_lines) == 3
    for j, line in enumerate(action_lines):
        y = line.get_ydata()
        assert y[-1] == y[-2] == record.actions[-2, j] != 0.0
    plt.close(fig)


# --- found by a new user's review: names, files, restarts, odd outputs ---------------------------

EDGE_PLUGINS = '''
import numpy as np
from gymnasium import spaces
from pydantic import BaseModel
from corl_inspect.plugin import Actuator, Done, Params, Sensor
from helper import HALF  # a module beside this file


class LagParams(Params):
    max_thrust: float


class LagThrusters(Actuator):
    """force = half the last force + half the command: memory that a restart must not touch."""
    name = "lag_thrusters"
    Params = LagParams

    def __init__(self, params, context):
        super().__init__(params, context)
        self.force = np.zeros((context.num_envs, 3))

    def action_space(self):
        return spaces.Box(-1.0, 1.0, (3,), np.float32)

    def control_spaces(self):
        return {"force": spaces.Box(-1.0, 1.0, (3,), np.float64)}

    def act(self, actions):
        self.force = HALF * self.force + HALF * np.clip(actions, -1.0, 1.0)
        return {"force": self.force}


class IntDone(Done):
    """1 (an int) from the third step on, in copy 0 only."""
    name = "int_done"

    def check(self, signals):
        out = np.zeros(self.num_envs, dtype=np.int64)
        out[0] = signals["episode"]["step"][0] >= 3
        return out if signals["episode"]["step"][0] > 0 else out.astype(bool)


class DiscreteSensor(Sensor):
    name = "discrete_sensor"

    def output_spaces(self):
        return {"mode": spaces.Discrete(3)}

    def measure(self, signals, started):
        return {"mode": np.zeros(self.num_envs)}


class LooseParams(BaseModel):
    weight: float = 1.0


class LooseDone(Done):
    name = "loose_done"
    Params = LooseParams

    def check(self, signals):
        return np.zeros(self.num_envs, dtype=bool)
'''


def _edge_file(folder: Path, body: str, plugins: str = "(LagThrusters, IntDone, DiscreteSensor)") -> Path:
    (folder / "helper.py").write_text("HALF = 0.5\n")
    (folder / "edge.py").write_text(EDGE_PLUGINS + f"\nPLUGINS = {plugins}\n")
    path = folder / "edge.yaml"
    path.write_text(f"name: edge\nextends: {EXPERIMENTS / 'smoke.yaml'}\nplugins: [edge.py]\n" + textwrap.dedent(body))
    return path


@pytest.mark.parametrize("override, problem", [
    ("metrics.r={info: time, reduce: last}", "metrics.r: every episode row has a column of this name"),
    ("metrics.outcome={info: time, reduce: last}", "metrics.outcome: every episode row"),
    ("metrics.length={info: time, reduce: last}", "metrics.length: every episode row"),
    ("env.info.episode=sim.time", "env.info.episode: the env writes this info key itself"),
    ("env.info.reward_terms=sim.time", "env.info.reward_terms: the env writes"),
    ("env.info._x=sim.time", "env.info._x: the env writes"),
])
def test_names_the_env_itself_writes_are_refused(override, problem):
    with pytest.raises(ExperimentError, match=re.escape(problem)):
        load_experiment(EXPERIMENTS / "smoke.yaml", [override])


def test_a_reward_whose_sum_takes_a_filters_metric_name_is_blamed(tmp_path):
    with pytest.raises(ExperimentError, match=r"env\.rewards\.interventions: the reward term 'interventions' is "
                                              r"summed per episode as 'reward_interventions', a name already taken by "
                                              r"a filter's metric"):
        load_experiment(EXPERIMENTS / "quickstart_rta.yaml", [
            "env.filters={reward: {plugin: inspection_rta, control: thrusters.force, position: sim.position, "
            "velocity: sim.velocity, crash: crash, lost: lost, speed_limit: {base: 0.2, per_distance: 0.002054}, "
            "brake_margin: 0.1, rest_margin: 0.5}}",
            "env.rewards.interventions={plugin: weighted_signal, source: reward.correction, weight: -0.1}"])


def test_a_same_step_restart_leaves_stateful_actuators_alone(tmp_path):
    """A lag actuator's memory: after a restart the other copies move exactly as in the NEXT_STEP env."""
    path = _edge_file(tmp_path, """\
        env:
          actuators:
            thrusters: {plugin: lag_thrusters}
        """)
    experiment = load_experiment(path)
    a, b = ExperimentVectorEnv(experiment, 4), ExperimentVectorEnv(experiment, 4)
    a.reset(seed=2)
    b.reset(seed=2)
    rng = np.random.default_rng(1)
    for _ in range(60):
        actions = rng.uniform(-1, 1, (4, 3))
        _, _, term, trunc, _ = a.step(actions)
        b.step(actions)
        if (term | trunc).any():
            break
    ended = term | trunc
    assert ended.any() and not ended.all()
    a.restart(ended)
    for _ in range(3):
        actions = rng.uniform(-1, 1, (4, 3))
        obs_a, *_ = a.step(actions)
        obs_b, *_ = b.step(actions)
        np.testing.assert_array_equal(obs_a[~ended], obs_b[~ended])


def test_a_done_returning_integers_ends_the_copies_it_flags(tmp_path):
    path = _edge_file(tmp_path, """\
        env:
          dones:
            stop: {plugin: int_done}
        """)
    env = ExperimentVectorEnv(load_experiment(path), 4)  # check_outputs first: the bool output at reset is checked
    env.reset(seed=0)
    for _ in range(3):
        _, _, term, trunc, info = env.step(np.zeros((4, 3)))
    ended = term | trunc
    assert ended.tolist() == [True, False, False, False] and info["outcome"][0] == "stop"


def test_a_sensor_declaring_another_space_than_box_is_refused(tmp_path):
    path = _edge_file(tmp_path, """\
        env:
          sensors:
            odd: {plugin: discrete_sensor}
        """)
    with pytest.raises(ExperimentError, match=r"env\.sensors\.odd\.plugin: discrete_sensor declares 'mode' as Discrete"):
        ExperimentVectorEnv(load_experiment(path), 2)


def test_params_must_refuse_unknown_keys(tmp_path):
    path = _edge_file(tmp_path, "", plugins="(LooseDone,)")
    with pytest.raises(ExperimentError, match=r"edge\.yaml: plugins: done plugin 'loose_done': its Params does not "
                                              r"derive from corl_inspect\.plugin\.Params"):
        load_experiment(path)


@pytest.mark.parametrize("body, problem", [
    ("def broken(:\n", r"SyntaxError: .* \(line 1\)"),
    ("raise RuntimeError('no licence server')\n", r"RuntimeError: no licence server"),
    ("import not_installed_anywhere\n", r"imports 'not_installed_anywhere', which is not installed"),
])
def test_a_plugin_file_that_fails_to_import_is_one_error_naming_the_experiment(tmp_path, body, problem, capsys):
    (tmp_path / "broken.py").write_text(body)
    path = tmp_path / "uses_broken.yaml"
    path.write_text(f"name: b\nextends: {EXPERIMENTS / 'smoke.yaml'}\nplugins: [broken.py]\n")
    assert main(["check", str(path)]) == 2
    errors = [line for line in capsys.readouterr().err.splitlines() if not line.startswith("#")]
    assert len(errors) == 1 and errors[0].startswith(f"error: {path}: plugins: "), errors
    assert re.search(problem, errors[0]), errors


def test_two_plugin_files_with_one_name_are_named_by_file(tmp_path):
    for folder in ("a", "b"):
        (tmp_path / folder).mkdir()
        shutil.copy(EXPERIMENTS / "own_plugins" / "speed.py", tmp_path / folder / "speed.py")
    path = tmp_path / "two.yaml"
    path.write_text(f"name: two\nextends: {EXPERIMENTS / 'smoke.yaml'}\nplugins: [a/speed.py, b/speed.py]\n")
    with pytest.raises(ExperimentError, match=r"two sensor plugins are named 'speed'") as err:
        load_experiment(path)
    assert f"{tmp_path / 'a' / 'speed.py'}: Speed and {tmp_path / 'b' / 'speed.py'}: Speed" in str(err.value)


def test_plugin_files_in_an_override_are_relative_to_the_working_folder(tmp_path, monkeypatch):
    shutil.copytree(EXPERIMENTS / "own_plugins", tmp_path / "mine")
    monkeypatch.chdir(tmp_path)
    experiment = load_experiment(EXPERIMENTS / "smoke.yaml", ["plugins=[plugins.inspection, mine/speed.py]"])
    assert experiment.data["plugins"] == ["plugins.inspection", str(tmp_path / "mine" / "speed.py")]
    assert "speed" in experiment.registry.names("sensor")


def test_plugins_of_several_files_on_the_command_line_add_up(tmp_path):
    second = tmp_path / "second.yaml"
    second.write_text("plugins: [" + str(EXPERIMENTS / "own_plugins" / "speed.py") + "]\n"
                      "env:\n  sensors:\n    speed: {plugin: speed, source: sim.velocity}\n")
    experiment = load_experiment([EXPERIMENTS / "smoke.yaml", second])
    assert experiment.data["plugins"][0] == "plugins.inspection" and len(experiment.data["plugins"]) == 2


def test_yaml_merge_keys_may_be_overridden_and_a_base_must_be_a_mapping(tmp_path):
    merged = tmp_path / "merged.yaml"
    merged.write_text(f"name: merged\nextends: {EXPERIMENTS / 'smoke.yaml'}\nenv:\n  rewards:\n"
                      "    delta_v: &dv {plugin: delta_v, source: sim.delta_v, weight: 0.01}\n"
                      "    other: {<<: *dv, weight: 0.02}\n")
    assert load_experiment(merged).parameter("rewards.other.weight") == 0.02
    (tmp_path / "scalar.yaml").write_text("5\n")
    child = tmp_path / "child.yaml"
    child.write_text(f"name: c\nextends: [{EXPERIMENTS / 'smoke.yaml'}, scalar.yaml]\n")
    with pytest.raises(ExperimentError, match=r"scalar\.yaml: an extended file must hold a mapping"):
        load_experiment(child)


def test_a_nested_parameter_error_lists_that_models_keys_without_plugin():
    with pytest.raises(ExperimentError) as err:
        load_experiment(EXPERIMENTS / "smoke.yaml", ["env.simulator.initial.foo=1"])
    assert "allowed: keys radius," in str(err.value) and "plugin" not in str(err.value).split("allowed:")[1]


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


def test_the_episode_figure_labels_steps_and_light_only_where_the_env_has_them():
    from corl_inspect.evaluation.episode_figure import draw_episode
    from corl_inspect.evaluation.episode_record import record_episodes

    data = load_experiment(EXPERIMENTS / "smoke.yaml").to_plain()
    del data["env"]["info"]["time"]  # no time: the figure counts steps
    del data["report"]["episode"]["light_direction"]
    data["metrics"] = {k: v for k, v in data["metrics"].items() if v["info"] != "time"}
    experiment = load_experiment(data)
    record = record_episodes(experiment, lambda obs: np.zeros((len(obs), 3)), [0], 7)[0]
    fig = draw_episode(record, "smoke")
    assert fig.axes[-1].get_xlabel() == "step" and "light" not in fig._suptitle.get_text()
    plt.close(fig)
