"""`train --resume` means what it says: every seed goes on from its newest complete checkpoint on
disk, after a kill at any moment; a larger budget continues finished seeds; new seeds join the
run folder; any other change to the experiment is refused before Ray starts."""
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from corl_inspect import load_experiment
from corl_inspect.errors import ExperimentError
from corl_inspect.run_folder import TRAIN_LOG, RunFolder
from corl_inspect.saved_state import CHECKPOINT_MARK_FILE, MODULE_PATH, checkpoint_index, read_checkpoint_mark
from corl_inspect.files import read_csv
from corl_inspect.training.resume import differing_keys, plan_resume
from tests.conftest import EXPERIMENTS, ROOT

SMOKE = EXPERIMENTS / "smoke.yaml"
WALL_COLUMNS = ("wall_s", "env_steps_per_s", "node")  # when and where, not what was trained


def _copy(smoke_run, tmp_path) -> Path:
    run_dir, _, _ = smoke_run
    shutil.copytree(run_dir, tmp_path / "smoke")
    return tmp_path / "smoke"


def test_a_changed_experiment_is_refused_with_the_keys_that_differ(smoke_run, tmp_path):
    folder = _copy(smoke_run, tmp_path)
    changed = load_experiment(SMOKE, ["training.seeds=[0, 1]", "env.rewards.delta_v.weight=0.02",
                                      "algorithm.lr=0.001"])
    with pytest.raises(ExperimentError, match="differs from the one this run folder was trained with") as exc:
        plan_resume(changed, folder)
    assert exc.value.key == "algorithm.lr, env.rewards.delta_v.weight"
    assert "0.01 -> 0.02" in str(exc.value) and "experiment.yaml" in exc.value.file
    with pytest.raises(ExperimentError, match="cannot shrink the budget"):
        plan_resume(load_experiment(SMOKE, ["training.seeds=[0, 1]", "training.timesteps=240"]), folder)
    not_a_run = tmp_path / "elsewhere"
    not_a_run.mkdir()
    (not_a_run / "notes.txt").write_text("mine")
    with pytest.raises(ExperimentError, match="not a run folder"):
        plan_resume(load_experiment(SMOKE), not_a_run)


def test_differing_keys_compare_what_is_trained_not_how_it_is_shown():
    old = load_experiment(SMOKE)
    same = load_experiment(SMOKE, ["description=renamed", "report.status=[return]", "training.seeds=[0, 1]",
                                   "training.timesteps=960", "metrics.delta_v.label=fuel"])
    assert differing_keys(old, same) == []
    changed = load_experiment(SMOKE, ["env.rewards.delta_v.weight=0.02",
                                      "env.rewards.bonus={plugin: done_reward, done: success, value: 1.0}"])
    assert differing_keys(old, changed) == ["env.rewards.bonus.done", "env.rewards.bonus.plugin",
                                            "env.rewards.bonus.value", "env.rewards.delta_v.weight"]


def test_checkpoints_deleted_start_again_and_say_so(smoke_run, tmp_path):
    folder = _copy(smoke_run, tmp_path)
    for checkpoint in (folder / "seed_1").glob("checkpoint_*"):
        shutil.rmtree(checkpoint)
    starts = plan_resume(load_experiment(SMOKE, ["training.seeds=[0, 1]", "training.timesteps=960"]), folder)
    assert starts[0].checkpoint is not None and starts[0].iteration == 2 and not starts[0].done
    assert starts[1].checkpoint is None and "starts again at iteration 1" in starts[1].line(960)


