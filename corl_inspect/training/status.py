"""One table of a sweep's seeds: env steps, % of budget, speed, ETA, curricula, the last
in-training evaluation, status and retries. Built live by the driver (`LiveView`) or from a run
folder on disk (`status_from_folder`, for `corl-inspect status RUN_DIR`), drawn by `render`.
"""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping, Sequence, TextIO

from corl_inspect.experiment import Experiment
from corl_inspect.run_folder import PROGRESS_FILE, RunFolder, SeedFolder

STALE_S = 300.0  # a seed whose progress.csv has not changed for this long is no longer running
RATE_ROWS = 10  # the table's steps/s and ETA: over this many of a seed's last progress rows


@dataclass
class SeedStatus:
    seed: int
    budget: int
    variant: str = ""  # its grid variant ("" outside a grid)
    env_steps: int = 0
    steps_per_s: float = 0.0
    curricula: dict[str, float] = field(default_factory=dict)
    evaluation: dict[str, float] = field(default_factory=dict)  # column -> value, scaled for display
    status: str = "pending"  # pending, running, finished, FAILED, stopped, retrying
    retries: int = 0
    recent: list[tuple[int, float]] = field(default_factory=list)  # (env steps, wall s) of the last rows

    @property
    def rate(self) -> float:
        """Env steps per second of the seed's wall time over its last rows (sampling, learning,
        the in-training evaluation and its confirmation: what its progress costs); the last
        iteration's own rate (sampling and learning only) until two rows are known."""
        if len(self.recent) >= 2:
            (steps0, wall0), (steps1, wall1) = self.recent[0], self.recent[-1]
            if wall1 > wall0 and steps1 >= steps0:
                return (steps1 - steps0) / (wall1 - wall0)
        return self.steps_per_s

    @property
    def eta_s(self) -> float | None:
        rate = self.rate
        if self.status not in ("running", "retrying") or rate <= 0:
            return None
        return max(self.budget - self.env_steps, 0) / rate


def status_columns(experiment: Experiment) -> list[str]:
    """The evaluation columns the table shows: `report.status`, else the curricula's metrics and
    the return."""
    chosen = list(experiment.report.status) or [c.metric for c in experiment.curricula.values()] + ["return"]
    return list(dict.fromkeys(chosen))


def from_row(status: SeedStatus, row: dict[str, str], experiment: Experiment, columns: list[str]) -> None:
    """Update `status` from one progress.csv row (values as strings; an empty cell: not measured)."""
    status.env_steps = int(float(row.get("env_steps") or 0))
    status.steps_per_s = float(row.get("env_steps_per_s") or 0.0)
    wall = float(row.get("wall_s") or "nan")
    if wall == wall:  # a number
        status.recent = [*status.recent[-(RATE_ROWS - 1):], (status.env_steps, wall)]
    for name in experiment.curricula:
        if row.get(f"curriculum/{name}", "") != "":
            status.curricula[name] = float(row[f"curriculum/{name}"])
    if all(row.get(f"eval/{c}", "") != "" for c in columns):  # an iteration that evaluated
        status.evaluation = _evaluation(row, experiment, columns)


def render(rows: list[SeedStatus], experiment: Experiment, columns: list[str], label: str = "variant",
           others: Sequence[Experiment] = ()) -> list[str]:
    """The table as aligned text lines (header first); `label`: the head of the variant column
    ("experiment" for experiments trained together); `others`: experiments trained together,
    whose curricula and evaluation columns join the table's (each row's values are its own)."""
    grid = any(r.variant for r in rows)
    shown = [experiment, *others]
    curricula = list(dict.fromkeys(name for e in shown for name in e.curricula))
    columns = list(dict.fromkeys([*columns, *(c for e in others for c in status_columns(e))]))
    labels = {c: next((e for e in shown if c in status_columns(e)), experiment).measure(c).label for c in columns}
    head = [*([label] if grid else []), "seed", "env steps", "of budget", "steps/s", "ETA", *curricula,
            *(f"eval {labels[c]}" for c in columns), "status", "retries"]
    body = []
    for r in sorted(rows, key=lambda r: (r.variant, r.seed)):
        eta = r.eta_s
        body.append([*([r.variant] if grid else []), str(r.seed), f"{r.env_steps:,}", f"{100.0 * r.env_steps / r.budget:.0f} %",
                     f"{r.rate:,.0f}", "" if eta is None else _duration(eta),
                     *(f"{r.curricula[c]:.4g}" if c in r.curricula else "" for c in curricula),
                     *(f"{r.evaluation[c]:.4g}" if c in r.evaluation else "" for c in columns),
                     r.status, str(r.retries)])
    widths = [max(len(line[i]) for line in [head, *body]) for i in range(len(head))]
    return ["  ".join(cell.rjust(w) for cell, w in zip(line, widths)) for line in [head, *body]]


def _duration(seconds: float) -> str:
    minutes, s = divmod(int(seconds), 60)
    hours, m = divmod(minutes, 60)
    return f"{hours}:{m:02d}:{s:02d}" if hours else f"{m}:{s:02d}"


