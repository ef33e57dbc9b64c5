"""What a training run writes and prints as it goes: a Tune callback on the driver.

Per seed folder (`run_folder.SeedFolder`): the resolved experiment and `run_info.json` when the
trial starts, a `progress.csv` row per iteration, old checkpoints pruned. In the run folder:
`train.log`, one full line per iteration and seed, and the events. On the console: the events
(retries, finishes, failures) and one status table of all seeds (`status.LiveView`).
"""
from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

from ray import tune

from corl_inspect.experiment import Experiment
from corl_inspect.run_folder import PROGRESS_HEAD, SeedFolder, progress_columns, seed_dir_name
from corl_inspect.saved_state import read_trainer_state, write_checkpoint_mark
from corl_inspect.run_info import run_info
from corl_inspect.training.rllib_env import CONTINUE_FROM, trial_key
from corl_inspect.training.status import LiveView


def row(result: dict[str, Any], names: list[str]) -> dict[str, Any]:
    """One progress.csv row (`names`: `progress_columns`) from a training iteration's result."""
    runners = result.get("env_runners", {})
    sources = {
        "curriculum/": result.get("curricula", {}),
        "schedule/": {"log_std_cap": result.get("log_std_cap")},
        "train/rate_": runners.get("outcome", {}),
        "train/": runners.get("episode", {}),
        "eval/": result.get("inspection_eval", {}),
        "confirm/": result.get("inspection_confirm", {}),
        "learner/": result.get("learners", {}).get("default_policy", {}),
    }
    out: dict[str, Any] = {"iteration": result["training_iteration"], "env_steps": result.get("env_steps_total"),
                           "wall_s": round(result.get("time_total_s", float("nan")), 3),
                           "env_steps_per_s": round(result.get("env_steps_per_s", float("nan")), 1),
                           "node": result.get("node", result.get("node_ip", ""))}
    for name in names[len(PROGRESS_HEAD):]:
        prefix = next(p for p in sources if name.startswith(p))
        value = sources[prefix].get(name[len(prefix):])
        out[name] = "" if value is None or (isinstance(value, float) and math.isnan(value)) else float(value)
    return out


def _last_line(path) -> str:
    """The last non-empty line of a trial's error file: the exception."""
    try:
        lines = [line.strip() for line in Path(path).read_text().splitlines() if line.strip()]
    except (OSError, TypeError):
        return "no error file"
    return lines[-1][:300] if lines else "no message"


def seed_of(trial) -> int:
    return trial_key(trial.config)[1]


def variant_of(trial) -> str:
    """The trial's grid variant ("" outside a grid)."""
    return trial_key(trial.config)[0]


def key_of(trial) -> tuple[str, int]:
    return trial_key(trial.config)


def trial_dir_name(trial) -> str:
    """Tune's name for the trial's folder: `seed_<s>`; in a grid (or trained together)
    `<variant>@seed_<s>`, a link to the seed folder (`link_trial_folders`), since Tune's folder
    names are flat."""
    variant = variant_of(trial)
    return f"{variant}@{seed_dir_name(seed_of(trial))}" if variant else seed_dir_name(seed_of(trial))


def link_trial_folders(tune_folder: Path, trials: list[tuple[str, int, Path]]) -> None:
    """For each (variant, seed, run folder): make the seed folder, and Tune's flat name for it in
    `tune_folder` a relative link to it (`<variant>/seed_<s>` in a grid, `../<experiment>/seed_<s>`
    trained together)."""
    for variant, seed, run_folder in trials:
        real = run_folder / seed_dir_name(seed)
        real.mkdir(parents=True, exist_ok=True)
        link = tune_folder / f"{variant}@{seed_dir_name(seed)}"
        if not link.is_symlink():
            link.symlink_to(os.path.relpath(real, tune_folder), target_is_directory=True)


def seed_folder_of(trial) -> SeedFolder:
    """The trial's seed folder in the run's storage (a local folder: the `--output` given)."""
    return SeedFolder(seed_of(trial), Path(trial.path).resolve())  # in a grid, through Tune's link


