"""Every kind of bad experiment gets one clear error naming the file, the key and what is allowed."""
import re
import textwrap

import pytest
import yaml

from corl_inspect import ExperimentError, load_experiment
from tests.conftest import BINARY, EXPERIMENTS


def write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def child(tmp_path, body, name="child.yaml"):
    """An experiment that extends the real binary one and changes a little."""
    return write(tmp_path, name, f"extends: {BINARY}\n" + textwrap.dedent(body))


def error_of(*args, **kwargs) -> ExperimentError:
    with pytest.raises(ExperimentError) as info:
        load_experiment(*args, **kwargs)
    return info.value


def test_broken_yaml_names_file_and_line(tmp_path):
    path = write(tmp_path, "broken.yaml", "name: x\nenv: [unclosed\n")
    err = error_of(path)
    assert "broken.yaml" in str(err) and "line" in str(err) and "not valid YAML" in str(err)


def test_missing_key(tmp_path):
    data = yaml.safe_load(BINARY.read_text())
    del data["env"]["simulator"]["mass"]
    path = write(tmp_path, "missing.yaml", yaml.safe_dump(data))
    err = error_of(path)
    assert err.key == "env.simulator.mass" and "Field required" in str(err) and "missing.yaml" in str(err)


def test_wrong_type_names_what_was_given(tmp_path):
    err = error_of(child(tmp_path, "env: {simulator: {mass: heavy}}"))
    assert err.key == "env.simulator.mass" and "'heavy'" in str(err) and "child.yaml" in str(err)


def test_out_of_range_value(tmp_path):
    err = error_of(child(tmp_path, "env: {actuators: {thrusters: {max_thrust: -1}}}"))
    assert err.key == "env.actuators.thrusters.max_thrust" and "greater than 0" in str(err)
    assert err.file.endswith("child.yaml")


def test_out_of_range_nested_value(tmp_path):
    err = error_of(child(tmp_path, "env: {simulator: {initial: {radius: [100, 50]}}}"))
    assert err.key.startswith("env.simulator.initial") and "low <= high" in str(err)


def test_value_from_base_file_names_the_base(tmp_path):
    write(tmp_path, "base.yaml", BINARY.read_text().replace("mass: 12.0", "mass: -12.0"))
    top = write(tmp_path, "top.yaml", "extends: base.yaml\nname: top\n")
    err = error_of(top)
    assert err.file.endswith("base.yaml") and err.key == "env.simulator.mass"


def test_unknown_plugin_lists_known_names_and_the_closest(tmp_path):
    err = error_of(child(tmp_path, "env: {rewards: {observed_points: {plugin: observed_pionts}}}"))
    text = str(err)
    assert err.key == "env.rewards.observed_points.plugin" and "'observed_pionts'" in text
    assert "did you mean 'observed_points'" in text and "delta_v" in text and "done_reward" in text


def test_unknown_parameter_lists_allowed_keys(tmp_path):
    err = error_of(child(tmp_path, "env: {rewards: {delta_v: {wieght: 0.1}}}"))
    assert err.key == "env.rewards.delta_v.wieght" and "weight" in err.allowed and "source" in err.allowed


def test_unknown_top_level_key(tmp_path):
    err = error_of(child(tmp_path, "algorithmz: {}"))
    assert err.key == "algorithmz" and "Extra inputs are not permitted" in str(err)


def test_include_cycle(tmp_path):
    write(tmp_path, "a.yaml", "extends: b.yaml\nname: a\n")
    write(tmp_path, "b.yaml", "extends: a.yaml\nname: b\n")
    err = error_of(tmp_path / "a.yaml")
    assert "include cycle" in str(err) and "a.yaml -> " in str(err) and "b.yaml" in str(err)


def test_include_tag_cycle(tmp_path):
    write(tmp_path, "x.yaml", "inner: !include y.yaml\n")
    write(tmp_path, "y.yaml", "inner: !include x.yaml\n")
    assert "include cycle" in str(error_of(tmp_path / "x.yaml"))


def test_include_tag_resolves_relative_to_the_including_file(tmp_path):
    (tmp_path / "parts").mkdir()
    write(tmp_path, "parts/camera.yaml", "plugin: inspection_camera\nillumination: {model: binary}\n")
    exp = load_experiment(child(tmp_path, "env: {sensors: {camera: !include parts/camera.yaml}}"))
    assert exp.name == "inspection_binary"


def test_a_bad_value_in_an_included_file_names_that_file(tmp_path):
    """`!include` (at any depth) keeps the origin of every key it brings: an error names the
    included file, not the one including it."""
    (tmp_path / "parts").mkdir()
    write(tmp_path, "parts/light.yaml", "model: binary\ntoo_dark: 7\n")
    write(tmp_path, "parts/camera.yaml", "plugin: inspection_camera\nillumination: !include light.yaml\n")
    err = error_of(child(tmp_path, "env: {sensors: {camera: !include parts/camera.yaml}}"))
    assert err.file.endswith("parts/light.yaml"), str(err)
    assert err.key.startswith("env.sensors.camera.illumination"), str(err)
    err = error_of(child(tmp_path, "env: {sensors: {camera: !include parts/camera.yaml}}"),
                   ["env.sensors.camera.plugin=nope"])
    assert err.file == "--set env.sensors.camera.plugin=nope"  # an override still names itself


