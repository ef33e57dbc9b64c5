"""A two-node Ray cluster on loopback with token authentication, for tests: Ray's own
`ray.cluster_utils.Cluster` (a head and a second node, 2 CPUs each) in this process.

    python -m tests.two_node_cluster        prints `ADDRESS <host:port>` and `WORKER <node id>`, then
                                            reads commands: `lose` kills the second node's processes
                                            (SIGKILL, as a lost machine), `stop` shuts everything down.

`ray start` cannot make this on one machine: a second node needs Ray's multi-node switch, which
moves every node onto the machine's network address; the test cluster keeps them on 127.0.0.1.
"""
import os
import sys

os.environ["RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"] = "0"  # before ray is imported: nodes on loopback

from ray.cluster_utils import Cluster  # noqa: E402


def main() -> None:
    cluster = Cluster(initialize_head=True, enable_token_auth=True, shutdown_at_exit=True,
                      head_node_args={"num_cpus": 2, "include_dashboard": False})
    worker = cluster.add_node(num_cpus=2)
    cluster.wait_for_nodes()
    print(f"ADDRESS {cluster.address}", flush=True)
    print(f"WORKER {worker.node_id}", flush=True)
    try:
        for line in sys.stdin:
            command = line.strip()
            if command == "lose":
                cluster.remove_node(worker, allow_graceful=False)
                print("LOST", flush=True)
            elif command == "stop":
                break
    finally:
        cluster.shutdown()


if __name__ == "__main__":
    main()
