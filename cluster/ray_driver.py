"""The Ray executor's driver, started by `flowbench run --executor ray` (not by hand). It reads
the run's hello line, then one job line per episode, on stdin; connects to the cluster; submits
one task per episode (`num_cpus=1`, rerun by Ray when its worker process or node is lost); and
writes each task's reply lines to stdout as Ray returns them, for flowbench to record. What it
cannot get past is one `fatal` line."""

import argparse
import json
import os
import socket
import sys
from typing import Any


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--address", help="the cluster (default: RAY_ADDRESS, else the one started on this machine)")
    ap.add_argument("--exe", required=True, help="the flowbench executable, at the same path on every node")
    ap.add_argument("--root", required=True, help="the project root, at the same path on every node")
    ap.add_argument("--venv", required=True, help="the Python venv, at the same path on every node")
    ap.add_argument("--max-retries", type=int, required=True)
    args = ap.parse_args()
    # The protocol gets a private copy of stdout; whatever Ray prints goes to stderr.
    proto = os.fdopen(os.dup(1), "w")
    os.dup2(2, 1)

    def reply(obj: dict[str, Any]) -> None:
        proto.write(json.dumps(obj) + "\n")
        proto.flush()

    hello = sys.stdin.readline().rstrip("\n")
    jobs = [line.rstrip("\n") for line in sys.stdin if line.strip()]
    # The project root is on PYTHONPATH (harness/run/ray.rs), as on every Ray worker's below.
    import ray

    from cluster.ray_task import run_episode

    address = args.address or os.environ.get("RAY_ADDRESS") or "auto"
    # What a worker on any node needs to find the same install (docs/cluster.md).
    env = {
        "FLOWBENCH_EXE": args.exe,
        "FLOWBENCH_ROOT": args.root,
        "FLOWBENCH_VENV": args.venv,
        "FLOWBENCH_CWD": os.getcwd(),
        "PYTHONPATH": args.root,
    }
    try:
        if address != "auto" and "://" not in address:
            # ray.init waits minutes for a head that is not there; a plain connect says so now.
            host, _, port = address.rpartition(":")
            socket.create_connection((host, int(port)), timeout=10).close()
        ray.init(address=address, runtime_env={"env_vars": env}, logging_level="WARNING")
    except Exception as e:  # noqa: BLE001 - any failure to connect ends the run with its message
        reply({"fatal": {"error": f"cannot connect to the Ray cluster at {address}: {e} (docs/cluster.md)"}})
        return
    task = ray.remote(num_cpus=1, max_retries=args.max_retries)(run_episode)
    hello_ref = ray.put(hello)
    refs = {task.remote(hello_ref, job): job for job in jobs}
    waiting = list(refs)
    while waiting:
        ready, waiting = ray.wait(waiting, num_returns=1)
        for ref in ready:
            try:
                lines = ray.get(ref)
            except ray.exceptions.RayError as e:
                reply({"fatal": {"error": f"the Ray task of {refs[ref]} failed: {e}"}})
                return
            proto.write("".join(line + "\n" for line in lines))
            proto.flush()


if __name__ == "__main__":
    main()