def test_unsafe_yaml_tag_is_refused(tmp_path):
    path = write(tmp_path, "evil.yaml", "name: !!python/object/apply:os.system ['echo hacked']\n")
    err = error_of(path)
    assert "evil.yaml" in str(err) and "python/object" in str(err)


def test_missing_file():
    err = error_of("experiments/does_not_exist.yaml")
    assert "file not found" in str(err) and "does_not_exist.yaml" in str(err)


def test_missing_extended_file_names_the_extending_file(tmp_path):
    err = error_of(write(tmp_path, "lonely.yaml", "extends: nowhere.yaml\n"))
    assert "lonely.yaml" in str(err) and "nowhere.yaml" in str(err)


def test_bad_override_text_and_value():
    assert "KEY=VALUE" in str(error_of(BINARY, overrides=["env.simulator.mass"]))
    err = error_of(BINARY, overrides=["env.simulator.mass=-3"])
    assert err.file == "--set env.simulator.mass=-3" and err.key == "env.simulator.mass"
    err = error_of(BINARY, overrides=["name.inner=3"])
    assert "not a mapping" in str(err)


def test_override_replaces_values():
    exp = load_experiment(BINARY, overrides=["env.rewards.observed_points.weight=0.2", "name=custom"])
    assert exp.name == "custom"
    assert [c.params.weight for c in exp.section("rewards") if c.key == "observed_points"] == [0.2]


def test_unknown_signal_lists_what_exists(tmp_path):
    err = error_of(child(tmp_path, "env: {observation: {inspected: {source: camera.nope}}}"))
    assert err.key == "env.observation.inspected.source" and "camera.inspected_count" in err.allowed


def test_sensor_read_before_it_is_built(tmp_path):
    err = error_of(child(tmp_path, "env: {rewards: {crash: {done: explode}}}"))
    assert err.key == "env.rewards.crash.done" and "dones.explode" in str(err)


def test_missing_plugin_key(tmp_path):
    err = error_of(child(tmp_path, "env: {dones: {extra: {steps: 3}}}"))
    assert err.key == "env.dones.extra.plugin" and "max_steps" in err.allowed


def test_unknown_plugin_module(tmp_path):
    err = error_of(child(tmp_path, "plugins: [plugins.inspection, no_such_module]"))
    assert err.key == "plugins" and "no_such_module" in str(err)


def test_reserved_component_name(tmp_path):
    err = error_of(child(tmp_path, "env: {sensors: {sim: {plugin: sim_state, field: time}}}"))
    assert "reserved" in str(err)


def test_a_reward_key_starting_with_an_underscore_is_refused(tmp_path):
    """A reward's key names its term in info['reward_terms'], beside gymnasium's '_' + key masks."""
    err = error_of(child(tmp_path, "env: {rewards: {_bonus: {plugin: done_reward, done: timeout, value: 1.0}}}"))
    assert err.key == "env.rewards._bonus" and "child.yaml" in str(err) and "not starting with _" in str(err)


def test_sim_state_field_that_does_not_exist(tmp_path):
    err = error_of(child(tmp_path, "env: {sensors: {position: {field: positon}}}"))
    assert err.key == "env.sensors.position" and "positon" in str(err) and "position" in str(err)


def test_a_later_file_replaces_values(tmp_path):
    later = write(tmp_path, "later.yaml", "env: {rewards: {delta_v: {weight: 0.02}}}\n")
    exp = load_experiment([BINARY, later])
    assert [c.params.weight for c in exp.section("rewards") if c.key == "delta_v"] == [0.02]
    err = error_of([BINARY, write(tmp_path, "worse.yaml", "env: {rewards: {delta_v: {weight: -2}}}\n")])
    assert err.file.endswith("worse.yaml")


def test_metric_of_an_unknown_info_key(tmp_path):
    err = error_of(child(tmp_path, "metrics: {fuel: {info: fuel_used, reduce: sum}}"))
    assert err.key == "metrics.fuel.info" and "delta_v" in err.allowed


def test_a_metric_of_a_vector_info_key_is_refused_when_the_env_is_built(tmp_path):
    from corl_inspect import make_env

    path = child(tmp_path, "metrics: {where: {info: position, reduce: last}}")
    with pytest.raises(ExperimentError) as info:
        make_env(load_experiment(path), num_envs=2, seed=0)
    err = info.value
    assert err.key == "metrics.where.info" and err.file == str(path) and err.given == "position", str(err)
    assert "env.info position (sim.position) is (3,) per copy" in str(err)
    assert "inspected_fraction" in err.allowed and "position" not in err.allowed.split(", ")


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


def test_a_weighted_signal_of_more_than_one_number_per_copy_names_its_source():
    with pytest.raises(ExperimentError) as info:
        load_experiment(EXPERIMENTS / "smoke.yaml", ["env.rewards.bad={plugin: weighted_signal, source: sim.position, weight: -0.1}"])
    err = info.value
    assert err.key == "env.rewards.bad.source" and err.given == "sim.position", str(err)
    assert "weighted_signal cannot be built: the signal is not one number per copy (its shape per copy is (3,))" in str(err)
    assert err.file.startswith("--set env.rewards.bad"), err.file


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