def test_a_larger_budget_and_new_seeds_continue_the_same_run(ray_session, smoke_run, tmp_path, capsys):
    """Two finished seeds at 480 env steps, resumed to 960 with a third seed: seeds 0 and 1 go on
    from their final checkpoints (iterations 3 and 4 follow 1 and 2, env steps and curriculum
    without a break, every value and the weights as the same seeds trained to 960 without a stop
    give), seed 2 trains from the start, and each seed folder records the session."""
    from corl_inspect.training.sweep import train

    folder = _copy(smoke_run, tmp_path)
    before = {s: read_csv(folder / f"seed_{s}" / "progress.csv") for s in (0, 1)}
    lines: list[str] = []
    results = train(load_experiment(SMOKE, ["training.seeds=[0, 1, 2]", "training.timesteps=960"]), tmp_path,
                    resume=True, printer=lines.append)
    assert [r.status for r in results] == ["TERMINATED"] * 3
    said = "\n".join(lines)
    for s in (0, 1):
        final = RunFolder(folder).seeds()[s].checkpoints()
        assert re.search(rf"seed {s}: continues from checkpoint_\d+ \(iteration 2, 4\d\d env steps\) to 960", said)
        progress = read_csv(folder / f"seed_{s}" / "progress.csv")
        assert progress[:2] == before[s]  # the first session's rows untouched
        assert [int(r["iteration"]) for r in progress] == [1, 2, 3, 4]
        steps = [int(r["env_steps"]) for r in progress]
        assert all(b - a in range(230, 251) for a, b in zip(steps, steps[1:]))  # one batch per iteration
        weights = np.array([float(r["curriculum/delta_v_weight"]) for r in progress])
        np.testing.assert_allclose(weights, np.maximum(0.01 - 0.002 * np.arange(1, 5), 0.001), atol=1e-9)
        assert all(r["eval/return"] != "" for r in progress)  # evaluated every iteration, before and after
        assert [checkpoint_index(c) for c in final] == [2, 3]  # numbering goes on; none written twice
        assert len(RunFolder(folder).seeds()[s].restarts()) == 1
    assert "seed 2: new in this run folder: starts at iteration 1" in said
    # bit for bit: every progress value and the weights of the same seeds trained to 960 without a stop
    # (the checkpoint's sampling state and PPO's KL coefficient carry the run on)
    train(load_experiment(SMOKE, ["training.seeds=[0, 1]", "training.timesteps=960"]), tmp_path / "straight",
          printer=lambda line: None)
    for s in (0, 1):
        runs = (folder, tmp_path / "straight" / "smoke")
        resumed, straight = (read_csv(f / f"seed_{s}" / "progress.csv") for f in runs)
        assert [{k: v for k, v in r.items() if k not in WALL_COLUMNS} for r in resumed] == \
               [{k: v for k, v in r.items() if k not in WALL_COLUMNS} for r in straight], f"seed {s}"
        newest = [max(RunFolder(f).seeds()[s].checkpoints(), key=checkpoint_index) for f in runs]
        assert (newest[0] / MODULE_PATH / "module_state.pkl").read_bytes() == \
               (newest[1] / MODULE_PATH / "module_state.pkl").read_bytes()
    assert [int(r["iteration"]) for r in read_csv(folder / "seed_2" / "progress.csv")] == [1, 2, 3, 4]
    # asked again for the same budget: nothing to do, said without starting anything
    lines.clear()
    again = train(load_experiment(SMOKE, ["training.seeds=[0, 1, 2]", "training.timesteps=960"]), tmp_path,
                  resume=True, printer=lines.append)
    assert all("budget of 960 reached: nothing to do" in line for line in lines[:3]) and len(again) == 3
    # from the command line, the same budget with one more seed and without --timesteps: the run
    # folder's budget (960), not the file's (480); the finished seed stays, the new one trains
    from corl_inspect.cli import main

    capsys.readouterr()
    assert main(["train", str(SMOKE), "--resume", "--seeds", "0", "4", "--output", str(tmp_path)]) == 0
    said = capsys.readouterr().out
    assert "seed 0: at " in said and "budget of 960 reached: nothing to do" in said
    assert "seed 4: new in this run folder" in said
    assert [int(r["iteration"]) for r in read_csv(folder / "seed_4" / "progress.csv")] == [1, 2, 3, 4]
    assert [int(r["iteration"]) for r in read_csv(folder / "seed_0" / "progress.csv")] == [1, 2, 3, 4]


