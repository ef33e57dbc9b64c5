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

from tests.conftest import EXPERIMENTS, ROOT

RAY = Path(sys.executable).with_name("ray")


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
        os.killpg(head.pid, signal.SIGTERM)
        try:
            head.wait(timeout=60)
        except subprocess.TimeoutExpired:
            os.killpg(head.pid, signal.SIGKILL)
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
