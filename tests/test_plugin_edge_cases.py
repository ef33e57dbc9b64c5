"""Odd plugins found by a new user's review: an actuator with memory across a same-step restart,
a done returning integers, a sensor declaring a non-Box space, Params that accept unknown keys."""
import textwrap
from pathlib import Path

import numpy as np
import pytest

from corl_inspect import ExperimentError, ExperimentVectorEnv, load_experiment
from tests.conftest import EXPERIMENTS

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
