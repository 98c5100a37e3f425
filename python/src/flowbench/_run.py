"""``evaluate``: serve a model object from this process and run the flowbench binary against it.

The model is served with the project's own ``policies/serve.py`` handler (so the protocol is the
one the binary speaks, whatever its version) on a loopback port, in a thread of this process;
the binary runs ``flowbench run --model server:URL`` in a session of its own, so Ctrl-C here is
passed on to it once, as a terminal would, and the run stays resumable.
"""

from __future__ import annotations

import importlib.util
import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterable, Mapping, Sequence
from http.server import HTTPServer
from pathlib import Path
from socketserver import ThreadingMixIn
from types import ModuleType, TracebackType
from typing import IO, Any

from ._results import Result, load


class RunError(RuntimeError):
    """The flowbench binary exited with an error; ``run_dir`` holds what it recorded, or is None
    when it failed before making the run's folder."""

    def __init__(self, message: str, run_dir: Path | None):
        super().__init__(message)
        self.run_dir = run_dir


def find_binary() -> str:
    """The flowbench executable: ``FLOWBENCH_BIN``, else ``flowbench`` on the PATH (``make
    install``), else the checkout's ``target/release/flowbench`` when this package is that
    checkout's ``python/`` folder."""
    named = os.environ.get("FLOWBENCH_BIN")
    if named:
        if not os.access(named, os.X_OK):
            raise FileNotFoundError(f"FLOWBENCH_BIN={named} is not an executable file")
        return named
    on_path = shutil.which("flowbench")
    if on_path:
        return on_path
    checkout = Path(__file__).resolve().parents[3] / "target" / "release" / "flowbench"
    if os.access(checkout, os.X_OK):
        return str(checkout)
    raise FileNotFoundError(
        "no flowbench binary: put it on the PATH (make install), build the checkout (make build), or set FLOWBENCH_BIN"
    )


def install_paths(binary: str) -> dict[str, str]:
    """Where the binary finds its files (``flowbench doctor --paths``): root, config, venv, ..."""
    out = subprocess.run([binary, "doctor", "--paths"], capture_output=True, text=True)
    if out.returncode != 0:
        raise RuntimeError(f"{binary} doctor --paths failed: {out.stderr.strip()}")
    return dict(line.split(": ", 1) for line in out.stdout.splitlines() if ": " in line)


def serve_module(root: str | os.PathLike[str]) -> ModuleType:
    """The project's ``policies/serve.py``, imported from the binary's project root."""
    path = Path(root) / "policies" / "serve.py"
    name = "flowbench_serve"
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        sys.modules[name] = module
    return sys.modules[name]


class ThreadingServer(ThreadingMixIn, HTTPServer):
    # One thread per connection: each worker keeps its connection open between requests.
    daemon_threads = True


class Served:
    """``model`` on http://127.0.0.1:PORT (``port`` 0: any free one) while the block runs. The
    workers' requests are answered in threads; ``calls`` (``batching.caller``) calls the model:
    one request at a time, or the pending ones together in ``predict_batch``."""

    def __init__(self, model: Any, name: str, root: str, calls: Any, port: int = 0, version: str | None = None):
        self.calls = calls
        handler = serve_module(root).make_handler(model, name, version, calls)
        try:
            self.server = ThreadingServer(("127.0.0.1", port), handler)
        except OSError as e:
            calls.close()
            raise RuntimeError(f"cannot serve the model on 127.0.0.1:{port} ({e})") from e
        self.url = f"http://127.0.0.1:{self.server.server_address[1]}"
        self.thread = threading.Thread(target=self.server.serve_forever, name="flowbench-model-server", daemon=True)

    def __enter__(self) -> Served:
        self.thread.start()
        return self

    def __exit__(self, *exc: type[BaseException] | BaseException | TracebackType | None) -> None:
        self.server.shutdown()
        self.server.server_close()
        self.calls.close()


def model_calls(root: str, model: Any, batch: bool, window_ms: float | None, max_batch: int | None) -> Any:
    """How the served model is called (``batching.caller`` of the project's ``policies/``): a bad
    ``batch_window_ms`` or ``max_batch`` stops here, before the run, naming the argument."""
    batching = serve_module(root).batching
    return batching.caller(model, batch, batching.WINDOW_MS if window_ms is None else window_ms, max_batch)


def relay(stream: Iterable[str], sink: IO[str] | None, keep: list[str]) -> None:
    """Copies the binary's output to this process's stream line by line (a notebook shows
    sys.stderr, not the file descriptor the binary inherits), keeping the last lines."""
    for line in stream:
        keep.append(line)
        del keep[:-20]
        if sink is not None:
            sink.write(line)
            sink.flush()


def run_flags(
    tasks: str | Sequence[str] | None,
    trials: int | None,
    backend: str | None,
    seed: int | None,
    jobs: int | None,
    config: str | os.PathLike[str] | None,
    sets: Mapping[str, Any] | None,
) -> list[str]:
    """The ``flowbench run`` flags of ``evaluate``'s arguments."""
    flags = []
    if tasks is not None:
        flags += ["--tasks", ",".join([tasks] if isinstance(tasks, str) else tasks)]
    for flag, value in (("--trials", trials), ("--backend", backend), ("--seed", seed), ("--jobs", jobs), ("--config", config)):
        if value is not None:
            flags += [flag, str(value)]
    for key, value in (sets or {}).items():
        flags += ["--set", f"{key}={json.dumps(value) if not isinstance(value, str) else value}"]
    return flags


