"""A checkpoint's sampling state is put back only into the code that wrote it.

The state is the env's pickled copies: unpickled by other code (a plugin that gained a field, as
the RTA's shadow draw did) they break at the first step or run half-old. Measured: seeds of a
row-(b) study resumed after such a change died with AttributeError '_shadow' twice in a row.
These tests drive `sampling_state.save` and `load` on a stand-in for RLlib's local env runner.
"""
from __future__ import annotations

import pickle
from types import SimpleNamespace

import numpy as np

from corl_inspect import load_experiment, make_env
from corl_inspect.saved_state import SAMPLING_STATE_FILE
from corl_inspect.training import sampling_state
from tests.conftest import EXPERIMENTS

SMOKE = EXPERIMENTS / "smoke.yaml"


class _Metrics:
    def __init__(self) -> None:
        self.state = {"seen": 1}

    def get_state(self) -> dict:
        return dict(self.state)

    def set_state(self, state: dict) -> None:
        self.state = dict(state)


def _algorithm(num_envs: int = 3, seed: int = 0):
    env = make_env(load_experiment(SMOKE), num_envs=num_envs, seed=seed)
    env.reset(seed=seed)
    runner = SimpleNamespace(env=SimpleNamespace(unwrapped=env), num_envs=num_envs, metrics=_Metrics(),
                             _ongoing_episodes=["episode under way"])
    return SimpleNamespace(config=SimpleNamespace(num_env_runners=0), env_runner=runner), env


def _steps(env, n: int = 5) -> np.ndarray:
    rng = np.random.default_rng(7)
    return np.stack([env.step(rng.uniform(-1, 1, (env.num_envs, 3)))[0] for _ in range(n)])


def _written_mid_episode(tmp_path):
    """An env 20 steps in, its sampling state saved: (env, the file's header, its state)."""
    written, env = _algorithm()
    _steps(env, 20)
    sampling_state.save(written, tmp_path, sampling_state.code_of(written))
    with (tmp_path / SAMPLING_STATE_FILE).open("rb") as f:
        return env, pickle.load(f), pickle.load(f)


def test_the_same_code_goes_on_bit_for_bit(tmp_path):
    written, env = _algorithm()
    _steps(env, 20)  # mid-episode
    assert sampling_state.save(written, tmp_path, sampling_state.code_of(written))
    expected = _steps(env)
    loaded, fresh = _algorithm(seed=5)  # a new process: other starts
    assert sampling_state.load(loaded, tmp_path, sampling_state.code_of(loaded)) == ""
    assert np.array_equal(_steps(loaded.env_runner.env.unwrapped), expected)
    assert loaded.env_runner._ongoing_episodes == ["episode under way"]


def test_a_state_from_other_code_is_not_put_back_and_says_why(tmp_path):
    env, header, state = _written_mid_episode(tmp_path)
    assert len(header["code"]) == 64
    path = tmp_path / SAMPLING_STATE_FILE
    path.write_bytes(pickle.dumps({"code": "0" * 64}) + pickle.dumps(state))  # written by other sources
    loaded, fresh = _algorithm(seed=5)
    before = _algorithm(seed=5)[1]
    why = sampling_state.load(loaded, tmp_path, sampling_state.code_of(loaded))
    assert "the code changed" in why
    # nothing was put back: the env goes on from its own fresh start
    assert loaded.env_runner.env.unwrapped is fresh and np.array_equal(_steps(fresh), _steps(before))
    assert not hasattr(loaded.env_runner, "_ongoing_episodes_for_metrics")


def test_an_older_state_without_a_fingerprint_is_put_back_only_where_every_field_matches(tmp_path):
    env, _, state = _written_mid_episode(tmp_path)
    path = tmp_path / SAMPLING_STATE_FILE
    path.write_bytes(pickle.dumps(state))  # the format before the fingerprint: the state alone
    expected = _steps(env)
    loaded, _ = _algorithm(seed=5)
    assert sampling_state.load(loaded, tmp_path, "") == ""
    assert np.array_equal(_steps(loaded.env_runner.env.unwrapped), expected)

    # a plugin written by code that did not have one of today's fields
    plugin = state["env"]["pipeline"].plugins()["rewards.delta_v"]
    del plugin.__dict__[next(iter(vars(plugin)))]
    path.write_bytes(pickle.dumps(state))
    loaded, fresh = _algorithm(seed=5)
    assert "fields of a plugin" in sampling_state.load(loaded, tmp_path, "")
    assert loaded.env_runner.env.unwrapped is fresh


