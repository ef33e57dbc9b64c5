"""The inspection RTA filter's refusals of bad configuration: a start outside the safe set when
safe starts are asked for, constants that empty the safe set, run-time changes of the dones it
was built from, and the state and dones it must be given; each one error naming file and key."""
import numpy as np
import pytest

from corl_inspect import ExperimentError, load_experiment, make_env
from tests.conftest import EXPERIMENTS

RTA = EXPERIMENTS / "rta_binary.yaml"


def test_safe_starts_refuses_an_episode_that_starts_outside():
    """One error naming the file that configured the filter, the key `safe_starts` and the
    condition the start breaks."""
    env = make_env(load_experiment(RTA, ["env.filters.rta.safe_starts=true"]), num_envs=2, seed=0)
    env.reset(seed=0, options={"position": [[40.0, 0, 0], [60.0, 0, 0]], "velocity": [[-0.6, 0, 0], [0, 0, 0]]})
    with pytest.raises(ExperimentError) as info:
        env.step(np.zeros((2, 3)))
    err = info.value
    assert err.key == "env.filters.rta.safe_starts" and err.file == "--set env.filters.rta.safe_starts=true", str(err)
    assert "copy 0 starts outside the safe set" in str(err) and "breaking speed (short by" in str(err)
    assert "narrow the simulator's initial conditions" in str(err)


@pytest.mark.parametrize("override, problem, key", [
    ("env.filters.rta.speed_limit.base=0.05", "the backup keeps the speed limit", "env.filters.rta.brake_margin"),
    ("env.filters.rta.brake_margin=0.9", "the next brake fits the box", "env.filters.rta.brake_margin"),
    ("env.filters.rta.brake_margin=0.001", "the backup rests inside the lost radius", "env.filters.rta.rest_margin"),
    ("env.actuators.thrusters.max_thrust=0.01", "the next brake fits the box", "env.filters.rta.brake_margin"),
    ("env.dones.crash.buffer=900", "the outer half clears the crash radius", "env.dones.lost.max_distance"),
    ("env.simulator.step_size=60", "the backup keeps the speed limit", "env.filters.rta.brake_margin"),
])
def test_constants_that_empty_the_safe_set_are_refused(override, problem, key):
    """The error names the condition, its first constant as the key (with the file that set it),
    and every other constant the condition weighs with its value and file: the one just changed
    among them, named by its override."""
    with pytest.raises(ExperimentError) as info:
        load_experiment(RTA, [override])
    err = info.value
    assert err.key == key and "the safe set cannot be held" in str(err) and problem in str(err), str(err)
    changed, value = override.split("=")
    assert err.given == float(value) if changed == key else isinstance(err.given, float), str(err)  # the key's value
    changed = override.split("=")[0]
    assert err.file == f"--set {override}" or f"--set {override}" in str(err) or changed == "env.simulator.step_size", str(err)
    if err.file != f"--set {override}":
        assert err.file in ("experiments/parts/rta.yaml", "experiments/inspection_binary.yaml"), str(err)


def test_the_dones_the_filter_was_built_from_stay_as_built_while_it_runs():
    """The filter's walls come from the crash and lost dones when it is built: setting their
    radii at run time (a curriculum) is refused while the filter guards them, allowed without it."""
    env = make_env(load_experiment(RTA), num_envs=2, seed=0)
    for path in ("env.dones.crash.buffer", "dones.lost.max_distance"):
        with pytest.raises(ExperimentError, match="env.filters.rta was built from env.dones.") as info:
            env.set_parameter(path, 10.0)
        assert info.value.key == path
    assert env.get_parameter("env.dones.crash.buffer") == 5.0  # reading is not changing
    plain = make_env(load_experiment(EXPERIMENTS / "inspection_binary.yaml"), num_envs=2, seed=0)
    plain.set_parameter("env.dones.crash.buffer", 10.0)
    assert plain.get_parameter("env.dones.crash.buffer") == 10.0


@pytest.mark.parametrize("override", ["env.filters.rta.position=sim.velocity", "env.filters.rta.velocity=sim.position"])
def test_the_filter_reads_the_state_its_step_predicts(override):
    with pytest.raises(ExperimentError) as info:
        load_experiment(RTA, [override])
    err = info.value
    key = override.split("=")[0]
    assert err.key == key and err.file == f"--set {override}" and err.allowed == "sim." + key.rsplit(".", 1)[1]


def test_the_filter_needs_the_done_it_names():
    with pytest.raises(ExperimentError, match="dones.lost is a 'lost' done; the filter needs a 'crash' one"):
        load_experiment(RTA, ["env.filters.rta.crash=lost"])
    with pytest.raises(ExperimentError, match="no dones entry of this name"):
        load_experiment(RTA, ["env.filters.rta.lost=gone"])
