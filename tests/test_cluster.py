"""Training on a real Ray cluster: a head node on loopback with token authentication."""
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path

import pytest

from corl_inspect.files import read_csv
from tests.conftest import EXPERIMENTS, ROOT

RAY = Path(sys.executable).with_name("ray")
# a head node listens on Ray's fixed ports beside the one it is given (its client server's, 10001):
# with pytest-xdist, this file's tests run one after another on one worker
pytestmark = pytest.mark.xdist_group("ray_head_nodes")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextmanager
def started_head(tmp_path: Path, auth_mode: str = "token"):
    """A head node on loopback, with Ray's token (the default) or with authentication disabled;
    yields (address, env for a client that holds the token when there is one)."""
    home = tmp_path / "home"
    home.mkdir(mode=0o700)
    env = {**os.environ, "HOME": str(home), "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0",  # loopback only
           "PYTHONPATH": str(ROOT)}
    head_env = {**env, "RAY_AUTH_MODE": auth_mode}
    if auth_mode == "token":
        subprocess.run([str(RAY), "get-auth-token", "--generate"], env=env, check=True, capture_output=True,
                       timeout=60)
        token = home / ".ray" / "auth_token"
        assert token.is_file() and (token.stat().st_mode & 0o077) == 0
    port = free_port()
    # --block keeps the head's processes under one process group, which is stopped as a whole at
    # the end (unlike `ray stop`, this leaves any other Ray instance on the machine alone)
    head = subprocess.Popen([str(RAY), "start", "--head", "--block", f"--port={port}", "--node-ip-address=127.0.0.1",
                             "--num-cpus=2", "--include-dashboard=false", "--disable-usage-stats"],
                            env=head_env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.time() + 120
        while time.time() < deadline:  # the head's control service accepts connections
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", port)) == 0:
                    break
            time.sleep(0.5)
        else:
            raise AssertionError("the head node did not come up")
        yield f"127.0.0.1:{port}", env
    finally:
        # kill -9 of the head's own group: nothing of a test's head needs a clean shutdown, and
        # SIGTERM's took Ray about 30 s per test
        os.killpg(head.pid, signal.SIGKILL)
        head.wait(timeout=60)
        _wait_group_gone(head.pid)


def _wait_group_gone(pgid: int, timeout: float = 90.0) -> None:
    """Ray's processes outlive `ray start --block` by a few seconds: wait for the whole group,
    then kill what is left, so that no test leaves a Ray process behind."""
    deadline = time.time() + timeout
    while time.time() < deadline:
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return
        time.sleep(1.0)
    os.killpg(pgid, signal.SIGKILL)


@pytest.fixture()
def head(tmp_path):
    with started_head(tmp_path) as started:
        yield started


@pytest.fixture()
def open_head(tmp_path):
    with started_head(tmp_path, auth_mode="disabled") as started:
        yield started


def _train(address, env, out, *extra):
    return subprocess.run([sys.executable, "-m", "corl_inspect.cli", "train", str(EXPERIMENTS / "smoke.yaml"),
                           "--address", address, "--output", str(out), *extra],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)


@pytest.mark.skipif(shutil.which(str(RAY)) is None, reason="ray command not installed")
def test_train_on_a_cluster_with_address(head, tmp_path):
    address, env = head
    out = tmp_path / "runs"
    done = _train(address, env, out)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    assert f"cluster {address}" in done.stdout and "1 of 1 seed(s) finished" in done.stdout
    assert (out / "smoke" / "seed_0" / "progress.csv").read_text().count("\n") == 3  # header + 2 iterations


@pytest.mark.skipif(shutil.which(str(RAY)) is None, reason="ray command not installed")
def test_a_cluster_without_token_is_refused_unless_insecure(open_head, tmp_path):
    """A head started with RAY_AUTH_MODE=disabled answers anyone: refused, with the fix, before
    anything is written; --insecure-cluster connects (with a warning) and trains."""
    address, env = open_head
    out = tmp_path / "runs"
    refused = _train(address, env, out)
    assert refused.returncode == 2, refused.stdout[-2000:] + refused.stderr[-2000:]
    assert "does not require a token" in refused.stderr and "--insecure-cluster" in refused.stderr
    assert "docs/security.md" in refused.stderr
    assert not (out / "smoke").exists()
    allowed = _train(address, env, out, "--insecure-cluster")
    assert allowed.returncode == 0, allowed.stdout[-3000:] + allowed.stderr[-3000:]
    assert "WARNING" in allowed.stdout and "does not require a token" in allowed.stdout
    assert "1 of 1 seed(s) finished" in allowed.stdout


def test_an_address_where_nothing_answers_is_a_clear_error(tmp_path):
    from corl_inspect.errors import ExperimentError
    from corl_inspect.training.cluster_access import check_cluster

    with pytest.raises(ExperimentError, match="no Ray cluster answered") as exc:
        check_cluster(f"127.0.0.1:{free_port()}")
    assert exc.value.key == "--address"


def read_progress(seed_dir: Path) -> list[dict[str, str]]:
    return read_csv(seed_dir / "progress.csv")


@contextmanager
def two_nodes(tmp_path: Path):
    """`tests/two_node_cluster.py` in its own process group with a private HOME (its token):
    yields (address, env for a driver with that token, the lost node's name in progress.csv,
    a function that loses the second node)."""
    home = tmp_path / "home"
    home.mkdir(mode=0o700)
    env = {**os.environ, "HOME": str(home), "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0",  # a driver on loopback too
           "PYTHONPATH": str(ROOT)}
    helper = subprocess.Popen([sys.executable, "-m", "tests.two_node_cluster"], cwd=ROOT, env=env,
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                              start_new_session=True)
    try:
        said = {}
        while len(said) < 2:
            line = helper.stdout.readline()
            assert line, "the two-node cluster did not come up"
            key, _, value = line.strip().partition(" ")
            if key in ("ADDRESS", "WORKER"):
                said[key] = value

        def lose() -> None:
            helper.stdin.write("lose\n")
            helper.stdin.flush()
            assert helper.stdout.readline().strip() == "LOST"

        yield said["ADDRESS"], env, f"127.0.0.1/{said['WORKER'][:8]}", lose
    finally:
        try:
            helper.stdin.write("stop\n")
            helper.stdin.flush()
            helper.wait(timeout=60)
        except (OSError, subprocess.TimeoutExpired):
            pass
        try:
            os.killpg(helper.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        _wait_group_gone(helper.pid)


@pytest.mark.skipif(shutil.which(str(RAY)) is None, reason="ray command not installed")
def test_a_node_lost_mid_sweep_loses_no_seed(tmp_path):
    """A 4-seed sweep over a head and a second node (2 CPUs each, loopback, token); the second node
    is killed while seeds train on it. Those seeds restart on the head from their last checkpoints
    (training.max_failures), every seed finishes with one row per iteration, each row says on which
    node it ran, and the rows trained on the lost node up to its last checkpoint are kept."""
    out = tmp_path / "runs"
    with two_nodes(tmp_path) as (address, env, lost_node, lose):
        log = (tmp_path / "train.log").open("w")
        sweep = subprocess.Popen([sys.executable, "-m", "corl_inspect.cli", "train", str(EXPERIMENTS / "smoke.yaml"),
                                  "--address", address, "--output", str(out), "--seeds", "0", "1", "2", "3",
                                  "--timesteps", "4800", "--set", "training.checkpoint_every=2"],
                                 cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        on_lost: set[int] = set()
        deadline = time.time() + 300
        while time.time() < deadline and sweep.poll() is None:
            rows = {s: read_progress(out / "smoke" / f"seed_{s}") for s in range(4)}
            on_lost = {s for s, rs in rows.items() if rs and rs[-1]["node"] == lost_node}
            if on_lost and all(len(rs) >= 4 for rs in rows.values()):
                break  # every seed has trained a while, some of them on the second node
            time.sleep(0.1)
        assert on_lost, "no seed trained on the second node"
        lose()
        sweep.wait(timeout=600)
        log.close()
    said = (tmp_path / "train.log").read_text()
    assert sweep.returncode == 0, said[-3000:]
    assert "4 of 4 seed(s) finished" in said
    for s in range(4):
        progress = read_progress(out / "smoke" / f"seed_{s}")
        iterations = [int(r["iteration"]) for r in progress]
        assert iterations == list(range(1, len(iterations) + 1)) and int(progress[-1]["env_steps"]) >= 4800
        if s in on_lost:
            assert f"seed {s}: its process died" in said
            assert lost_node in {r["node"] for r in progress}  # rows up to its last checkpoint kept
            assert progress[-1]["node"] != lost_node  # finished elsewhere
