"""Experiment files a plugin author gets wrong: each refused with one error naming the file and
the key, and what is allowed (split from test_plugin_authors.py)."""
import pytest

from corl_inspect import ExperimentError, load_experiment
from corl_inspect.cli import main
from tests.conftest import EXPERIMENTS
from tests.test_plugin_outputs import BAD_PLUGINS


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
