"""scripts/outcome_transitions.py on hand-made evaluations: counts by hand, refusal of other starts."""
import subprocess
import sys

from tests.conftest import ROOT

HEADER = "seed,episode,outcome,points_inspected,start_position_0\n"


def _write(folder, rows):
    folder.mkdir()
    (folder / "episodes.csv").write_text(HEADER + "".join(f"{s},{e},{o},{p},{x}\n" for s, e, o, p, x in rows))


def _run(*folders):
    return subprocess.run([sys.executable, "scripts/outcome_transitions.py", *map(str, folders)], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)


def test_counts_each_change_of_outcome_and_the_points_of_the_timeouts(tmp_path):
    _write(tmp_path / "off", [(0, 0, "crash", 60, 1.5), (0, 1, "lost", 40, 2.0), (1, 0, "success", 99, 3.0),
                              (1, 1, "lost", 50, 4.0)])
    _write(tmp_path / "on", [(0, 0, "success", 99, 1.5), (0, 1, "timeout", 98, 2.0), (1, 0, "timeout", 98, 3.0),
                             (1, 1, "timeout", 97, 4.0)])
    done = _run(tmp_path / "off", tmp_path / "on")
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert "| crash | 1 | 0 | 0 | 0 | 1 |" in lines
    assert "| lost | 0 | 0 | 0 | 2 | 2 |" in lines
    assert "| success | 0 | 0 | 0 | 1 | 1 |" in lines
    assert "| 0 | 0.0 -> 50.0 | 50.0 -> 0.0 | 50.0 -> 0.0 | 0.0 -> 50.0 |" in lines  # seed 0, per outcome
    assert "| all | 25.0 -> 25.0 | 25.0 -> 0.0 | 50.0 -> 0.0 | 0.0 -> 75.0 |" in lines
    assert "3 timeouts after; points inspected: 98 points: 2, 97 points: 1" in lines


def test_refuses_evaluations_of_other_starts(tmp_path):
    _write(tmp_path / "a", [(0, 0, "crash", 60, 1.5)])
    _write(tmp_path / "b", [(0, 0, "success", 99, 1.25)])
    done = _run(tmp_path / "a", tmp_path / "b")
    assert done.returncode == 2 and "seed 0 episode 0: start_position_0 1.5 against 1.25" in done.stderr
    _write(tmp_path / "c", [(0, 1, "success", 99, 1.5)])
    done = _run(tmp_path / "a", tmp_path / "c")
    assert done.returncode == 2 and "other episodes" in done.stderr
