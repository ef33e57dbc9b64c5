"""Every experiment file loads and steps; a user plugin joins through `plugins:`; the CLI."""
import numpy as np
import pytest

from corl_inspect import load_experiment, make_env
from corl_inspect.cli import main
from corl_inspect.registry import Registry
from tests.conftest import BINARY, EXPERIMENTS

PARTS = EXPERIMENTS / "parts"  # fragments that experiments include, not experiments themselves
ALL = sorted(p for p in EXPERIMENTS.rglob("*.yaml") if PARTS not in p.parents)


@pytest.mark.parametrize("part", sorted(PARTS.glob("*.yaml")), ids=lambda p: p.name)
def test_every_fragment_is_included_by_an_experiment(part):
    assert any(f"parts/{part.name}" in p.read_text() for p in ALL), f"{part.name} is included by no experiment"


@pytest.mark.parametrize("path", ALL, ids=[p.name for p in ALL])
def test_every_experiment_file_loads_and_steps(path):
    experiment = load_experiment(path)
    env = make_env(experiment, num_envs=2, seed=0)
    obs, _ = env.reset(seed=0)
    obs, reward, *_ = env.step(np.zeros((2, env.single_action_space.shape[0])))
    assert np.isfinite(obs).all() and np.isfinite(reward).all()
    assert load_experiment(path).to_yaml() == experiment.to_yaml()
    from corl_inspect.grid import grid_of, variants

    for variant in variants(experiment, grid_of(experiment)):  # a grid's every variant loads too
        assert "grid" not in variant.experiment.to_plain()


def test_reproduce_names_only_existing_experiments_and_the_tuned_pair_differs_as_documented():
    makefile = (EXPERIMENTS.parent / "Makefile").read_text()
    names = next(line for line in makefile.splitlines() if line.startswith("REPRODUCE :=")).split(":=")[1].split()
    assert names and all((EXPERIMENTS / f"{n}.yaml").is_file() for n in names), names
    binary, blinn_phong = (load_experiment(EXPERIMENTS / f"tuned_{m}.yaml") for m in ("binary", "blinn_phong"))
    strip = lambda e: {k: v for k, v in e.to_plain().items() if k not in ("name", "description", "env")}  # noqa: E731
    a, b = strip(binary), strip(blinn_phong)
    assert a["training"].pop("seeds") == list(range(5)) and b["training"].pop("seeds") == list(range(10))
    assert a == b  # the same PPO, curriculum and budget
    env_a, env_b = binary.to_plain()["env"], blinn_phong.to_plain()["env"]
    assert env_b["actuators"]["thrusters"].pop("deadband") == 0.05 and "deadband" not in env_a["actuators"]["thrusters"]
    env_a["sensors"].pop("camera"), env_b["sensors"].pop("camera")
    assert env_a == env_b  # otherwise only the camera differs
    assert binary.training.timesteps <= 2_000_000  # the budget


def test_the_papers_two_setups_differ_only_in_the_light_model(binary, blinn_phong):
    cameras = [e.data["env"]["sensors"]["camera"]["illumination"]["model"] for e in (binary, blinn_phong)]
    assert cameras == ["binary", "blinn_phong"]
    strip = lambda d: {k: v for k, v in d["env"].items() if k != "sensors"}  # noqa: E731
    assert strip(binary.data) == strip(blinn_phong.data)


def test_example_reward_plugin_is_used_by_name():
    experiment = load_experiment(EXPERIMENTS / "example_proximity_reward.yaml")
    env = make_env(experiment, num_envs=2)
    env.reset(seed=0, options={"position": [[80.0, 0, 0], [200.0, 0, 0]], "velocity": [0, 0, 0]})
    _, _, _, _, info = env.step(np.zeros((2, 3)))
    np.testing.assert_array_equal(info["reward_terms"]["proximity"], [0.0005, 0.0])
    env.set_parameter("rewards.proximity.weight", 0.01)
    _, _, _, _, info = env.step(np.zeros((2, 3)))
    assert info["reward_terms"]["proximity"][0] == 0.01


def test_installed_entry_point_provides_the_inspection_plugins():
    registry = Registry.from_modules([], use_entry_points=True)
    assert "cw_inspection" in registry.names("simulator")


def test_registry_refuses_two_classes_under_one_name(tmp_path, monkeypatch):
    (tmp_path / "dupe_plugins.py").write_text(
        "from plugins.inspection.rewards import ObservedPoints\n"
        "class Other(ObservedPoints):\n    pass\n"
        "PLUGINS = (Other,)\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(Exception, match="two reward plugins are named 'observed_points'"):
        Registry.from_modules(["plugins.inspection", "dupe_plugins"])


def test_cli_check_and_rollout(capsys):
    assert main(["check", str(BINARY), "--set", "env.rewards.delta_v.weight=0.01"]) == 0
    assert "weight: 0.01" in capsys.readouterr().out
    assert main(["rollout", str(BINARY), "--episodes", "3", "--num-envs", "3"]) == 0
    out = capsys.readouterr().out
    assert "3 episodes" in out and "inspected_fraction" in out and "delta_v" in out


def test_cli_reports_a_bad_file_in_one_line(capsys, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(f"extends: {BINARY}\nenv: {{simulator: {{step_size: 0}}}}\n")
    assert main(["rollout", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "bad.yaml" in err and "env.simulator.step_size" in err


def test_cli_check_asks_rllib_about_what_only_rllib_knows(capsys):
    assert main(["check", str(BINARY), "--set", "algorithm.rllib={training: {grad_clipp: 1.0}}"]) == 2
    err = capsys.readouterr().err
    assert "algorithm.rllib.training" in err and "RLlib refused it" in err
