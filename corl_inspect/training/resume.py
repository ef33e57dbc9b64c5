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

from corl_inspect.errors import ExperimentError
from corl_inspect.experiment import Experiment
from corl_inspect.run_folder import RunFolder, SeedFolder, seed_dir_name
from corl_inspect.saved_state import SAMPLING_STATE_FILE
from corl_inspect.yaml_loader import leaf_paths

# what may change between the run folder's experiment and the resumed one
RESUMABLE_KEYS = ("training.seeds", "training.timesteps", "training.max_failures")  # dotted keys


@dataclass(frozen=True)
class SeedStart:
    seed: int
    checkpoint: Path | None  # None: from the start
    iteration: int = 0
    env_steps: int = 0
    done: bool = False  # already at the budget or the bar (training.stop_when): no trial
    new: bool = False  # not in the run folder yet

    def line(self, budget: int) -> str:
        if self.done and self.env_steps < budget:
            return f"seed {self.seed}: met training.stop_when at {self.env_steps:,} env steps: nothing to do"
        if self.done:
            return f"seed {self.seed}: at {self.env_steps:,} env steps, the budget of {budget:,} reached: nothing to do"
        if self.new:
            return f"seed {self.seed}: new in this run folder: starts at iteration 1"
        if self.checkpoint is None:
            return f"seed {self.seed}: no complete checkpoint on disk: starts again at iteration 1"
        exact = "" if (self.checkpoint / SAMPLING_STATE_FILE).is_file() else (
            "; not bit for bit: the checkpoint holds no sampling state (older, or sampled by remote env runners), "
            "so its copies start new episodes and its random streams begin again")
        return (f"seed {self.seed}: continues from {self.checkpoint.name} (iteration {self.iteration}, "
                f"{self.env_steps:,} env steps) to {budget:,} env steps{exact}")


def trained_settings(experiment: Experiment) -> dict[str, Any]:
    """What an experiment trains, as dotted keys with every default filled in: each plugin and its
    checked parameters, the info keys, the metrics, the algorithm and the training section (less
    what a resume may change). Its name, description and report (how results are shown) are not
    part of it."""
    settings: dict[str, Any] = {"plugins": sorted(experiment.data.get("plugins", []))}
    for section, components in experiment.components.items():
        for c in components:
            where = "env.simulator" if section == "simulator" else f"env.{section}.{c.key}"
            settings[f"{where}.plugin"] = c.plugin.name
            for name, value in c.params.model_dump(mode="json").items():
                settings[f"{where}.{name}"] = value
    settings.update({f"env.info.{k}": v for k, v in experiment.info.items()})
    for name, metric in experiment.metrics.items():
        for key, value in metric.model_dump(mode="json", exclude={"label", "scale", "better"}).items():
            settings[f"metrics.{name}.{key}"] = value
    for part in ("algorithm", "training"):
        spec = getattr(experiment, part)
        for path, value in _leaf_values(spec.model_dump(mode="json") if spec is not None else {}):
            key = ".".join([part, *map(str, path)])
            if key not in RESUMABLE_KEYS:
                settings[key] = value
    return settings


def differing_keys(old: Experiment, new: Experiment) -> list[str]:
    """The dotted keys whose trained settings differ (present on one side only included)."""
    a, b = trained_settings(old), trained_settings(new)
    return sorted(k for k in a.keys() | b.keys() if a.get(k, _ABSENT) != b.get(k, _ABSENT))


_ABSENT = object()


def _leaf_values(data: Any):
    for path in leaf_paths(data):
        value = data
        for part in path:
            value = value[part]
        yield path, value


def plan_resume(experiment: Experiment, folder: Path) -> list[SeedStart]:
    """Per seed of the experiment's `training.seeds`, where it starts; an error if the run folder
    holds a different experiment (the differing keys listed) or a larger budget than asked."""
    run = RunFolder(folder)
    if any(folder.glob("seed_*/experiment.yaml")):
        existing = {s.seed: s for s in run.checked_seeds()}
    elif any(folder.glob("experiment_state-*.json")) or (folder / "tuner.pkl").is_file():
        existing = {}  # killed before any seed began: all start afresh
    else:
        raise ExperimentError("not a run folder: nothing to resume in it (no seed_<s>/experiment.yaml, no Tune state)",
                              file=str(folder), key="--resume",
                              allowed="RUNS/<experiment> as written by corl-inspect train")
    budget = experiment.training.timesteps
    starts = []
    for seed in experiment.training.seeds:
        folder_of_seed = existing.get(seed)
        if folder_of_seed is None:
            starts.append(SeedStart(seed, None, new=True))
            continue
        old = folder_of_seed.experiment()
        changed = differing_keys(old, experiment)
        if changed:
            before, after = trained_settings(old), trained_settings(experiment)
            shown = "; ".join(f"{k}: {before.get(k)!r} -> {after.get(k)!r}" for k in changed[:12])
            raise ExperimentError(
                f"the experiment differs from the one this run folder was trained with, in {len(changed)} key(s): "
                f"{shown}", file=str(folder_of_seed.experiment_file), key=", ".join(changed[:12]),
                allowed=f"the same experiment; only {', '.join(RESUMABLE_KEYS)} (--seeds, --timesteps), the "
                        "description and the report section may change on --resume (another --output for a new "
                        "run)")
        trained_for = old.training.timesteps
        if budget < trained_for:
            raise ExperimentError(f"{seed_dir_name(seed)} was trained for {trained_for:,} env steps; a resume cannot "
                                  "shrink the budget", file=str(folder_of_seed.experiment_file),
                                  key="training.timesteps", given=budget, allowed=f"at least {trained_for:,}")
        starts.append(_start_of(folder_of_seed, budget))
    return starts


def run_budget(output: Path, name: str) -> int | None:
    """The largest `training.timesteps` the seed folders of the run `output/name` were trained
    for (read as data), or None when there is no such run yet."""
    budgets = []
    folder = RunFolder.of(output, name).path
    for path in [*folder.glob("seed_*/experiment.yaml"), *folder.glob("*/seed_*/experiment.yaml")]:  # grid too
        data = SeedFolder(0, path.parent).experiment_data()
        if isinstance(data, dict) and isinstance((data.get("training") or {}).get("timesteps"), int):
            budgets.append(data["training"]["timesteps"])
    return max(budgets, default=None)


def _start_of(seed: SeedFolder, budget: int) -> SeedStart:
    found = seed.newest_complete()
    if found is None:
        return SeedStart(seed.seed, None)
    checkpoint, mark = found
    steps = int(mark["env_steps"])
    return SeedStart(seed.seed, checkpoint, int(mark["iteration"]), steps,
                     done=steps >= budget or bool(mark.get("reached_bar", False)))