def test_a_checkpoint_without_sampling_state_resumes_and_says_not_bit_for_bit(smoke_run, tmp_path):
    """An older checkpoint (no sampling_state.pkl) still resumes from its weights, and the plan
    says it is not bit for bit; one with it says nothing of the kind."""
    experiment = load_experiment(SMOKE, ["training.seeds=[0, 1]", "training.timesteps=960"])
    old = _copy(smoke_run, tmp_path / "old")
    for state in old.glob("seed_*/checkpoint_*/sampling_state.pkl"):
        state.unlink()
    starts = plan_resume(experiment, old)
    assert starts[0].checkpoint is not None
    assert "not bit for bit: the checkpoint holds no sampling state" in starts[0].line(960)
    assert "not bit for bit" not in plan_resume(experiment, smoke_run[0])[0].line(960)


# --- kills at several moments, each compared with the checkpoints on disk ---------------------

def _group_alive(pgid: int) -> list[int]:
    alive = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[2]) == pgid and fields[0] != "Z":
                alive.append(int(entry.name))
    return alive


def _kill(process: subprocess.Popen) -> None:
    """kill -9 of the whole process group (the driver, Ray's GCS, raylet and workers), then wait
    until none of it is left: no orphaned Ray process."""
    os.killpg(process.pid, signal.SIGKILL)
    process.wait()
    deadline = time.time() + 30
    while _group_alive(process.pid) and time.time() < deadline:
        time.sleep(0.2)
    assert not _group_alive(process.pid), "Ray processes outlived the kill"


def _on_disk(seed_dir: Path) -> tuple[str | None, int, int]:
    """The newest complete checkpoint (name, iteration, env steps), as resume must find it."""
    marked = [c for c in sorted(seed_dir.glob("checkpoint_*"), key=checkpoint_index) if read_checkpoint_mark(c)]
    if not marked:
        return None, 0, 0
    mark = read_checkpoint_mark(marked[-1])
    return marked[-1].name, int(mark["iteration"]), int(mark["env_steps"])


def _assert_one_run(seed_dir: Path, budget: int) -> list[dict[str, str]]:
    """progress.csv reads as one uninterrupted run of the smoke experiment: each iteration once,
    one batch of env steps per iteration up to the budget, the curriculum falling 0.002 per
    iteration to its floor. Returns the rows."""
    progress = read_csv(seed_dir / "progress.csv")
    iterations = [int(r["iteration"]) for r in progress]
    assert iterations == list(range(1, len(iterations) + 1)) and int(progress[-1]["env_steps"]) >= budget
    steps = [int(r["env_steps"]) for r in progress]
    assert all(b - a in range(230, 251) for a, b in zip(steps, steps[1:]))
    weights = np.array([float(r["curriculum/delta_v_weight"]) for r in progress])
    np.testing.assert_allclose(weights, np.maximum(0.01 - 0.002 * np.arange(1, len(weights) + 1), 0.001), atol=1e-9)
    return progress


