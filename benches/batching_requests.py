#!/usr/bin/env python3
"""Batched serving without the simulation: `--clients N` threads, each a worker whose own part of
a policy step (a sleep drawn uniformly from `--step-ms`, as a worker whose simulation runs on a
CPU of its own, a Ray node's) alternates with one request to `policies/serve.py` serving
benches/fixed_cost.py (`--sleep-ms` per call however many requests it holds), with batching and
without (`--no-batch`). The requests are a policy step's real size (2048 scene points, 128 query
points); what is measured is the requests answered per second over `--seconds`.

    .venv/bin/python benches/batching_requests.py [--sleep-ms 50] [--clients 1,2,4,8,16]
        [--step-ms 50,150] [--seconds 10] [--repeats 3] [--out results/perf/DATE-MACHINE/batching]

Writes `requests.csv` (one row per measurement, written as it goes) and `requests.md` (the
medians and the command) into `--out`, beside benches/batching.py's full runs.
"""

import argparse
import base64
import http.client
import json
import os
import random
import statistics
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from batching import ROOT, machine, modes, record, serve

COLUMNS = ["sleep_ms", "mode", "clients", "repeat", "seconds", "requests", "requests_per_s", "calls", "mean_batch", "load_1m"]


def wire(x: np.ndarray, dtype: str) -> dict[str, Any]:
    x = np.ascontiguousarray(x, dtype=dtype)
    return {"dtype": np.dtype(dtype).name, "shape": list(x.shape), "data": base64.b64encode(x.tobytes()).decode("ascii")}


def body(seed: int) -> bytes:
    """A version-2 predict request of a policy step's size: a patch of scene in front of the camera."""
    rng = np.random.default_rng(seed)
    scene = np.concatenate(
        [rng.uniform(-0.2, 0.2, (2048, 2)), rng.uniform(0.7, 0.9, (2048, 1)), rng.uniform(0, 1, (2048, 3))], axis=1
    )
    query = np.concatenate([rng.uniform(-0.05, 0.05, (128, 2)), np.full((128, 1), 0.8)], axis=1)
    req = {"version": 2, "scene": wire(scene, "float32"), "query": wire(query, "float64")}
    req.update(instruction="open Safe", horizon=3, seed=seed)
    return json.dumps(req).encode()


def client(url: str, index: int, args: argparse.Namespace, until: float, answered: list[int], errors: list[str]) -> None:
    """One worker: its step, then its request, until `until`; counts the answers."""
    host, port = url.removeprefix("http://").split(":")
    conn = http.client.HTTPConnection(host, int(port), timeout=60)
    steps = random.Random(index)
    payload = body(index)
    low, high = (float(v) for v in args.step_ms.split(","))
    while time.monotonic() < until:
        time.sleep(steps.uniform(low, high) / 1000.0)
        conn.request("POST", "/v2/predict", payload, {"Content-Type": "application/json"})
        reply = conn.getresponse()
        reply.read()
        if reply.status != 200:
            errors.append(f"client {index}: the server answered {reply.status}")
            break
        answered[index] += 1
    conn.close()


def measure(args: argparse.Namespace, mode: str, clients: int, repeat: int) -> dict[str, Any]:
    log = args.out / "requests" / f"{mode}-clients{clients}-r{repeat}.calls"
    log.parent.mkdir(parents=True, exist_ok=True)
    log.unlink(missing_ok=True)
    load = os.getloadavg()[0]
    server, url = serve(args.sleep_ms, mode, args.window_ms, log)
    answered, errors = [0] * clients, []
    try:
        until = time.monotonic() + args.seconds
        threads = [threading.Thread(target=client, args=(url, i, args, until, answered, errors)) for i in range(clients)]
        started = time.monotonic()
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        seconds = time.monotonic() - started
    finally:
        server.terminate()
        server.wait()
    if errors:
        sys.exit("; ".join(errors))
    sizes = [int(n) for n in log.read_text().split()]
    row = dict(sleep_ms=args.sleep_ms, mode=mode, clients=clients, repeat=repeat, seconds=round(seconds, 3))
    row.update(requests=sum(answered), requests_per_s=round(sum(answered) / seconds, 3), calls=len(sizes))
    row.update(mean_batch=round(sum(sizes) / len(sizes), 3), load_1m=load)
    return row


def report(args: argparse.Namespace, rows: list[dict[str, Any]], command: str) -> None:
    groups = {}
    for r in rows:
        groups.setdefault((r["clients"], r["mode"]), []).append(r)
    med = {k: {c: statistics.median(r[c] for r in g) for c in ("requests_per_s", "mean_batch")} for k, g in groups.items()}
    loads = [r["load_1m"] for r in rows]
    lines = [
        "# Batched serving without the simulation: requests per second",
        "",
        f"`{command}`, {len(rows)} measurements of {args.seconds:g} s; medians over {args.repeats} repeats. Each client",
        f"sleeps {args.step_ms.replace(',', '-')} ms (its step) between requests; every model call costs {args.sleep_ms:g} ms.",
        f"Machine: {os.cpu_count()} cores; 1-minute load before the runs {min(loads):.1f}-{max(loads):.1f}.",
        "",
        "| clients | requests/s (one) | requests/s (batched) | batched / one | requests per call |",
        "|---|---|---|---|---|",
    ]
    for clients in sorted({k[0] for k in med}):
        one, bat = med.get((clients, "one")), med.get((clients, "batched"))
        if one and bat:
            ratio = bat["requests_per_s"] / one["requests_per_s"]
            cells = [f"{one['requests_per_s']:.1f}", f"{bat['requests_per_s']:.1f}", f"{ratio:.2f}", f"{bat['mean_batch']:.2f}"]
            lines.append(f"| {clients} | " + " | ".join(cells) + " |")
    (args.out / "requests.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sleep-ms", type=float, default=50.0, help="the model call's cost in ms")
    ap.add_argument("--clients", default="1,2,4,8,16", help="client counts, comma-separated")
    ap.add_argument("--step-ms", default="50,150", help="the range of a client's own step between its requests, ms")
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--window-ms", type=float, default=5.0, help="serve.py's --batch-window-ms for the batched runs")
    dated = f"{time.strftime('%Y-%m-%d', time.gmtime())}-{machine()}"
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "perf" / dated / "batching")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    clients = [int(c) for c in args.clients.split(",")]
    plan = [(r, c, m) for r in range(1, args.repeats + 1) for c in clients for m in modes(r)]
    rows = record(args.out / "requests.csv", COLUMNS, plan, lambda r, c, m: measure(args, m, c, r))
    report(args, rows, "python benches/batching_requests.py " + " ".join(sys.argv[1:]))


if __name__ == "__main__":
    main()
