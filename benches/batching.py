#!/usr/bin/env python3
"""Batched serving's benchmark: `flowbench run --model server:URL --jobs N` against
`policies/serve.py` serving benches/fixed_cost.py (every call costs `--sleep-ms` of wall time,
however many requests it holds), with batching (`predict_batch`, the default window) and without
(`--no-batch`: `predict`, one request at a time), at each worker count, repeated; the modes and
worker counts interleaved, so the machine's load drifts over all of them alike.

    .venv/bin/python benches/batching.py [--sleep-ms 50,400] [--jobs 1,2,4,8] [--repeats 3]
        [--tasks a,b] [--trials 2] [--window-ms 5] [--out results/perf/DATE-MACHINE/batching]

Writes into `--out`: `batching.csv` (one row per run, written as it goes), `batching.md` (the
medians and the command) and the runs under `runs/`. Every run's episodes are compared with the
first run's at the same worker count: batching must not change them (the script fails if it does).
"""

import argparse
import csv
import json
import os
import statistics
import subprocess
import sys
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
PLUGIN = "benches/fixed_cost.py:FixedCost"
COLUMNS = ["sleep_ms", "mode", "jobs", "repeat", "wall_s", "episodes"]
COLUMNS += ["predictions", "predictions_per_s", "calls", "mean_batch", "load_1m"]
# The fields of an episode that may differ between two runs of the same predictions.
TIMINGS = ("wall_time_s", "model_latency_ms", "stage_wall_ms", "model")


def machine() -> str:
    """The machine's name, as `flowbench perf` names its folder (harness/perf/host.rs)."""
    try:
        return Path("/etc/hostname").read_text().strip() or "unknown"
    except OSError:
        return "unknown"


def serve(sleep_ms: float, mode: str, window_ms: float, log: Path) -> tuple[subprocess.Popen[str], str]:
    """serve.py on a free port in the given mode; returns (process, URL)."""
    flags = ["--no-batch"] if mode == "one" else ["--batch-window-ms", str(window_ms)]
    kwargs = json.dumps({"ms": sleep_ms, "log": str(log)})
    cmd = [str(ROOT / ".venv/bin/python"), "policies/serve.py", "--plugin", PLUGIN, "--kwargs", kwargs, "--port", "0", *flags]
    # The plugin builds on the surface-normal example, imported from the examples' folder.
    path = [str(ROOT / "policies" / "examples"), *filter(None, [os.environ.get("PYTHONPATH")])]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(path))
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    line = proc.stdout.readline()
    if not line.startswith("serving "):
        proc.kill()
        sys.exit(f"serve.py did not start: {line!r}")
    return proc, line.split()[-1]


def episodes(run_dir: Path) -> list[dict[str, Any]]:
    rows = [json.loads(line) for line in (run_dir / "episodes.jsonl").read_text().splitlines()]
    return sorted(({k: v for k, v in r.items() if k not in TIMINGS} for r in rows), key=lambda r: (r["task"], r["trial"]))


def one_run(
    args: argparse.Namespace, binary: str, sleep_ms: float, mode: str, jobs: int, repeat: int
) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """One `flowbench run` against a fresh server; its row and its episodes."""
    run_dir = args.out / "runs" / f"sleep{sleep_ms:g}-{mode}-jobs{jobs}-r{repeat}"
    log = run_dir.with_suffix(".calls")
    run_dir.parent.mkdir(parents=True, exist_ok=True)
    log.unlink(missing_ok=True)
    load = os.getloadavg()[0]
    server, url = serve(sleep_ms, mode, args.window_ms, log)
    cmd = [binary, "run", "--model", f"server:{url}", "--backend", "mujoco", "--tasks", args.tasks]
    cmd += ["--trials", str(args.trials), "--jobs", str(jobs), "--out", str(run_dir)]
    started = time.monotonic()
    try:
        done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    finally:
        server.terminate()
        server.wait()
    wall = time.monotonic() - started
    if done.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed:\n{done.stderr}")
    eps = episodes(run_dir)
    sizes = [int(n) for n in log.read_text().split()]
    predictions = sum(e["predictions"] for e in eps)
    row = dict(sleep_ms=sleep_ms, mode=mode, jobs=jobs, repeat=repeat, wall_s=round(wall, 3), episodes=len(eps))
    row.update(predictions=predictions, predictions_per_s=round(predictions / wall, 3), calls=len(sizes))
    row.update(mean_batch=round(sum(sizes) / len(sizes), 3), load_1m=load)
    return row, eps


