"""What a training run writes and prints as it goes: a Tune callback on the driver.

Per seed folder `DIR/<experiment>/seed_<s>/`: `experiment.yaml` (resolved, with the seed),
`run_info.json` (git revision, versions, command) and `progress.csv`, one row per iteration.
On the console: one line per iteration and seed.
"""
from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any, Callable

from ray import tune

from corl_inspect.experiment import Experiment
from corl_inspect.run_info import write_run_info
from corl_inspect.yaml_loader import apply_override

PROGRESS_FILE = "progress.csv"
SAFE_AGE_S = 120.0  # far longer than Tune's experiment snapshots can lag behind the checkpoints


def prune_checkpoints(folder: Path, keep: int, safe_age_s: float = SAFE_AGE_S) -> list[Path]:
    """Delete all but the newest `keep` checkpoints of a seed folder; returns what was deleted.

    Tune's own pruning (`CheckpointConfig(num_to_keep)`) can delete the checkpoint that its last
    saved experiment snapshot still names, so a run killed at that moment cannot resume. Here an
    old checkpoint goes only once a newer one has existed for `safe_age_s` seconds, by when every
    snapshot names a newer one. `safe_age_s=0` when the run has finished.
    """
    import shutil
    import time

    def index(p: Path) -> int:
        digits = "".join(ch for ch in p.name if ch.isdigit())
        return int(digits or 0)

    found = sorted((p for p in folder.glob("checkpoint_*") if p.is_dir()), key=index)
    now, deleted = time.time(), []
    for k, old in enumerate(found[:-keep] if keep else found):
        newer = found[k + 1:]
        if any(now - p.stat().st_mtime >= safe_age_s for p in newer):
            shutil.rmtree(old, ignore_errors=True)
            deleted.append(old)
    return deleted


def columns(experiment: Experiment) -> list[str]:
    episode = ["return", "length", *experiment.metrics]
    outcomes = [c.key for c in experiment.section("dones")]
    curricula = list(experiment.training.curricula) if experiment.training else []
    schedules = ["schedule/log_std_cap"] if experiment.algorithm and experiment.algorithm.max_log_std else []
    return (["iteration", "env_steps", "wall_s", "env_steps_per_s"] + [f"curriculum/{c}" for c in curricula] + schedules
            + [f"train/{k}" for k in episode] + [f"train/rate_{o}" for o in outcomes]
            + [f"eval/{k}" for k in episode] + [f"eval/rate_{o}" for o in outcomes])


def row(result: dict[str, Any], names: list[str]) -> dict[str, Any]:
    runners = result.get("env_runners", {})
    sources = {
        "curriculum/": result.get("curricula", {}),
        "schedule/": {"log_std_cap": result.get("log_std_cap")},
        "train/rate_": runners.get("outcome", {}),
        "train/": runners.get("episode", {}),
        "eval/": result.get("inspection_eval", {}),
    }
    out: dict[str, Any] = {"iteration": result["training_iteration"], "env_steps": result.get("env_steps_total"),
                           "wall_s": round(result.get("time_total_s", float("nan")), 3),
                           "env_steps_per_s": round(result.get("env_steps_per_s", float("nan")), 1)}
    for name in names[4:]:
        prefix = next(p for p in sources if name.startswith(p))
        value = sources[prefix].get(name[len(prefix):])
        out[name] = "" if value is None or (isinstance(value, float) and math.isnan(value)) else float(value)
    return out


def seed_of(trial) -> int:
    return int(trial.config["seed"])


def trial_folder(trial) -> Path:
    """The seed's folder in the run's storage (a local folder: the `--output` given)."""
    return Path(trial.path)


class RunRecorder(tune.Callback):
    def __init__(self, experiment: Experiment, printer: Callable[[str], None] = print) -> None:
        self.experiment = experiment
        self.keep = experiment.training.keep_checkpoints
        self.names = columns(experiment)
        self.print = printer
        self._fresh: set[str] = set()  # trials whose progress file was checked this session

    def on_trial_start(self, iteration, trials, trial, **info) -> None:
        folder = trial_folder(trial)
        folder.mkdir(parents=True, exist_ok=True)
        data, _ = apply_override(self.experiment.to_plain(), {}, f"training.seeds=[{seed_of(trial)}]")
        (folder / "experiment.yaml").write_text(type(self.experiment).to_yaml_data(data))
        write_run_info(folder, {"experiment": self.experiment.name, "seed": seed_of(trial)})

    def on_trial_result(self, iteration, trials, trial, result, **info) -> None:
        path = trial_folder(trial) / PROGRESS_FILE
        line = row(result, self.names)
        if trial.trial_id not in self._fresh:  # resumed: drop rows past the checkpoint we restart from
            self._fresh.add(trial.trial_id)
            keep = []
            if path.is_file():
                with path.open() as f:
                    keep = [r for r in csv.DictReader(f) if int(r["iteration"]) < line["iteration"]]
            with path.open("w", newline="") as f:
                writer = csv.DictWriter(f, fieldnames=self.names)
                writer.writeheader()
                writer.writerows(keep)
        with path.open("a", newline="") as f:
            csv.DictWriter(f, fieldnames=self.names).writerow(line)
        self.print(self._line(trial, line))

    def _line(self, trial, line: dict[str, Any]) -> str:
        parts = [f"{self.experiment.name} seed {seed_of(trial)}", f"it {line['iteration']:4d}",
                 f"{int(line['env_steps'] or 0):>10,} steps", f"{line['env_steps_per_s'] or 0:>7,.0f} steps/s"]
        for key in self.names[4:]:
            if key.startswith(("curriculum/", "train/")) and not key.startswith("train/rate_") and line[key] != "":
                parts.append(f"{key.split('/', 1)[1]} {line[key]:.4g}")
        if any(line[k] != "" for k in self.names if k.startswith("eval/")):
            parts.append("eval " + " ".join(f"{k[5:]} {line[k]:.4g}" for k in self.names
                                            if k.startswith("eval/") and not k.startswith("eval/rate_") and line[k] != ""))
        return " | ".join(parts)

    def on_checkpoint(self, iteration, trials, trial, checkpoint, **info) -> None:
        prune_checkpoints(trial_folder(trial), self.keep)

    def on_trial_complete(self, iteration, trials, trial, **info) -> None:
        prune_checkpoints(trial_folder(trial), self.keep, safe_age_s=0.0)
        self.print(f"{self.experiment.name} seed {seed_of(trial)}: finished, in {trial_folder(trial)}")

    def on_trial_error(self, iteration, trials, trial, **info) -> None:
        self.print(f"{self.experiment.name} seed {seed_of(trial)}: FAILED, see {trial_folder(trial)}")