class RunRecorder(tune.Callback):
    """`logs`: experiments trained together, name -> its own train.log (their trials' variant is
    the experiment's name); else every line goes to `log_file`."""

    def __init__(self, experiment: Experiment, view: LiveView, log_file: Path, logs: dict[str, Path] | None = None) -> None:
        self.experiment = experiment
        self.view = view
        self.log_file = log_file
        self.logs = dict(logs or {})
        self._columns: dict[str, list[str]] = {}  # variant -> its progress.csv columns
        self._fresh: set[str] = set()  # trials whose progress file was checked this session
        self._started: set[str] = set()  # trials whose start was recorded this session
        self.retries: dict[tuple[str, int], int] = {}  # (variant, seed) -> restarts after its process died
        self._boards: dict[str, Any] = {}  # trial id -> its TensorBoard writer

    def __getstate__(self) -> dict:  # Tune pickles its callbacks with the run: not open files
        return {**self.__dict__, "_boards": {}}

    def on_trial_start(self, iteration, trials, trial, **info) -> None:
        if trial.trial_id in self._started:  # a retry: on_trial_recover recorded it
            return
        self._started.add(trial.trial_id)
        variant = variant_of(trial)
        named = {"experiment": variant} if variant in self.logs else {
            "experiment": self.experiment.name, **({"variant": variant} if variant else {})}
        seed_folder_of(trial).write_start(self._experiment(trial), run_info({**named, "seed": seed_of(trial)}))

    def _experiment(self, trial) -> Experiment:
        """The experiment the trial trains: its grid variant's (or its own, trained together), else the sweep's."""
        from corl_inspect.training.rllib_env import experiment_of

        return experiment_of(trial.config["env_config"]) if variant_of(trial) else self.experiment

    def _names(self, trial) -> list[str]:
        """The trial's progress.csv columns (its own experiment's: a variant may add a reward term)."""
        variant = variant_of(trial)
        if variant not in self._columns:
            self._columns[variant] = progress_columns(self._experiment(trial))
        return self._columns[variant]

    def on_trial_result(self, iteration, trials, trial, result, **info) -> None:
        folder, names = seed_folder_of(trial), self._names(trial)
        line = row(result, names)
        if trial.trial_id not in self._fresh:  # resumed: drop rows past the checkpoint we restart from
            self._fresh.add(trial.trial_id)
            folder.restart_progress(names, from_iteration=line["iteration"])
            self._close_board(trial)  # and TensorBoard forgets what was trained past the restart
            self._boards[trial.trial_id] = self._open_board(trial, purge_step=int(line["env_steps"] or 0))
            # which process to look at (py-spy, top, kill) for this session of the seed
            why = result.get("resumed_not_bit_for_bit")
            self._log(trial, f"{self.label(trial)}: trains in process {result.get('pid', '?')} on "
                      f"{result.get('hostname', '?')} ({result.get('node_ip', '?')})"
                      + (f"; resumed from the weights, not bit for bit: {why}" if why else ""))
        folder.append_progress(names, line)
        self._board(trial, line)
        self._log(trial, self._line(trial, line))
        self.view.result(key_of(trial), line)

    def _board(self, trial, line: dict[str, Any]) -> None:
        """The row's numbers as TensorBoard scalars, tagged by their progress.csv names
        (curriculum/..., train/..., eval/...), over env steps; in the seed folder."""
        writer = self._boards.get(trial.trial_id) or self._open_board(trial)
        self._boards[trial.trial_id] = writer
        step = int(line["env_steps"] or 0)
        for name in self._names(trial)[len(PROGRESS_HEAD):]:
            if line[name] != "":
                writer.add_scalar(name, float(line[name]), global_step=step)
        writer.add_scalar("speed/env_steps_per_s", float(line["env_steps_per_s"] or 0.0), global_step=step)
        writer.flush()

    @staticmethod
    def _open_board(trial, purge_step: int | None = None):
        """A writer in the seed folder; `purge_step`: TensorBoard drops the events of earlier files
        at and after that step (the rows a restart trains again)."""
        from tensorboardX import SummaryWriter

        return SummaryWriter(logdir=str(seed_folder_of(trial).folder), filename_suffix=".corl_inspect",
                             purge_step=purge_step)

    def _close_board(self, trial) -> None:
        writer = self._boards.pop(trial.trial_id, None)
        if writer is not None:
            writer.close()

    def _log(self, trial, text: str) -> None:
        with self.logs.get(variant_of(trial), self.log_file).open("a") as f:
            f.write(text + "\n")

    def print(self, trial, text: str) -> None:
        """An event: into the trial's train.log and onto the console, above the table."""
        self._log(trial, text)
        self.view.event(text)

    def _line(self, trial, line: dict[str, Any]) -> str:
        names = self._names(trial)
        parts = [f"{self.label(trial)}", f"it {line['iteration']:4d}",
                 f"{int(line['env_steps'] or 0):>10,} steps", f"{line['env_steps_per_s'] or 0:>7,.0f} steps/s"]
        for key in names[len(PROGRESS_HEAD):]:
            if key.startswith(("curriculum/", "train/")) and not key.startswith("train/rate_") and line[key] != "":
                parts.append(f"{key.split('/', 1)[1]} {line[key]:.4g}")
        if any(line[k] != "" for k in names if k.startswith("eval/")):
            parts.append("eval " + " ".join(f"{k[5:]} {line[k]:.4g}" for k in names
                                            if k.startswith("eval/") and not k.startswith("eval/rate_") and line[k] != ""))
        return " | ".join(parts)

    def on_checkpoint(self, iteration, trials, trial, checkpoint, **info) -> None:
        state = read_trainer_state(Path(checkpoint.path))  # what the trainer saved in it, exactly
        write_checkpoint_mark(Path(checkpoint.path), state.get("iteration", 0), state.get("steps_before", 0),
                              bool(state.get("reached_bar", False)))
        seed_folder_of(trial).prune_checkpoints(self._experiment(trial).training.keep_checkpoints)

    def on_trial_complete(self, iteration, trials, trial, **info) -> None:
        seed_folder_of(trial).prune_checkpoints(self._experiment(trial).training.keep_checkpoints, safe_age_s=0.0)
        self._close_board(trial)
        self.view.set(key_of(trial), "finished")
        self.print(trial, f"{self.label(trial)}: finished, in {Path(trial.path).resolve()}")

    def on_trial_recover(self, iteration, trials, trial, **info) -> None:
        """The trial's process died and Tune restarts it from its last checkpoint: its progress
        rows after that checkpoint are retrained, so the next result trims them again."""
        seed, key = seed_of(trial), key_of(trial)
        self.retries[key] = self.retries.get(key, 0) + 1
        self.view.set(key, "retrying", self.retries[key])
        self._fresh.discard(trial.trial_id)
        cause = _last_line(trial.error_file)
        seed_folder_of(trial).record_restart({"retry": self.retries[key], "cause": cause,
                                              "from_checkpoint": trial.checkpoint.path if trial.checkpoint else None})
        resumed_from = trial.config.get("env_config", {}).get(CONTINUE_FROM, {}).get(str(seed))
        start = (Path(trial.checkpoint.path).name if trial.checkpoint else
                 Path(resumed_from).name if resumed_from else "the start")
        self.print(trial, f"{self.label(trial)}: its process died ({cause}); retry "
                   f"{self.retries[key]} of {self.experiment.training.max_failures}, from {start}")

    def on_trial_error(self, iteration, trials, trial, **info) -> None:
        self._close_board(trial)
        self.view.set(key_of(trial), "FAILED")
        self.print(trial, f"{self.label(trial)}: FAILED, see {Path(trial.path).resolve()}")

    def label(self, trial) -> str:
        """`smoke seed 0`, or `smoke lr=1e-4 seed 0` in a grid (trained together: the trial's experiment's name)."""
        variant = variant_of(trial)
        if variant in self.logs:
            return f"{variant} seed {seed_of(trial)}"
        return f"{self.experiment.name}{' ' + variant if variant else ''} seed {seed_of(trial)}"
