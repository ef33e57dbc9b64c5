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

The copies are pickled objects of the code that wrote them: unpickled by other code (a plugin
that gained a field since) they would break or, worse, run half-old. So the file opens with a
fingerprint of that code (every source file of the framework and of the env's plugins'
packages), and `load` puts nothing back where the code differs now (or, for a file from before
the fingerprint, where any plugin's fields differ from a freshly built one's): the resume then
goes on from the weights, and says why in the seed's first line of `train.log`.
"""
from __future__ import annotations

import hashlib
import pickle
import random
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import torch

import corl_inspect
from corl_inspect.saved_state import SAMPLING_STATE_FILE

# the SingleAgentEnvRunner's fields that carry sampling from one `sample()` call to the next
RUNNER_FIELDS = ("_needs_initial_reset", "_ongoing_episodes", "_ongoing_episodes_for_metrics",
                 "_done_episodes_for_metrics", "_cached_to_module", "_shared_data")


def local_runner(algorithm) -> Any | None:
    """The env runner that samples in this process, or None where remote ones sample."""
    if algorithm.config.num_env_runners != 0:
        return None
    return getattr(algorithm, "env_runner", None)


def save(algorithm, checkpoint_dir: str | Path, code: str) -> bool:
    """Write the local env runner's sampling state and the random streams, headed by `code`
    (`code_fingerprint` of the code this process runs, taken when it built its env); False
    (nothing written) where sampling is remote."""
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
        data = pickle.dumps({"code": code}, protocol=pickle.HIGHEST_PROTOCOL) + pickle.dumps(
            state, protocol=pickle.HIGHEST_PROTOCOL)
    except (pickle.PicklingError, TypeError, AttributeError) as e:  # a plugin holding what cannot pickle
        warnings.warn(f"the sampling state does not pickle ({e}): a resume from {checkpoint_dir} goes on from "
                      f"the weights, optimiser and curricula, not bit for bit", stacklevel=2)
        return False
    path = Path(checkpoint_dir) / SAMPLING_STATE_FILE
    partial = path.with_name(path.name + ".partial")
    partial.write_bytes(data)
    partial.replace(path)
    return True


def load(algorithm, checkpoint_dir: str | Path, code: str) -> str:
    """Put back what `save` wrote, where it was written by `code` (this process's
    `code_fingerprint`); "" where it did, else why not (the resume then goes on from RLlib's
    state alone): sampling is remote now, the checkpoint has none (older, or sampled remotely),
    the state was written by other code, or another number of copies."""
    path = Path(checkpoint_dir) / SAMPLING_STATE_FILE
    runner = local_runner(algorithm)
    if runner is None or runner.env is None:
        return "this process samples in remote env runners"
    if not path.is_file():
        return "the checkpoint holds no sampling state (older, or sampled by remote env runners)"
    fresh = runner.env.unwrapped.pipeline
    with path.open("rb") as f:
        try:
            first = pickle.load(f)  # the header: plain data, or (older files) the state itself
            if isinstance(first, dict) and "code" in first:
                if first["code"] != code:
                    return "the code changed since its sampling state was written (framework or plugin sources)"
                state = pickle.load(f)
            else:
                state = first
        except (AttributeError, ImportError, EOFError, TypeError, ValueError, pickle.UnpicklingError) as e:
            return f"its sampling state does not unpickle in this code ({type(e).__name__}: {e})"
    if "code" not in first and fields_of(state["env"]["pipeline"]) != fields_of(fresh):
        return ("its sampling state was written by other code (the fields of a plugin or of the pipeline's "
                "bookkeeping differ)")
    if state["env"]["num_envs"] != runner.num_envs:
        return f"its state is of {state['env']['num_envs']} copies, this env has {runner.num_envs}"
    runner.env.unwrapped.restore(state["env"])
    for name, value in state["runner"].items():
        setattr(runner, name, value)
    runner.metrics.set_state(state["runner_metrics"])
    np.random.set_state(state["numpy"])
    random.setstate(state["python"])
    torch.set_rng_state(state["torch"])
    return ""


def code_of(algorithm) -> str:
    """`code_fingerprint` of the local env runner's env ("" where sampling is remote): taken
    once, when the algorithm is set up, so that it is the code this process imported, not what
    the files hold by the time a checkpoint is written."""
    runner = local_runner(algorithm)
    return code_fingerprint(runner.env.unwrapped.pipeline) if runner is not None and runner.env is not None else ""


def source_roots(pipeline) -> list[tuple[Path, bool]]:
    """(folder, recursive) of the framework and of each plugin: its top-level package, or the
    folder of a plugin file loaded by path; resolved, in a fixed order."""
    roots = {(Path(corl_inspect.__file__).resolve().parent, True)}
    for plugin in pipeline.plugins().values():
        module = sys.modules.get(type(plugin).__module__)
        source = getattr(module, "__file__", None)
        if source is None:
            continue
        top = sys.modules.get(module.__name__.split(".")[0])
        if "." in module.__name__ and getattr(top, "__file__", None):
            roots.add((Path(top.__file__).resolve().parent, True))
        else:
            roots.add((Path(source).resolve().parent, False))
    return sorted(roots, key=lambda r: (r[0].name, str(r[0])))


def code_fingerprint(pipeline) -> str:
    """sha256 over every source file (regular `*.py`) below `source_roots`, each named relative
    to its root's name (so a moved clone keeps it)."""
    digest = hashlib.sha256()
    for root, recursive in source_roots(pipeline):
        for file in sorted(root.rglob("*.py") if recursive else root.glob("*.py")):
            if not file.is_file():  # a dangling link (an editor's lock file), a folder named *.py
                continue
            digest.update(f"{root.name}/{file.relative_to(root).as_posix()}\0".encode())
            try:
                digest.update(file.read_bytes())
            except OSError as e:  # unreadable now: counts as other code
                digest.update(f"unreadable: {e.errno}".encode())
    return digest.hexdigest()


def fields_of(pipeline) -> dict[str, tuple]:
    """Each plugin's attribute names and parameter fields as the pickled objects hold them, and
    those of every other object the pipeline holds (its episode bookkeeping, its output checks):
    what an unpickled object of other code would lack or carry over."""
    plugins = pipeline.plugins()
    held = {f"pipeline.{name}": value for name, value in vars(pipeline).items()
            if hasattr(value, "__dict__") and not any(value is p for p in plugins.values())}
    return {where: (sorted(getattr(p, "__dict__", {})), sorted(getattr(getattr(p, "params", None), "__dict__", {})))
            for where, p in (plugins | held).items()} | {"pipeline": (sorted(vars(pipeline)), [])}
