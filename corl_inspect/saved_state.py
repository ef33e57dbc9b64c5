"""The files inside one checkpoint folder, and the one order of checkpoints.

    checkpoint_<i>/
        rllib_checkpoint.json, learner_group/...   RLlib's checkpoint (`check_checkpoint`)
        curricula.json      the trainer's own state: curricula, env steps, iteration
        sampling_state.pkl  what a bit-for-bit resume needs (`training.sampling_state`)
        complete.json       written once the checkpoint is whole on disk (resume starts there)

The state and the mark are replaced atomically (`files.write_text`).
"""
from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

from corl_inspect.errors import ExperimentError
from corl_inspect.files import write_text

TRAINER_STATE_FILE = "curricula.json"  # inside each checkpoint; the name older runs have
CHECKPOINT_MARK_FILE = "complete.json"  # inside each checkpoint, once it is whole on disk: iteration, env steps
SAMPLING_STATE_FILE = "sampling_state.pkl"  # inside each checkpoint: what a bit-for-bit resume needs (sampling_state)
MODULE_PATH = Path("learner_group") / "learner" / "rl_module" / "default_policy"  # the policy inside a checkpoint
MODULE_FILES = ("metadata.json", "class_and_ctor_args.pkl", "module_state.pkl")  # what loading the policy reads
RLLIB_CHECKPOINT_FILE = "rllib_checkpoint.json"  # RLlib's mark of a checkpoint folder


def checkpoint_index(path: Path) -> int:
    """The iteration number in a checkpoint folder's name (checkpoint_000012 -> 12): the one order."""
    return int(re.sub(r"\D", "", path.name) or 0)


def check_checkpoint(checkpoint: Path) -> Path:
    """`checkpoint`, once it has RLlib's layout: its rllib_checkpoint.json (JSON) and the policy
    module's files; an error naming what is missing otherwise. Nothing is unpickled."""
    mark = checkpoint / RLLIB_CHECKPOINT_FILE
    try:
        json.loads(mark.read_text())
    except (OSError, ValueError):
        raise ExperimentError(f"not an RLlib checkpoint: {RLLIB_CHECKPOINT_FILE} is missing or not JSON",
                              file=str(checkpoint), allowed="a checkpoint_* folder written by training") from None
    missing = [name for name in MODULE_FILES if not (checkpoint / MODULE_PATH / name).is_file()]
    if missing:
        raise ExperimentError(f"the checkpoint's policy module is incomplete: {', '.join(missing)} missing",
                              file=str(checkpoint / MODULE_PATH), allowed=", ".join(MODULE_FILES))
    return checkpoint


def write_trainer_state(checkpoint_dir: Path, state: dict[str, Any]) -> None:
    write_text(Path(checkpoint_dir) / TRAINER_STATE_FILE, json.dumps(state, indent=1))


def write_checkpoint_mark(checkpoint_dir: Path, iteration: int, env_steps: int, reached_bar: bool = False) -> None:
    """Mark a checkpoint whole: called on the driver once Tune has persisted it (a kill while
    it is copied leaves a checkpoint without the mark, which resume passes over). `reached_bar`:
    the seed had met training.stop_when (it is finished)."""
    write_text(Path(checkpoint_dir) / CHECKPOINT_MARK_FILE,
               json.dumps({"iteration": int(iteration), "env_steps": int(env_steps), "reached_bar": bool(reached_bar)}))


def read_checkpoint_mark(checkpoint_dir: Path) -> dict[str, Any] | None:
    """{"iteration", "env_steps", "reached_bar"} of a whole checkpoint; None for one never marked whole."""
    path = Path(checkpoint_dir) / CHECKPOINT_MARK_FILE
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def read_trainer_state(checkpoint_dir: Path) -> dict[str, Any]:
    """The trainer's state saved in a checkpoint; {} for a checkpoint without one."""
    path = Path(checkpoint_dir) / TRAINER_STATE_FILE
    return json.loads(path.read_text()) if path.is_file() else {}
