"""One episode as a Ray task, run the way a local `--jobs` slot runs it: by a `flowbench slot`
process (the supervisor that labels crashes and hangs, with its `flowbench worker` under it).
The slot is kept for the life of this Ray worker process, so the model and the engine load once
per process, not once per episode. Ray workers import this module by name: the driver puts the
project root on their PYTHONPATH (docs/cluster.md: a shared install)."""

import json
import os
import subprocess

# This process's slot: (the run's hello line, the slot process), or None.
_slot: tuple[str, subprocess.Popen[str]] | None = None


def _open(hello: str) -> subprocess.Popen[str]:
    exe = os.environ["FLOWBENCH_EXE"]
    # --parent-pid: the slot (and its worker) die with this process, so a lost Ray worker
    # leaves no episode running that nobody will record.
    proc = subprocess.Popen(
        [exe, "slot", "--parent-pid", str(os.getpid())],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        cwd=os.environ["FLOWBENCH_CWD"],
        text=True,
    )
    proc.stdin.write(hello + "\n")
    proc.stdin.flush()
    return proc


def run_episode(hello: str, job: str) -> list[str]:
    """Runs one job line of the run whose hello line is `hello`; returns the slot's reply lines
    for it: a `ready` when its worker started, then the episode's `done`, or one `fatal`."""
    global _slot
    if _slot is None or _slot[0] != hello or _slot[1].poll() is not None:
        if _slot is not None:
            _slot[1].stdin.close()
            _slot[1].wait()
        _slot = (hello, _open(hello))
    proc = _slot[1]
    proc.stdin.write(job + "\n")
    proc.stdin.flush()
    replies = []
    while True:
        line = proc.stdout.readline()
        if not line:
            _slot = None
            raise RuntimeError(f"the flowbench slot process ended (status {proc.wait()}) during the job {job}")
        replies.append(line.rstrip("\n"))
        if next(iter(json.loads(line))) in ("done", "fatal"):
            return replies
