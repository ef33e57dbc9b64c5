"""What may be trusted (docs/security.md): embedded Ray on loopback only, the modules an
experiment imports listed before any is imported, run folders checked before anything in them
is unpickled."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import EXPERIMENTS, ROOT


def _descendants(pid: int) -> set[int]:
    children: dict[int, list[int]] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                ppid = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            children.setdefault(ppid, []).append(int(entry.name))
    found, todo = set(), [pid]
    while todo:
        p = todo.pop()
        found.add(p)
        todo += children.get(p, [])
    return found


def _listening_addresses(pids: set[int]) -> list[str]:
    """Local addresses of the TCP sockets in LISTEN state that these processes hold (from /proc)."""
    inodes = set()
    for pid in pids:
        try:
            for fd in Path(f"/proc/{pid}/fd").iterdir():
                target = os.readlink(fd)
                if target.startswith("socket:["):
                    inodes.add(target[8:-1])
        except OSError:
            continue
    found = []
    for table, width in (("/proc/net/tcp", 8), ("/proc/net/tcp6", 32)):
        for line in Path(table).read_text().splitlines()[1:]:
            fields = line.split()
            if fields[3] == "0A" and fields[9] in inodes:  # 0A: LISTEN
                found.append(fields[1][:width])
    return found


LOOPBACK = {"0100007F", "0000000000000000FFFF00000100007F", "00000000000000000000000001000000"}


def test_embedded_ray_listens_on_loopback_only(ray_session):
    """Every port that the embedded Ray opens (driver, GCS, raylet, workers) is on 127.0.0.1,
    although `ray` was imported long before it started."""
    ray = ray_session

    @ray.remote
    def pid() -> int:
        return os.getpid()

    ray.get(pid.remote())  # a worker is up too
    addresses = _listening_addresses(_descendants(os.getpid()))
    assert addresses, "no listening socket found: the check would prove nothing"
    assert set(addresses) <= LOOPBACK, addresses


def test_check_lists_the_modules_before_importing_them(tmp_path):
    """`check --list-modules` names each module with its file and the key that asks for it, and
    imports none: a plugin module that would write a file when imported writes nothing."""
    package = tmp_path / "strangers"
    package.mkdir()
    marker = tmp_path / "ran"
    (package / "__init__.py").write_text(f"open({str(marker)!r}, 'w').write('imported')\n")
    (package / "rewards.py").write_text(f"open({str(marker)!r}, 'w').write('imported')\nPLUGINS = ()\n")
    experiment = tmp_path / "from_elsewhere.yaml"
    experiment.write_text(f"extends: {EXPERIMENTS / 'smoke.yaml'}\nplugins: [plugins.inspection, strangers.rewards]\n")
    env = {**os.environ, "PYTHONPATH": f"{tmp_path}{os.pathsep}{ROOT}"}
    done = subprocess.run([sys.executable, "-m", "corl_inspect.cli", "check", str(experiment), "--list-modules"],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert not marker.exists(), "listing the modules imported one"
    lines = done.stdout.splitlines()
    stranger = next(line for line in lines if "strangers.rewards" in line)
    assert str(package / "rewards.py") in stranger and "from_elsewhere.yaml: plugins" in stranger
    # an entry the file inherits (and lists again) is credited to the file that listed it first
    inherited = next(line for line in lines if line.startswith("#   plugins.inspection "))
    assert "inspection_binary.yaml: plugins" in inherited and "from_elsewhere" not in inherited, inherited
    assert any("corl_inspect.builtin_plugins" in line and "built in" in line for line in lines)
    # without --list-modules the list comes first (on stderr), then the import runs
    done = subprocess.run([sys.executable, "-m", "corl_inspect.cli", "check", str(experiment)],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert done.stderr.startswith("# imports") and "strangers.rewards" in done.stderr
    assert marker.exists()


def test_module_location_finds_without_importing():
    from corl_inspect.imports import module_location

    assert module_location("plugins.examples.proximity_reward") == str(ROOT / "plugins" / "examples" / "proximity_reward.py")
    assert module_location("no_such_module.anywhere") is None


@pytest.mark.parametrize("address", ["ray://127.0.0.1:10001"])
def test_ray_client_addresses_need_the_flag(address):
    from corl_inspect.errors import ExperimentError
    from corl_inspect.training.cluster_access import check_cluster

    with pytest.raises(ExperimentError, match="cannot be checked"):
        check_cluster(address)
    said = []
    check_cluster(address, insecure=True, printer=said.append)
    assert said and "not checked" in said[0]


def _copy_run(smoke_run, tmp_path) -> Path:
    import shutil

    run_dir, _, _ = smoke_run
    copy = tmp_path / "smoke"
    shutil.copytree(run_dir, copy)
    return copy


def _booby_trap(checkpoint: Path, marker: Path) -> None:
    """Replace the policy's state by a pickle that writes `marker` when it is unpickled."""
    import pickle

    class Trap:
        def __reduce__(self):
            return (Path.write_text, (marker, "unpickled"))

    from corl_inspect.saved_state import MODULE_PATH

    (checkpoint / MODULE_PATH / "module_state.pkl").write_bytes(pickle.dumps(Trap()))