def status_from_folder(run_dir: Path, now: float | None = None,
                       label: str | None = None) -> tuple[Experiment, list[SeedStatus]]:
    """The table's rows from the files of a run folder, while its sweep runs or after; `label`:
    the rows' variant column (default: the variant's name in a grid, else none)."""
    run = RunFolder(Path(run_dir))
    seeds = run.checked_seeds()
    experiment = seeds[0].experiment()
    columns = status_columns(experiment)
    now = time.time() if now is None else now
    rows = []
    variant = label if label is not None else run.path.name if (run.path.parent / "grid.json").is_file() else ""
    for s in seeds:
        budget = int(s.experiment_data()["training"]["timesteps"])
        row = SeedStatus(s.seed, budget, variant=variant, retries=sum("retry" in r for r in s.restarts()))
        progress = s.progress()
        for line in progress[-RATE_ROWS:]:  # the last one sets the row; the others, its rate
            from_row(row, line, experiment, columns)
        if progress:
            evaluated = [line for line in progress if line.get(f"eval/{columns[0]}", "") != ""]
            if evaluated:  # the last evaluation, which may be some rows back
                row.evaluation = _evaluation(evaluated[-1], experiment, columns)
        row.status = _disk_status(s, row, now)
        rows.append(row)
    return experiment, rows


def _evaluation(line: dict[str, str], experiment: Experiment, columns: list[str]) -> dict[str, float]:
    return {c: float(line[f"eval/{c}"]) * experiment.measure(c).scale for c in columns if line.get(f"eval/{c}", "")}


def _disk_status(seed: SeedFolder, row: SeedStatus, now: float) -> str:
    if row.env_steps >= row.budget:
        return "finished"
    newest = seed.newest_complete()
    if newest is not None and newest[1].get("reached_bar"):
        return "finished"  # at the bar of training.stop_when
    progress = seed.folder / PROGRESS_FILE
    changed = progress.stat().st_mtime if progress.is_file() else seed.experiment_file.stat().st_mtime
    error = seed.folder / "error.txt"
    if error.is_file() and error.stat().st_mtime >= changed:
        return "FAILED"
    return "running" if now - changed < STALE_S else "stopped"


class LiveView:
    """The driver's table. On a terminal it is redrawn in place (at most every `redraw_s`); the
    event lines (retries, finishes) print above it. Elsewhere (CI, nohup, a printer given) the
    table is printed as plain lines every `every_s` seconds and at the end."""

    def __init__(self, experiment: Experiment, keys: list[tuple[str, int]], printer: Callable[[str], None] = print,
                 stream: TextIO | None = None, every_s: float = 60.0, redraw_s: float = 0.5,
                 label: str = "variant", experiments: Mapping[str, Experiment] | None = None) -> None:
        """`experiments`: variant -> its experiment where rows differ (trained together); else every
        row is read with the sweep's `experiment`."""
        self.experiment, self.columns, self.label = experiment, status_columns(experiment), label
        self.experiments = dict(experiments or {})
        budget = experiment.training.timesteps
        self.rows = {(v, s): SeedStatus(s, budget, variant=v) for v, s in keys}  # (variant, seed) -> row
        self.print = printer
        self.stream = stream if stream is not None else sys.stdout
        self.tty = printer is print and self.stream.isatty()
        self.every_s, self.redraw_s = (redraw_s, redraw_s) if self.tty else (every_s, every_s)
        self._drawn = 0  # lines of the table now on the terminal
        self._last: float | None = None  # monotonic time of the last draw; the first always draws

    def __getstate__(self) -> dict:  # Tune pickles its callbacks with the run: not the console
        return {k: v for k, v in self.__dict__.items() if k != "stream"}

    def __setstate__(self, state: dict) -> None:  # the monotonic clock is this process's own: draw anew
        self.__dict__.update(state, stream=sys.stdout, _last=None)

    def result(self, key: tuple[str, int], row: dict) -> None:
        status = self.rows[key]
        experiment = self.experiments.get(key[0], self.experiment)
        columns = self.columns if experiment is self.experiment else status_columns(experiment)
        from_row(status, {k: "" if v is None else str(v) for k, v in row.items()}, experiment, columns)
        status.status = "running"
        self.refresh()

    def begin(self, key: tuple[str, int], env_steps: int, status: str, budget: int | None = None) -> None:
        """Where a row starts; `budget`: its own env steps (a grid's variant or an experiment trained together)."""
        self.rows[key].env_steps, self.rows[key].status = env_steps, status
        if budget is not None:
            self.rows[key].budget = budget

    def set(self, key: tuple[str, int], status: str, retries: int | None = None) -> None:
        self.rows[key].status = status
        if retries is not None:
            self.rows[key].retries = retries

    def event(self, line: str) -> None:
        """A line that stays: printed above the table on a terminal."""
        if self.tty:
            self._erase()
        self.print(line)
        if self.tty:
            self.refresh(force=True)

    def refresh(self, force: bool = False) -> None:
        now = time.monotonic()
        if not force and self._last is not None and now - self._last < self.every_s:
            return
        self._last = now
        others = [e for e in self.experiments.values() if e is not self.experiment]
        lines = render(list(self.rows.values()), self.experiment, self.columns, self.label, others)
        if self.tty:
            self._erase()
            self.stream.write("\n".join(lines) + "\n")
            self.stream.flush()
            self._drawn = len(lines)
        else:
            for line in lines:
                self.print(line)

    def close(self) -> None:
        """The final table, left on the screen (or printed once more)."""
        self.refresh(force=True)
        self._drawn = 0

    def _erase(self) -> None:
        if self._drawn:
            self.stream.write(f"\x1b[{self._drawn}F\x1b[J")  # up to the table's first line, clear below
            self._drawn = 0