def modes(repeat: int) -> tuple[str, str]:
    """The two modes, the first alternating from repeat to repeat, so neither always follows the
    other."""
    return ("one", "batched") if repeat % 2 else ("batched", "one")


def record(
    path: Path, columns: list[str], plan: Iterable[tuple[Any, ...]], measure: Callable[..., dict[str, Any]]
) -> list[dict[str, Any]]:
    """``measure(*point)`` for each point of ``plan``, each row written to the CSV at ``path`` as
    it comes (a stopped benchmark keeps what it measured); returns the rows."""
    rows = []
    with open(path, "w", newline="") as f:
        out = csv.DictWriter(f, columns)
        out.writeheader()
        for point in plan:
            rows.append(measure(*point))
            out.writerow(rows[-1])
            f.flush()
            print(rows[-1], flush=True)
    return rows


def medians(rows: list[dict[str, Any]]) -> dict[tuple[float, int, str], dict[str, float]]:
    """(sleep_ms, jobs, mode) -> the medians of wall_s, predictions_per_s and mean_batch."""
    groups = {}
    for r in rows:
        groups.setdefault((r["sleep_ms"], r["jobs"], r["mode"]), []).append(r)
    columns = ("wall_s", "predictions_per_s", "mean_batch")
    return {k: {c: statistics.median(float(r[c]) for r in g) for c in columns} for k, g in groups.items()}


def report(args: argparse.Namespace, rows: list[dict[str, Any]], command: str) -> None:
    med = medians(rows)
    loads = [r["load_1m"] for r in rows]
    lines = [
        "# Batched serving: throughput with and without predict_batch",
        "",
        f"`{command}`, {len(rows)} runs; medians over {args.repeats} repeats. `one`: `serve.py --no-batch`;",
        f"`batched`: `predict_batch`, window {args.window_ms:g} ms. Every run's episodes equal the others' at its worker count.",
        f"Machine: {os.cpu_count()} cores; 1-minute load before the runs {min(loads):.1f}-{max(loads):.1f}.",
        "",
        "| model call | jobs | wall s (one) | wall s (batched) | predictions/s (one) | predictions/s (batched) | batched / one "
        "| requests per call |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for sleep_ms, jobs in sorted({(k[0], k[1]) for k in med}):
        one, bat = med.get((sleep_ms, jobs, "one")), med.get((sleep_ms, jobs, "batched"))
        if one and bat:
            ratio = bat["predictions_per_s"] / one["predictions_per_s"]
            lines.append(
                f"| {sleep_ms:g} ms | {jobs} | {one['wall_s']:.1f} | {bat['wall_s']:.1f} | {one['predictions_per_s']:.2f} | "
                f"{bat['predictions_per_s']:.2f} | {ratio:.2f} | {bat['mean_batch']:.2f} |"
            )
    (args.out / "batching.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sleep-ms", default="50,400", help="the model call's cost in ms, comma-separated")
    ap.add_argument("--jobs", default="1,2,4,8", help="worker counts, comma-separated")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--tasks", default="drawer-close,box-open,safe-open,laptop-close")
    ap.add_argument("--trials", type=int, default=2)
    ap.add_argument("--window-ms", type=float, default=5.0, help="serve.py's --batch-window-ms for the batched runs")
    dated = f"{time.strftime('%Y-%m-%d', time.gmtime())}-{machine()}"
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "perf" / dated / "batching")
    args = ap.parse_args()
    binary = os.environ.get("FLOWBENCH_BIN", str(ROOT / "target/release/flowbench"))
    args.out.mkdir(parents=True, exist_ok=True)
    first = {}

    def measure(repeat: int, sleep_ms: float, jobs: int, mode: str) -> dict[str, Any]:
        row, eps = one_run(args, binary, sleep_ms, mode, jobs, repeat)
        if first.setdefault(jobs, eps) != eps:
            sys.exit(f"{mode} at --jobs {jobs} (sleep {sleep_ms:g} ms, repeat {repeat}) gave other episodes")
        return row

    sleeps, jobs = [float(s) for s in args.sleep_ms.split(",")], [int(j) for j in args.jobs.split(",")]
    plan = [(r, s, j, m) for r in range(1, args.repeats + 1) for s in sleeps for j in jobs for m in modes(r)]
    rows = record(args.out / "batching.csv", COLUMNS, plan, measure)
    report(args, rows, "python benches/batching.py " + " ".join(sys.argv[1:]))


if __name__ == "__main__":
    main()