@pytest.mark.parametrize("damage, problem", [
    ("run_info", "run_info.json is missing"),
    ("seed", "does not hold seed 0's run"),
    ("rllib_mark", "not an RLlib checkpoint"),
    ("module_file", "policy module is incomplete"),
])
def test_a_damaged_run_folder_is_refused_before_anything_is_unpickled(smoke_run, tmp_path, damage, problem):
    from corl_inspect.errors import ExperimentError
    from corl_inspect.evaluation.evaluate import evaluate_run
    from corl_inspect.evaluation.export import export_run
    from corl_inspect.run_folder import RunFolder
    from corl_inspect.saved_state import MODULE_PATH, RLLIB_CHECKPOINT_FILE

    run_dir = _copy_run(smoke_run, tmp_path)
    seed = RunFolder(run_dir).seeds()[0]
    final = seed.checkpoints()[-1]
    marker = tmp_path / "trap"
    _booby_trap(final, marker)
    if damage == "run_info":
        (seed.folder / "run_info.json").unlink()
    elif damage == "seed":
        (seed.folder / "run_info.json").write_text('{"seed": 7, "experiment": "smoke"}')
    elif damage == "rllib_mark":
        (final / RLLIB_CHECKPOINT_FILE).unlink()
    else:
        (final / MODULE_PATH / "class_and_ctor_args.pkl").unlink()
    before = sorted(p.relative_to(run_dir) for p in run_dir.rglob("*"))
    from corl_inspect.evaluation.report import write_report

    loads = [lambda: evaluate_run(run_dir, episodes=2, printer=lambda _: None),
             lambda: export_run(run_dir, printer=lambda _: None),
             lambda: write_report(run_dir, printer=lambda _: None, animate=False)]
    if damage in ("run_info", "seed"):  # compare reads no checkpoint, but imports the plugins
        from corl_inspect.evaluation.compare import compare_runs

        loads.append(lambda: compare_runs([run_dir], tmp_path / "compare", printer=lambda _: None))
    for load in loads:
        with pytest.raises(ExperimentError, match=problem) as exc:
            load()
        assert exc.value.file and str(seed.folder) in exc.value.file
    assert not marker.exists()
    assert sorted(p.relative_to(run_dir) for p in run_dir.rglob("*")) == before  # nothing written, nothing lost


def test_loading_says_what_it_imports_and_unpickles(smoke_run, tmp_path):
    """Before a run folder's policies load, the command says which modules and pickles it will
    load; the trap shows that the pickle is indeed what runs code."""
    from corl_inspect.evaluation.evaluate import evaluate_run

    run_dir = _copy_run(smoke_run, tmp_path)
    said = []
    evaluate_run(run_dir, episodes=2, reps=100, printer=said.append)
    assert "imports corl_inspect.builtin_plugins, plugins.inspection" in said[0]
    assert "unpickles class_and_ctor_args.pkl, module_state.pkl" in said[0] and "seed_0/checkpoint_" in said[0]
    assert "docs/security.md" in said[0]
    marker = tmp_path / "trap"
    from corl_inspect.run_folder import RunFolder

    _booby_trap(RunFolder(run_dir).seeds()[0].checkpoints()[-1], marker)
    with pytest.raises(Exception):
        evaluate_run(run_dir, episodes=2, reps=100, printer=lambda _: None)
    assert marker.read_text() == "unpickled"  # a checkpoint is code: what docs/security.md says
