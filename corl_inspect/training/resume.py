"""`train --resume`: where each seed of an existing run folder continues, decided from the disk.

Tune's own restore resumes from its last experiment snapshot, which can lag the checkpoints on
disk, and it never continues a finished trial to a larger budget. So a resumed sweep is a new
Tune experiment in the same run folder whose trials start from the newest complete checkpoint of
their seed (`ExperimentPPO.setup` restores it). This module decides, before Ray starts, what each
seed does, and refuses what would make one run of two different experiments.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from corl_inspect.errors import ExperimentError
from corl_inspect.experiment import Experiment
from corl_inspect.run_folder import (RunFolder, SeedFolder, check_checkpoint, read_checkpoint_mark,
                                     read_trainer_state, seed_dir_name)
from corl_inspect.yaml_loader import leaf_paths

# what may change between the run folder's experiment and the resumed one
RESUMABLE_KEYS = ("training.seeds", "training.timesteps", "training.max_failures")


@dataclass(frozen=True)
class SeedStart:
    seed: int
    checkpoint: Path | None  # None: from the start
    iteration: int = 0
    env_steps: int = 0
    done: bool = False  # already at the budget: no trial
    new: bool = False  # not in the run folder yet

    def line(self, budget: int) -> str:
        if self.done:
            return f"seed {self.seed}: at {self.env_steps:,} env steps, the budget of {budget:,} reached: nothing to do"
        if self.new:
            return f"seed {self.seed}: new in this run folder: starts at iteration 1"
        if self.checkpoint is None:
            return f"seed {self.seed}: no complete checkpoint on disk: starts again at iteration 1"
        return (f"seed {self.seed}: continues from {self.checkpoint.name} (iteration {self.iteration}, "
                f"{self.env_steps:,} env steps) to {budget:,} env steps")


def differing_keys(old: Any, new: Any, ignore: tuple[str, ...] = RESUMABLE_KEYS) -> list[str]:
    """Dotted keys whose values differ between two plain experiments (absent on one side included)."""
    def leaves(data):
        return {".".join(map(str, path)): value for path, value in _leaf_values(data)}

    a, b = leaves(old), leaves(new)
    return sorted(k for k in a.keys() | b.keys()
                  if a.get(k, _ABSENT) != b.get(k, _ABSENT) and not k.startswith(ignore))


_ABSENT = object()


def _leaf_values(data: Any):
    for path in leaf_paths(data):
        value = data
        for part in path:
            value = value[part]
        yield path, value


def _seed_data(seed: SeedFolder) -> dict:
    return yaml.safe_load(seed.experiment_file.read_text())


def plan_resume(experiment: Experiment, folder: Path) -> list[SeedStart]:
    """Per seed of the experiment's `training.seeds`, where it starts; an error if the run folder
    holds a different experiment (the differing keys listed) or a larger budget than asked."""
    run = RunFolder(folder)
    if any(folder.glob("seed_*/experiment.yaml")):
        existing = {s.seed: s for s in run.checked_seeds()}
    elif any(folder.glob("experiment_state-*.json")):  # killed before any seed began: all start afresh
        existing = {}
    else:
        raise ExperimentError("not a run folder: nothing to resume in it", given=str(folder),
                              allowed="RUNS/<experiment> as written by corl-inspect train (seed_<s>/experiment.yaml)")
    new = experiment.to_plain()
    budget = experiment.training.timesteps
    starts = []
    for seed in experiment.training.seeds:
        folder_of_seed = existing.get(seed)
        if folder_of_seed is None:
            starts.append(SeedStart(seed, None, new=True))
            continue
        old = _seed_data(folder_of_seed)
        changed = differing_keys(old, new)
        if changed:
            shown = "; ".join(f"{k}: {_get(old, k)!r} -> {_get(new, k)!r}" for k in changed[:12])
            raise ExperimentError(
                f"the experiment differs from the one this run folder was trained with, in {len(changed)} key(s): "
                f"{shown}", file=str(folder_of_seed.experiment_file), key=", ".join(changed[:12]),
                allowed=f"the same experiment; only {', '.join(RESUMABLE_KEYS)} (--seeds, --timesteps) may "
                        "change on --resume (another --output for a new run)")
        trained_for = int(old["training"]["timesteps"])
        if budget < trained_for:
            raise ExperimentError(f"{seed_dir_name(seed)} was trained for {trained_for:,} env steps; a resume cannot "
                                  "shrink the budget", key="training.timesteps", given=budget,
                                  allowed=f"at least {trained_for:,}")
        starts.append(_start_of(folder_of_seed, budget))
    return starts


def _start_of(seed: SeedFolder, budget: int) -> SeedStart:
    """From the newest checkpoint marked whole; a run older than the marks: the newest with
    RLlib's layout and the trainer's state."""
    checkpoints = seed.checkpoints()
    marked = [c for c in checkpoints if read_checkpoint_mark(c) is not None]
    for checkpoint in reversed(marked or checkpoints):
        mark = read_checkpoint_mark(checkpoint) or _unmarked(checkpoint)
        if mark is not None:
            steps = int(mark["env_steps"])
            return SeedStart(seed.seed, checkpoint, int(mark["iteration"]), steps, done=steps >= budget)
    return SeedStart(seed.seed, None)


def _unmarked(checkpoint: Path) -> dict | None:
    state = read_trainer_state(checkpoint)
    try:
        check_checkpoint(checkpoint)
    except ExperimentError:
        return None
    return {"iteration": state["iteration"], "env_steps": state["steps_before"]} if "iteration" in state else None


def _get(data: Any, dotted: str) -> Any:
    for part in dotted.split("."):
        if not isinstance(data, dict) or part not in data:
            return None
        data = data[part]
    return data
