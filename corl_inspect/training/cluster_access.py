"""Which Ray a sweep talks to, and whether that Ray lets strangers in (docs/security.md).

A Ray cluster runs whatever any client that reaches its ports sends it. Embedded Ray is kept on
the loopback interface; an existing cluster (`--address`) must require Ray's token, which is
checked before the driver connects: a separate process without a token asks the cluster's
control service (GCS) for something; a cluster that answers would answer anyone.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys

from corl_inspect.errors import ExperimentError

LOOPBACK_SWITCH = "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"  # Ray's switch between loopback and the node's address
PROBE_TIMEOUT_S = 90.0  # an unreachable address makes Ray's client retry for about 40 s

# Run in a fresh interpreter: Ray reads its authentication mode once per process, and this
# driver must stay in token mode. No token is given to the probe (mode disabled, HOME elsewhere).
_PROBE = """
import json, socket, sys
from ray._private.services import canonicalize_bootstrap_address
from ray._raylet import GcsClient
address = canonicalize_bootstrap_address(sys.argv[1]) or sys.argv[1]
host, _, port = address.rpartition(":")
try:
    socket.create_connection((host.strip("[]"), int(port)), timeout=10).close()
except (OSError, ValueError) as exc:  # nothing listens: say so at once, not after Ray's retries
    print(json.dumps({"address": address, "open": False, "kind": type(exc).__name__, "error": str(exc)}))
    sys.exit()
try:
    GcsClient(address=address).internal_kv_keys(b"", namespace=None, timeout=10)
    print(json.dumps({"address": address, "open": True}))
except Exception as exc:  # AuthenticationError: the token is required
    print(json.dumps({"address": address, "open": False, "kind": type(exc).__name__, "error": str(exc)[:300]}))
"""


def keep_embedded_on_loopback() -> None:
    """Embedded Ray listens on 127.0.0.1 only. Ray reads the switch when `ray` is first imported
    (long before a sweep starts here), so the constant it read is set as well as the variable
    that Ray's own processes inherit."""
    os.environ[LOOPBACK_SWITCH] = "0"
    import ray._private.ray_constants as ray_constants

    ray_constants.ENABLE_RAY_CLUSTER = False


def probe_cluster(address: str) -> dict:
    """What a client without a token gets from the cluster at `address`: {"address", "open"}
    and, when refused, the error's kind and text."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("RAY_AUTH_TOKEN")}
    env.update(RAY_AUTH_MODE="disabled", HOME=os.devnull)  # no ~/.ray/auth_token to find
    try:
        done = subprocess.run([sys.executable, "-c", _PROBE, address], env=env, capture_output=True, text=True,
                              timeout=PROBE_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        return {"address": address, "open": False, "kind": "Timeout", "error": "no answer"}
    lines = [line for line in done.stdout.splitlines() if line.startswith("{")]
    if not lines:
        return {"address": address, "open": False, "kind": "ProbeFailed", "error": done.stderr.strip()[-300:]}
    return json.loads(lines[-1])


def check_cluster(address: str, insecure: bool = False, printer=print) -> None:
    """Refuse a cluster that does not require Ray's token, unless `insecure` (then connect to
    it, saying so). Raises ExperimentError with the fix."""
    if address.startswith("ray://"):
        if insecure:
            printer(f"WARNING: {address}: Ray Client address, its token requirement is not checked (--insecure-cluster)")
            return
        raise ExperimentError("a Ray Client address (ray://) cannot be checked for token authentication",
                              key="--address", given=address,
                              allowed="the head's host:port (its GCS port, 6379 by default), or --insecure-cluster "
                                      "to skip the check")
    probe = probe_cluster(address)
    if not probe["open"]:
        if probe["kind"] == "AuthenticationError":
            return  # the cluster turned away a client without the token: it requires it
        raise ExperimentError(f"no Ray cluster answered ({probe['kind']}: {probe['error']})", key="--address",
                              given=address, allowed="the host:port of a running head node (ray start --head)")
    if not insecure:
        raise ExperimentError(
            f"the Ray cluster at {probe['address']} does not require a token: anyone who can reach its port can "
            "run code on every node (docs/security.md)", key="--address", given=address,
            allowed="a cluster started with token authentication (Ray's default: `ray get-auth-token --generate` "
                    "on the head, then `ray start`; docs/cluster.md), or --insecure-cluster to connect anyway")
    printer(f"WARNING: the Ray cluster at {probe['address']} does not require a token (--insecure-cluster); "
            "anyone who can reach its port can run code on it")
    # such a cluster refuses a client that sends a token; Ray read its mode at import: re-read it
    os.environ["RAY_AUTH_MODE"] = "disabled"
    from ray._raylet import Config

    Config.initialize("")
