"""Training on a real Ray cluster: a head node on loopback with token authentication."""
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.conftest import EXPERIMENTS, ROOT

RAY = Path(sys.executable).with_name("ray")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture()
def head(tmp_path):
    home = tmp_path / "home"
    home.mkdir(mode=0o700)
    env = {**os.environ, "HOME": str(home), "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0",  # loopback only
           "PYTHONPATH": str(ROOT)}
    subprocess.run([str(RAY), "get-auth-token", "--generate"], env=env, check=True, capture_output=True, timeout=60)
    token = home / ".ray" / "auth_token"
    assert token.is_file() and (token.stat().st_mode & 0o077) == 0
    port = free_port()
    # --block keeps the head's processes under one process group, which is stopped as a whole at
    # the end (unlike `ray stop`, this leaves any other Ray instance on the machine alone)
    head = subprocess.Popen([str(RAY), "start", "--head", "--block", f"--port={port}", "--node-ip-address=127.0.0.1",
                             "--num-cpus=2", "--include-dashboard=false", "--disable-usage-stats"],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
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


@pytest.mark.skipif(shutil.which(str(RAY)) is None, reason="ray command not installed")
def test_train_on_a_cluster_with_address(head, tmp_path):
    address, env = head
    out = tmp_path / "runs"
    done = subprocess.run([sys.executable, "-m", "corl_inspect.cli", "train", str(EXPERIMENTS / "smoke.yaml"),
                           "--address", address, "--output", str(out)],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    assert f"cluster {address}" in done.stdout and "1 of 1 seed(s) finished" in done.stdout
    assert (out / "smoke" / "seed_0" / "progress.csv").read_text().count("\n") == 3  # header + 2 iterations
