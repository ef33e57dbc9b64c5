"""The live view of a sweep and `corl-inspect status`: the table from the run folder, a seed's
state (finished, stopped, FAILED), and the redraw in place on a terminal."""
import os
import shutil
import time
from pathlib import Path

from corl_inspect import load_experiment
from tests.conftest import EXPERIMENTS

SMOKE = EXPERIMENTS / "smoke.yaml"


def _copy(smoke_run, tmp_path) -> Path:
    run_dir, _, _ = smoke_run
    shutil.copytree(run_dir, tmp_path / "smoke")
    return tmp_path / "smoke"


def test_status_prints_the_table_from_the_run_folder(smoke_run, tmp_path, capsys):
    from corl_inspect.cli import main

    folder = _copy(smoke_run, tmp_path)
    assert main(["status", str(folder)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split()[:5] == ["seed", "env", "steps", "of", "budget"]
    assert "eval inspected [%]" in lines[0] and "eval delta-V [m/s]" in lines[0]  # report.status
    assert [line.split()[0] for line in lines[1:]] == ["0", "1"]
    assert all(line.split()[-2:] == ["finished", "0"] for line in lines[1:])
    # a seed interrupted long ago reads "stopped"; one whose last word is an error, "FAILED"
    from corl_inspect.training.status import status_from_folder

    progress = folder / "seed_1" / "progress.csv"
    rows = progress.read_text().splitlines()
    progress.write_text("\n".join(rows[:2]) + "\n")
    old = time.time() - 3600
    os.utime(progress, (old, old))
    (folder / "seed_0" / "progress.csv").write_text("\n".join(rows[:2]) + "\n")
    (folder / "seed_0" / "error.txt").write_text("boom")
    _, statuses = status_from_folder(folder)
    assert [s.status for s in statuses] == ["FAILED", "stopped"]


class _Terminal:
    def __init__(self):
        self.text = ""

    def write(self, text):
        self.text += text

    def flush(self):
        pass

    def isatty(self):
        return True


def test_the_live_table_redraws_in_place_on_a_terminal():
    from corl_inspect.training.status import LiveView

    experiment = load_experiment(SMOKE, ["training.seeds=[0, 1]"])
    terminal = _Terminal()
    view = LiveView(experiment, [("", 0), ("", 1)], printer=print, stream=terminal, redraw_s=0.0)
    view.result(("", 0), {"env_steps": 240, "env_steps_per_s": 120.0, "curriculum/delta_v_weight": 0.008,
                    "eval/inspected_fraction": 0.5, "eval/delta_v": 3.0, "eval/return": 1.0})
    first = terminal.text
    assert "\x1b[" not in first and "pending" in first and "0:02" in first  # (480 - 240) / 120 s to go
    view.result(("", 0), {"env_steps": 480, "env_steps_per_s": 120.0})
    assert terminal.text[len(first):].startswith("\x1b[3F\x1b[J")  # up over the 3 lines drawn, cleared
    plain = []
    LiveView(experiment, [("", 0), ("", 1)], printer=plain.append, every_s=3600).result(("", 1), {"env_steps": 240})
    assert plain and "\x1b[" not in "".join(plain)  # not a terminal: plain lines, at most every every_s


def test_the_first_table_is_printed_on_a_machine_up_for_less_than_the_interval(monkeypatch):
    """The monotonic clock counts from boot: a fresh machine (CI) reads less than `every_s` on
    it, and the first table must still be printed, then no other before `every_s` passed."""
    from corl_inspect.training import status as status_module

    clock = iter([5.0, 6.0, 3700.0])
    monkeypatch.setattr(status_module.time, "monotonic", lambda: next(clock))
    plain = []
    view = status_module.LiveView(load_experiment(SMOKE, ["training.seeds=[0]"]), [("", 0)], printer=plain.append,
                                  every_s=3600)
    view.result(("", 0), {"env_steps": 240})
    drawn = len(plain)
    assert drawn > 0
    view.result(("", 0), {"env_steps": 480})
    assert len(plain) == drawn  # 1 s later: not again
    view.result(("", 0), {"env_steps": 720})
    assert len(plain) > drawn  # an interval later: again
    # unpickled in another process (Tune's workers): that process's clock, so it draws at once
    import pickle
    clock = iter([3701.0, 3702.0])
    moved = pickle.loads(pickle.dumps(view))
    moved.print, before = plain.append, len(plain)
    moved.result(("", 0), {"env_steps": 960})
    assert len(plain) > before


def test_speed_and_eta_count_the_seeds_wall_time_not_only_its_iterations():
    """An iteration's own rate leaves out the in-training evaluation (and its confirmation) that
    follow it, so an ETA from it ran about 2x short on an experiment that evaluates every
    iteration. The table's steps/s and ETA use the wall time of the seed's last rows; with one
    row known, the iteration's rate; the same from a run folder's progress.csv."""
    from corl_inspect.training.status import SeedStatus, from_row

    experiment = load_experiment(SMOKE)
    row = SeedStatus(0, budget=10_000, status="running")
    from_row(row, {"env_steps": "1000", "wall_s": "10.0", "env_steps_per_s": "200.0"}, experiment, [])
    assert row.rate == 200.0 and row.eta_s == 45.0  # one row: the iteration's own rate
    for steps, wall in ((2000, 20.0), (3000, 30.0), (4000, 40.0)):  # 100 env steps per s of wall
        from_row(row, {"env_steps": str(steps), "wall_s": str(wall), "env_steps_per_s": "200.0"}, experiment, [])
    assert row.rate == 100.0 and row.eta_s == 60.0
    for k in range(20):  # only the last RATE_ROWS rows count: now 50 per s
        from_row(row, {"env_steps": str(5000 + 500 * k), "wall_s": str(50.0 + 10.0 * k)}, experiment, [])
    assert row.rate == 50.0


def test_a_path_beside_a_run_folder_is_refused_naming_the_run_folder(tmp_path):
    """Given the output folder or a seed folder instead of the run folder, the error names the
    run folder(s) meant."""
    import pytest

    from corl_inspect.errors import ExperimentError
    from corl_inspect.run_folder import RunFolder

    run = tmp_path / "runs" / "smoke"
    (run / "seed_0").mkdir(parents=True)
    (run / "seed_0" / "experiment.yaml").write_text("name: smoke\n")
    with pytest.raises(ExperimentError, match=f"a run folder, such as {run}"):
        RunFolder(tmp_path / "runs").seeds()
    with pytest.raises(ExperimentError, match=f"the run folder {run}"):
        RunFolder(run / "seed_0").seeds()
    with pytest.raises(ExperimentError, match="RUNS/<experiment> as written by corl-inspect train"):
        RunFolder(tmp_path).seeds()


def test_an_unreadable_folder_is_refused_as_not_a_run_folder(tmp_path, monkeypatch):
    """The hint is only a hint: a folder it may not list gives the plain error, not a traceback."""
    import pathlib

    import pytest

    from corl_inspect.errors import ExperimentError
    from corl_inspect.run_folder import RunFolder

    def refused(self):
        raise PermissionError(13, "Permission denied", str(self))

    monkeypatch.setattr(pathlib.Path, "iterdir", refused)
    with pytest.raises(ExperimentError, match="not a run folder"):
        RunFolder(tmp_path).seeds()
