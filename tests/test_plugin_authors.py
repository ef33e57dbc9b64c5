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
    episode = info["episode"]
    np.testing.assert_allclose(episode["fuel_cost"], episode["reward_delta_v"] / episode["l"])
    with pytest.raises(ExperimentError, match="reward term") as err:
        load_experiment(EXPERIMENTS / "smoke.yaml", ["metrics.x={info: reward_terms.fuel, reduce: sum}"])
    assert "reward_terms.delta_v" in str(err.value)
    with pytest.raises(ExperimentError, match="metrics.reward_crash: each reward term"):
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


# --- experiment files ---------------------------------------------------------------------------

@pytest.mark.parametrize("override, allowed", [
    ("training.timestep=1", "keys timesteps, seeds,"),
    ("algorithm.lrr=1", "keys lr, gamma,"),
    ("env.sensor={}", "keys simulator, actuators, filters, sensors,"),
    ("metrics.delta_v.reduc=sum", "keys info, reduce, label, scale, better"),
    ("training.evaluation.evry=1", "keys every, episodes, seed, overrides"),
    ("training.curricula.delta_v_weight.stp=1", "keys parameter, metric,"),
    ("report.episode.positon=x", "keys position, velocity,"),
])
def test_an_unknown_key_is_answered_with_its_own_sections_keys(override, allowed):
    with pytest.raises(ExperimentError) as err:
        load_experiment(EXPERIMENTS / "smoke.yaml", [override])
    assert f"allowed: {allowed}" in str(err.value), str(err.value)
    assert str(err.value).startswith(f"--set {override}: {override.split('=')[0]}")


def test_a_key_given_twice_is_refused_with_both_places(tmp_path):
    path = tmp_path / "twice.yaml"
    path.write_text(f"name: twice\nextends: {EXPERIMENTS / 'smoke.yaml'}\nenv:\n  simulator:\n    mass: 12\n"
                    "    num_points: 20\n    mass: 13\n")
    with pytest.raises(ExperimentError, match=r"the key 'mass' is given twice: at line 5, column 5 and at line 7, "
                                              r"column 5") as err:
        load_experiment(path)
    assert err.value.file.endswith("twice.yaml")


@pytest.mark.parametrize("content, problem", [
    (b"", "the file is empty"),
    (b"# only a comment\n", "the file is empty"),
    (b"\x89PNG\r\n\x1a\n\x00\x00", "not a text file: byte 0 is not UTF-8"),
])
def test_empty_and_binary_files_are_refused_naming_them(tmp_path, content, problem, capsys):
    path = tmp_path / "broken.yaml"
    path.write_bytes(content)
    assert main(["check", str(path)]) == 2
    errors = [line for line in capsys.readouterr().err.splitlines() if not line.startswith("#")]
    assert len(errors) == 1 and errors[0].startswith(f"error: {path}: {problem}"), errors


def test_a_folder_is_refused_as_a_folder(tmp_path, capsys):
    (tmp_path / "a.yaml").write_text("name: a\n")
    assert main(["check", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "this is a folder, not an experiment file" in err and "a.yaml" in err, err


def test_a_seed_given_twice_is_refused(capsys):
    assert main(["train", str(EXPERIMENTS / "smoke.yaml"), "--seeds", "0", "0"]) == 2
    assert "seed 0 given more than once" in capsys.readouterr().err


def test_a_child_files_plugins_add_to_its_parents(tmp_path):
    (tmp_path / "extra.py").write_text(BAD_PLUGINS)
    child = tmp_path / "child.yaml"
    child.write_text(f"name: child\nextends: {EXPERIMENTS / 'own_plugins' / 'speed_limit.yaml'}\n"
                     "plugins: [plugins.inspection, extra.py]\n")
    experiment = load_experiment(child)
    assert experiment.data["plugins"] == ["plugins.inspection", str(EXPERIMENTS / "own_plugins" / "speed.py"),
                                          str(tmp_path / "extra.py")]
    assert "speed" in experiment.registry.names("sensor") and "nan_reward" in experiment.registry.names("reward")


def test_a_missing_plugin_module_or_file_says_how_to_name_one(tmp_path):
    with pytest.raises(ExperimentError, match="PYTHONPATH.*plugins: \\[path/to/module.py\\]"):
        load_experiment(EXPERIMENTS / "smoke.yaml", ["plugins=[my_rewards]"])
    child = tmp_path / "child.yaml"
    child.write_text(f"name: child\nextends: {EXPERIMENTS / 'smoke.yaml'}\nplugins: [nowhere/my_rewards.py]\n")
    with pytest.raises(ExperimentError, match="plugin file not found") as err:
        load_experiment(child)
    assert str(tmp_path / "nowhere" / "my_rewards.py") in str(err.value)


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
