"""A finished (or interrupted) training run on disk: its seeds and their checkpoints.

Everything is found relative to the run folder, so a run made on another machine or a
cluster and copied here works the same.
"""
from __future__ import annotations

import csv
import json
import re
from dataclasses import dataclass
from pathlib import Path

from corl_inspect.errors import ExperimentError
from corl_inspect.experiment import Experiment
from corl_inspect.load import load_experiment

MODULE_PATH = Path("learner_group") / "learner" / "rl_module" / "default_policy"


@dataclass(frozen=True)
class SeedRun:
    seed: int
    folder: Path

    @property
    def experiment_file(self) -> Path:
        return self.folder / "experiment.yaml"

    def experiment(self, overrides=()) -> Experiment:
        return load_experiment(self.experiment_file, overrides)

    def checkpoints(self) -> list[Path]:
        """Complete checkpoints, oldest first."""
        found = [p for p in self.folder.glob("checkpoint_*") if (p / MODULE_PATH).is_dir()]
        return sorted(found, key=lambda p: int(re.sub(r"\D", "", p.name) or 0))

    def progress(self) -> list[dict[str, str]]:
        path = self.folder / "progress.csv"
        if not path.is_file():
            return []
        with path.open() as f:
            return list(csv.DictReader(f))

    def checkpoint(self, which: str = "final") -> Path:
        """`final` (the newest), `best` (highest in-training evaluation return among those kept)
        or a path (absolute, or relative to the seed folder)."""
        if which not in ("final", "best"):
            path = Path(which)
            path = path if path.is_absolute() else self.folder / path
            if not (path / MODULE_PATH).is_dir():
                raise ExperimentError("not a checkpoint (no policy module inside)", key="--checkpoint",
                                      given=str(path), allowed="final, best, or a checkpoint_* folder")
            return path
        kept = self.checkpoints()
        if not kept:
            raise ExperimentError(f"seed {self.seed} has no checkpoint", given=str(self.folder),
                                  allowed="a seed folder with checkpoint_* folders (training writes them)")
        if which == "final":
            return kept[-1]
        scores = {int(r["iteration"]): float(r["eval/return"]) for r in self.progress() if r.get("eval/return")}
        if not scores:
            raise ExperimentError(f"seed {self.seed}: no in-training evaluation to pick the best checkpoint by",
                                  key="--checkpoint", given="best", allowed="final or a path")

        def score(checkpoint: Path) -> float:
            state = json.loads((checkpoint / "curricula.json").read_text()) if (checkpoint / "curricula.json").is_file() else {}
            iteration = int(state.get("iteration", 0))
            earlier = [i for i in scores if i <= iteration]
            return scores[max(earlier)] if earlier else float("-inf")

        return max(kept, key=score)


def seed_runs(run_dir: Path) -> list[SeedRun]:
    """The seed folders of a run (`RUN_DIR/seed_<s>/experiment.yaml`), by seed."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ExperimentError("run folder not found", given=str(run_dir), allowed="a folder written by corl-inspect train")
    seeds = []
    for folder in run_dir.glob("seed_*"):
        match = re.fullmatch(r"seed_(\d+)", folder.name)
        if match and (folder / "experiment.yaml").is_file():
            seeds.append(SeedRun(int(match.group(1)), folder))
    if not seeds:
        raise ExperimentError("not a run folder: no seed_<s>/experiment.yaml inside", given=str(run_dir),
                              allowed="RUNS/<experiment> as written by corl-inspect train")
    return sorted(seeds, key=lambda s: s.seed)