def test_killed_at_any_moment_every_seed_resumes_from_its_newest_checkpoint(tmp_path):
    """One run, killed with SIGKILL three times (before its first checkpoint, just after one,
    between two), each time resumed: each resume says where it starts, that is the newest
    complete checkpoint on disk at the kill, and the finished run has one row per iteration
    with the curriculum and env steps unbroken, every value as the same run never killed gives."""
    out = tmp_path / "runs"
    command = [sys.executable, "-m", "corl_inspect.cli", "train", str(SMOKE), "--output", str(out),
               "--timesteps", "2880", "--set", "training.checkpoint_every=3"]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    seed_dir = out / "smoke" / "seed_0"

    def rows() -> int:
        return len(read_csv(seed_dir / "progress.csv"))

    def newest() -> int:
        found = [checkpoint_index(c) for c in seed_dir.glob("checkpoint_*") if (c / CHECKPOINT_MARK_FILE).is_file()]
        return max(found, default=-1)

    moments = [  # (what, when to kill)
        ("before the first checkpoint", lambda: rows() >= 1 and newest() < 0),
        ("just after a checkpoint", lambda: newest() >= 1 and rows() == 3 * (newest() + 1)),
        ("between two checkpoints", lambda: rows() % 3 == 1 and rows() >= 7),  # of 12 iterations
    ]
    expected = None
    for k, (what, moment) in enumerate(moments):
        log = (tmp_path / f"session_{k}.log").open("w")
        process = subprocess.Popen([*command, *(["--resume"] if k else [])], cwd=ROOT, env=env, stdout=log,
                                   stderr=subprocess.STDOUT, start_new_session=True)
        deadline = time.time() + 240
        while time.time() < deadline and process.poll() is None:
            if seed_dir.is_dir() and moment():
                break
            time.sleep(0.02)
        assert process.poll() is None, f"the run ended before the kill {what}"
        _kill(process)
        log.close()
        said = (tmp_path / f"session_{k}.log").read_text()
        if expected is not None:
            assert expected in said, f"resume after the kill before: {said[-1500:]}"
        name, iteration, steps = _on_disk(seed_dir)
        expected = ("seed 0: no complete checkpoint on disk: starts again at iteration 1" if name is None else
                    f"seed 0: continues from {name} (iteration {iteration}, {steps:,} env steps)")
    final = subprocess.run([*command, "--resume"], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert final.returncode == 0, final.stdout[-2000:] + final.stderr[-2000:]
    assert expected in final.stdout
    progress = _assert_one_run(seed_dir, 2880)
    names = [c.name for c in seed_dir.glob("checkpoint_*")]
    assert len(names) == len(set(names)) <= 2  # keep_checkpoints: 2
    never_killed = tmp_path / "never_killed"
    done = subprocess.run([*command[:command.index("--output") + 1], str(never_killed),
                           *command[command.index("--output") + 2:]], cwd=ROOT, env=env, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    straight = read_csv(never_killed / "smoke" / "seed_0" / "progress.csv")
    assert [{k: v for k, v in r.items() if k not in WALL_COLUMNS} for r in progress] == \
           [{k: v for k, v in r.items() if k not in WALL_COLUMNS} for r in straight]  # bit for bit


def test_ctrl_c_stops_the_sweep_cleanly_and_resume_finishes_it(tmp_path):
    """Ctrl-C (SIGINT to the process group, as a terminal sends it) while one seed waits for a
    CPU: no traceback, each seed's state and how to go on, exit status 130, no Ray process left;
    --resume then finishes every seed."""
    out = tmp_path / "runs"
    command = [sys.executable, "-m", "corl_inspect.cli", "train", str(SMOKE), "--output", str(out),
               "--timesteps", "2400", "--seeds", "0", "1", "2"]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    seed_dir = out / "smoke" / "seed_0"
    log_path = tmp_path / "interrupted.log"
    with log_path.open("w") as log:
        process = subprocess.Popen(command, cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT,
                                   start_new_session=True)
        deadline = time.time() + 240
        while time.time() < deadline and process.poll() is None:
            if (seed_dir / "progress.csv").is_file() and len(read_csv(seed_dir / "progress.csv")) >= 2:
                break
            time.sleep(0.1)
        assert process.poll() is None, "the run ended before the interrupt"
        os.killpg(process.pid, signal.SIGINT)
        try:
            code = process.wait(timeout=120)
        except subprocess.TimeoutExpired:
            _kill(process)
            raise AssertionError("Ctrl-C did not stop the sweep")
    deadline = time.time() + 30
    while _group_alive(process.pid) and time.time() < deadline:
        time.sleep(0.2)
    assert not _group_alive(process.pid), "Ray processes outlived Ctrl-C"
    said = log_path.read_text()
    assert "Traceback" not in said and code == 130, said[-3000:]
    assert "stopped before the budget" in said and "--resume" in said, said[-3000:]
    final = subprocess.run([*command, "--resume"], cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert final.returncode == 0, final.stdout[-2000:] + final.stderr[-2000:]
    for seed in (0, 1, 2):
        _assert_one_run(out / "smoke" / f"seed_{seed}", 2400)


# --- automatic retry ---------------------------------------------------------------------------

def _trial_pid(log: Path, after: int = 0) -> int | None:
    """The PID of the process training seed 0 in the run's newest session, as train.log says it
    at the session's first iteration (read past byte `after`, so not an earlier session's)."""
    try:
        text = log.read_bytes()[after:].decode(errors="replace")
    except OSError:
        return None
    pids = re.findall(r"seed 0: trains in process (\d+) on ", text)
    return int(pids[-1]) if pids else None


def test_a_seed_whose_process_dies_is_retried_from_its_last_checkpoint(tmp_path):
    """A run resumed to a larger budget, then kill -9 of the trial's own process (its PID from
    result.json) mid-run: Tune restarts it from its last checkpoint without anyone typing
    anything; the seed finishes with one row per iteration, env steps and curriculum unbroken,
    TensorBoard told to forget the retrained steps, and the summary and run_info say it was retried."""
    out = tmp_path / "runs"
    command = [sys.executable, "-m", "corl_inspect.cli", "train", str(SMOKE), "--output", str(out),
               "--set", "training.checkpoint_every=3"]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    seed_dir = out / "smoke" / "seed_0"
    first = subprocess.run([*command, "--timesteps", "960"], cwd=ROOT, env=env, capture_output=True, text=True,
                           timeout=300)
    assert first.returncode == 0, first.stdout[-2000:] + first.stderr[-2000:]
    train_log = out / "smoke" / TRAIN_LOG
    first_session = train_log.stat().st_size  # what the first session wrote
    log = (tmp_path / "train.log").open("w")
    process = subprocess.Popen([*command, "--timesteps", "4800", "--resume"], cwd=ROOT, env=env, stdout=log,
                               stderr=subprocess.STDOUT, start_new_session=True)
    try:
        started, killed, rows = time.time(), None, 0
        while time.time() < started + 600 and process.poll() is None:
            rows = len(read_csv(seed_dir / "progress.csv")) if (seed_dir / "progress.csv").is_file() else 0
            # between two checkpoints (every 3rd iteration), with one or two iterations to redo and
            # iterations left after it (20 in all); a slow machine may step past one window, not all
            if 7 <= rows <= 17 and rows % 3 != 0:
                killed = _trial_pid(train_log, after=first_session)  # this session's trial
                if killed is not None and killed != process.pid:
                    os.kill(killed, signal.SIGKILL)
                    break
            time.sleep(0.02)
        assert killed, (f"the trial's process was not found: {rows} rows after {time.time() - started:.0f} s, "
                        f"exit code {process.poll()}\n" + (tmp_path / "train.log").read_text()[-3000:])
        process.wait(timeout=300)
    finally:
        if process.poll() is None:
            _kill(process)
        log.close()
    said = (tmp_path / "train.log").read_text()
    assert process.returncode == 0, said[-3000:]
    assert re.search(r"smoke seed 0: its process died \(.*\); retry 1 of 2, from checkpoint_\d+", said), said[-3000:]
    assert "retried 1 time after its process died" in said
    progress = _assert_one_run(seed_dir, 4800)
    restarts = RunFolder(out / "smoke").seeds()[0].restarts()  # the resume, then the retry
    assert len(restarts) == 2 and "--resume" in restarts[0]["command"]
    assert restarts[1]["retry"] == 1 and restarts[1]["from_checkpoint"]
    assert "continues from checkpoint_000001 (iteration 4" in said  # the resume's start, said
    assert "unpickles every *.pkl of seed_0/checkpoint_000001" in said
    from tests.test_training import _event_starts

    restart_steps = [int(r["env_steps"]) for r in progress if int(r["iteration"]) in (5,)]
    assert restart_steps[0] in _event_starts(seed_dir)  # TensorBoard purges from each restart on
    assert _trial_pid(train_log, after=first_session) not in (killed, None)  # the rest ran in a new process
    assert all(re.fullmatch(r"127\.0\.0\.1/[0-9a-f]{8}", r["node"]) for r in progress)  # where each ran
