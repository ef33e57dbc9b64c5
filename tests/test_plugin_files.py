"""Plugin files named by an experiment or on the command line: import failures are one error naming
the experiment, two files defining one name are named by file, paths resolve where the user stands."""
import re
import shutil

import pytest

from corl_inspect import ExperimentError, load_experiment
from corl_inspect.cli import main
from tests.conftest import EXPERIMENTS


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
