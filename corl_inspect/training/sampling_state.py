"""What a checkpoint holds beyond RLlib's own, so that a resumed seed goes on bit for bit.

RLlib's checkpoint has the weights, the optimiser and the connectors. It does not have the
sampling env runner's copies in the middle of their episodes, its episodes under way (the rest
of each is sampled into the next batch) or the process's random streams (numpy's global one,
which shuffles the minibatches; Python's; torch's, which draws the actions). Without them a
resumed seed restarts its copies and draws its starts and noise from its seed's beginning
again: a run of the same recipe, not the bits of a run never stopped. `save` pickles them into
`sampling_state.pkl` beside RLlib's files; `load` puts them back. Only where sampling runs in the
trial's own process (`algorithm.num_env_runners: 0`, the default): remote env runners live in
other processes, and a resume of such a run goes on from the weights as before.
"""
from __future__ import annotations

import pickle
import random
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import torch

from corl_inspect.saved_state import SAMPLING_STATE_FILE

# the SingleAgentEnvRunner's fields that carry sampling from one `sample()` call to the next
RUNNER_FIELDS = ("_needs_initial_reset", "_ongoing_episodes", "_ongoing_episodes_for_metrics",
                 "_done_episodes_for_metrics", "_cached_to_module", "_shared_data")


def local_runner(algorithm) -> Any | None:
    """The env runner that samples in this process, or None where remote ones sample."""
    if algorithm.config.num_env_runners != 0:
        return None
    return getattr(algorithm, "env_runner", None)


def save(algorithm, checkpoint_dir: str | Path) -> bool:
    """Write the local env runner's sampling state and the random streams; False (nothing
    written) where sampling is remote."""
    runner = local_runner(algorithm)
    if runner is None or runner.env is None:
        return False
    state = {
        "env": runner.env.unwrapped.state(),  # the env itself holds RLlib's entry point, a lambda
        "runner": {name: getattr(runner, name) for name in RUNNER_FIELDS if hasattr(runner, name)},
        "runner_metrics": runner.metrics.get_state(),
        "numpy": np.random.get_state(),
        "python": random.getstate(),
        "torch": torch.get_rng_state(),
    }
    try:
        data = pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL)
    except (pickle.PicklingError, TypeError, AttributeError) as e:  # a plugin holding what cannot pickle
        warnings.warn(f"the sampling state does not pickle ({e}): a resume from {checkpoint_dir} goes on from "
                      f"the weights, optimiser and curricula, not bit for bit", stacklevel=2)
        return False
    path = Path(checkpoint_dir) / SAMPLING_STATE_FILE
    partial = path.with_name(path.name + ".partial")
    partial.write_bytes(data)
    partial.replace(path)
    return True


def load(algorithm, checkpoint_dir: str | Path) -> bool:
    """Put back what `save` wrote; False where the checkpoint has none (one from before this
    file existed, or from remote sampling) or sampling is remote now: the resume then goes on
    from RLlib's state alone."""
    path = Path(checkpoint_dir) / SAMPLING_STATE_FILE
    runner = local_runner(algorithm)
    if runner is None or not path.is_file():
        return False
    state = pickle.loads(path.read_bytes())
    if runner.env is None or state["env"]["num_envs"] != runner.num_envs:
        return False  # another number of copies: nothing to go on from
    runner.env.unwrapped.restore(state["env"])
    for name, value in state["runner"].items():
        setattr(runner, name, value)
    runner.metrics.set_state(state["runner_metrics"])
    np.random.set_state(state["numpy"])
    random.setstate(state["python"])
    torch.set_rng_state(state["torch"])
    return True