def test_an_older_state_whose_episode_bookkeeping_has_other_fields_is_not_put_back(tmp_path):
    """The pipeline's own objects count too: an accumulator of the layout before the metrics
    became one array (same pipeline attribute names) would break the first step after resume."""
    env, _, state = _written_mid_episode(tmp_path)
    old = state["env"]["pipeline"].episodes
    old.__dict__ = {"metrics": {}, "returns": old.returns, "lengths": old.lengths, "started_at": old.started_at,
                    "values": {}}  # the fields that layout had
    (tmp_path / SAMPLING_STATE_FILE).write_bytes(pickle.dumps(state))  # no header: from before the fingerprint
    loaded, fresh = _algorithm(seed=5)
    assert "bookkeeping differ" in sampling_state.load(loaded, tmp_path, "")
    assert loaded.env_runner.env.unwrapped is fresh
    _steps(fresh)  # and it steps


def test_a_checkpoint_without_sampling_state_says_so(tmp_path):
    loaded, _ = _algorithm()
    assert "holds no sampling state" in sampling_state.load(loaded, tmp_path, "")
    loaded.config.num_env_runners = 2
    assert "remote env runners" in sampling_state.load(loaded, tmp_path, "")


def test_a_state_that_does_not_unpickle_in_this_code_says_so(tmp_path):
    """A header of this code over a state that cannot be unpickled (a class since renamed):
    a reason, not a crash of the resume."""
    loaded, _ = _algorithm()
    code = sampling_state.code_of(loaded)
    (tmp_path / SAMPLING_STATE_FILE).write_bytes(pickle.dumps({"code": code}) + b"\x80\x05c__no_such_module__\nGone\n.")
    assert "does not unpickle" in sampling_state.load(loaded, tmp_path, code)


def test_the_code_is_the_one_taken_when_the_process_set_up_not_the_files_at_save(tmp_path):
    """Sources edited while a seed trains (a plugin changed under a running study): its later
    checkpoints carry the fingerprint of the code it runs, so a resume on the edited code refuses
    them instead of unpickling old objects into new classes."""
    plugin, path = _flat_experiment(tmp_path)
    written = SimpleNamespace(config=SimpleNamespace(num_env_runners=0), env_runner=SimpleNamespace(
        env=SimpleNamespace(unwrapped=make_env(load_experiment(path), num_envs=2, seed=0)), num_envs=2,
        metrics=_Metrics()))
    written.env_runner.env.unwrapped.reset(seed=0)
    at_setup = sampling_state.code_of(written)
    plugin.write_text(FLAT + "# edited while training\n")
    sampling_state.save(written, tmp_path, at_setup)
    assert "the code changed" in sampling_state.load(written, tmp_path, sampling_state.code_of(written))


def test_the_fingerprint_follows_the_plugin_sources_not_the_parameters(tmp_path):
    a = make_env(load_experiment(SMOKE), num_envs=2, seed=0).pipeline
    b = make_env(load_experiment(SMOKE, ["env.rewards.delta_v.weight=0.5"]), num_envs=4, seed=1).pipeline
    assert sampling_state.code_fingerprint(a) == sampling_state.code_fingerprint(b)


def test_the_fingerprint_reads_a_plugin_files_source(tmp_path):
    """A plugin loaded from a file next to the experiment: an edit of that file is other code."""
    plugin, path = _flat_experiment(tmp_path)
    pipeline = make_env(load_experiment(path), num_envs=2, seed=0).pipeline
    before = sampling_state.code_fingerprint(pipeline)
    (tmp_path / ".#flat.py").symlink_to(tmp_path / "absent")  # an editor's lock file: a dangling link
    assert sampling_state.code_fingerprint(pipeline) == before
    plugin.write_text(FLAT + "# an edit\n")
    assert sampling_state.code_fingerprint(pipeline) != before


def _flat_experiment(tmp_path):
    plugin = tmp_path / "flat.py"
    plugin.write_text(FLAT)
    path = tmp_path / "flat.yaml"
    path.write_text(f"name: f\nextends: {SMOKE}\nplugins: [flat.py]\n"
                    "env:\n  rewards:\n    flat: {plugin: flat_reward}\n")
    return plugin, path


FLAT = '''
import numpy as np
from corl_inspect.plugin import Params, Reward

class Flat(Reward):
    name = "flat_reward"
    Params = Params

    def compute(self, signals, dones):
        return np.zeros(self.num_envs)

PLUGINS = (Flat,)
'''