def recorded_port(run_dir: Path) -> int:
    """The loopback port a run in ``run_dir`` recorded its model server at (``run.model``)."""
    model = json.loads((run_dir / "config.json").read_text())["run"]["model"]
    prefix = "server:http://127.0.0.1:"
    if not isinstance(model, str) or not model.startswith(prefix):
        raise ValueError(
            f"{run_dir} is not a run of flowbench.evaluate (its model is {model!r}); resume it with `flowbench run --resume`"
        )
    return int(model[len(prefix):].rstrip("/"))


def default_out(backend: str | None, name: str) -> Path:
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    safe = "".join(c if c.isalnum() or c in "=.-" else "_" for c in name)[:60]
    return Path("results") / "runs" / f"{stamp}-{backend or 'default'}-{safe}"


def evaluate(
    model: Any,
    tasks: str | Sequence[str] | None = None,
    trials: int | None = None,
    backend: str | None = None,
    *,
    seed: int | None = None,
    jobs: int | None = None,
    out: str | os.PathLike[str] | None = None,
    resume: bool = False,
    config: str | os.PathLike[str] | None = None,
    sets: Mapping[str, Any] | None = None,
    name: str | None = None,
    version: str | None = None,
    batch: bool = True,
    batch_window_ms: float | None = None,
    max_batch: int | None = None,
    quiet: bool = False,
) -> Result:
    """Runs flowbench on ``model`` (any object with ``predict(scene, query, instruction, horizon,
    rng)``, as a plugin class's instance) and returns the run's :class:`Result`.

    tasks: task ids (a list or "a,b"; default every task); trials, backend, seed, jobs: as the
    CLI's flags (default: the config's); config: a YAML file merged over flowbench.yaml; sets:
    {"policy.beta": 1, ...} as ``--set``s; out: the run folder (default
    results/runs/<time>-<backend>-<class>); resume: continue the run in ``out`` when it has one
    (a run stopped by Ctrl-C, or one to top up with more trials), else start it there; name: the
    model's name in the results and on the leaderboard (default its class name), and version its
    version, recorded as NAME@VERSION; batch: call ``predict_batch`` with the workers' pending
    requests together when the model defines it (False: ``predict``, one request at a time);
    batch_window_ms: how long the first pending request waits for others (default 5 ms);
    max_batch: the most requests in one call (default no limit); quiet: no progress lines.
    """
    if not callable(getattr(model, "predict", None)):
        raise TypeError(f"{type(model).__name__} has no predict(scene, query, instruction, horizon, rng) method")
    name = name or type(model).__name__
    binary = find_binary()
    root = install_paths(binary)["root"]
    out = Path(out) if out is not None else default_out(backend, name)
    resuming = resume and (out / "config.json").is_file()
    port = recorded_port(out) if resuming else 0
    flags = run_flags(tasks, trials, backend, seed, jobs, config, sets)
    calls = model_calls(root, model, batch, batch_window_ms, max_batch)
    with Served(model, name, root, calls, port, version) as served:
        where = ["--resume", str(out)] if resuming else ["--out", str(out)]
        # --caller python: the binary's advice (how to resume, what a resume refuses) is this
        # call's, resume=True, not `flowbench run --resume`, which would find no model server.
        args = [binary, "run", "--model", f"server:{served.url}", "--caller", "python", *where, *flags]
        proc = subprocess.Popen(
            args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, bufsize=1, start_new_session=True
        )
        last_err, last_out = [], []
        relays = [
            threading.Thread(target=relay, args=(proc.stderr, None if quiet else sys.stderr, last_err), daemon=True),
            threading.Thread(target=relay, args=(proc.stdout, None if quiet else sys.stdout, last_out), daemon=True),
        ]
        for t in relays:
            t.start()
        try:
            code = proc.wait()
        except KeyboardInterrupt:
            # As a terminal's Ctrl-C: the binary and its workers; it keeps what it recorded.
            try:
                os.killpg(proc.pid, signal.SIGINT)
            except ProcessLookupError:  # it had just ended
                pass
            proc.wait()
            for t in relays:
                t.join()
            # The binary said how to continue unless it was stopped before it could.
            if not any("resume=True" in line for line in last_err):
                again = f"flowbench.evaluate(model, out={str(out)!r}, resume=True)"
                print(f"flowbench: interrupted; continue with {again}", file=sys.stderr)
            raise
        for t in relays:
            t.join()
    if code != 0:
        said = next((line.strip() for line in reversed(last_err) if line.startswith("error:")), f"exit status {code}")
        # A run refused before it started (a bad flag, an unknown task) made no folder to name.
        if not (out / "config.json").is_file():
            raise RunError(f"flowbench run failed ({said}); nothing was recorded", None)
        raise RunError(f"flowbench run failed ({said}); its folder is {out}", out)
    return load(out)
