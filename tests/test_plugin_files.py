"""Plugin files named by an experiment or on the command line: import failures are one error naming
the experiment, two files defining one name are named by file, paths resolve where the user stands."""
import re
import shutil

import numpy as np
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


PICKY = '''
import numpy as np
from pydantic import Field
from corl_inspect.plugin import ParameterError, Params, Reward

class PickyParams(Params):
    limit: float = Field(description="m")
    weight: float = Field(description="per step")

class Picky(Reward):
    name = "picky"
    Params = PickyParams
    tunable = ("weight", "limit")

    def __init__(self, params, context):
        super().__init__(params, context)
        _, crash = context.configured("dones", "crash")
        if params.limit < crash.buffer:
            raise ParameterError("the limit lies inside the crash buffer", "limit", given=params.limit,
                                 allowed="at least the crash buffer", weighs=("env.dones.crash.buffer",))

    def compute(self, signals, dones):
        if self.params.weight < 0:
            raise ParameterError("a negative weight pays for nothing", "weight", given=self.params.weight,
                                 allowed="0 or more", weighs=("limit", "env.simulator.mass"))
        return np.full(self.num_envs, self.params.weight)

PLUGINS = (Picky,)
'''


def test_a_plugins_parameter_error_names_the_file_and_key_at_build_and_while_it_runs(tmp_path):
    """`ParameterError` from a plugin file's reward, in `__init__` (naming another component's
    parameter it weighs, with its value and file) and while it runs (a value set at run time)."""
    from corl_inspect import make_env

    (tmp_path / "picky.py").write_text(PICKY)
    path = tmp_path / "picky.yaml"
    path.write_text(f"name: p\nextends: {EXPERIMENTS / 'smoke.yaml'}\nplugins: [picky.py]\n"
                    "env:\n  rewards:\n    picky: {plugin: picky, limit: 20.0, weight: 0.1}\n")
    with pytest.raises(ExperimentError) as info:
        load_experiment(path, ["env.dones.crash.buffer=30"])
    err = info.value
    assert err.file == str(path) and err.key == "env.rewards.picky.limit" and err.given == 20.0, str(err)
    assert "picky cannot be built: the limit lies inside the crash buffer" in str(err)
    assert "it weighs env.dones.crash.buffer = 30 (--set env.dones.crash.buffer=30)" in str(err)
    env = make_env(load_experiment(path), num_envs=2, seed=0)
    env.reset(seed=0)
    env.set_parameter("env.rewards.picky.weight", -1.0)  # as a curriculum would
    env.set_parameter("env.rewards.picky.limit", 25.0)
    with pytest.raises(ExperimentError) as info:
        env.step(np.zeros((2, 3)))
    err = info.value
    assert err.file == str(path) and err.key == "env.rewards.picky.weight" and err.given == -1.0, str(err)
    assert "picky while running: a negative weight pays for nothing" in str(err)
    # what it weighs, named the same way as at build time, with the value the plugin holds now
    assert f"it weighs env.rewards.picky.limit = 25.0 ({path})" in str(err), str(err)
    assert f"env.simulator.mass = {env.pipeline.simulator.params.mass!r} (" in str(err), str(err)  # the simulator's too
