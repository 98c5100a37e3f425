#!/usr/bin/env python3
"""A sealed plugin: one flow-model plugin in its own process, a child of its flowbench worker
(started by the worker, never by hand). The plugin sees only what the protocol hands it; the
simulator lives in the worker's interpreter, out of reach. Only the standard library, numpy and
the plugin are imported here, never an engine. It runs in flowbench's venv, or in the user's own
Python (``flow.sealed_python``), which needs numpy and nothing of flowbench's: the worker runs
this file as a script, so ``flowbench_plugin.py`` beside it is on the path.

The worker and this process speak flowbench's flow protocol (version 2, the messages of
``policies/serve.py``) over this process's stdin and stdout, one message at a time:

    worker -> child   {"type": "load", "version": 2, "target": PATH_OR_MODULE, "class": NAME,
                       "kwargs": {...}}
    child -> worker   {"type": "info", "protocol": "flowbench-flow", "version": 2, "model": NAME,
                       "needs_rgb": BOOL, "wants": [NAME, ...]}  or  {"type": "error", "error": STR}
    worker -> child   {"type": "predict", "version": 2, "instruction": STR, "horizon": T,
                       "seed": INT, "camera": CAMERA} + arrays scene (N_s, 6) float32, query
                       (N_q, 3) float64, and as the plugin wants them depth (H, W) float32,
                       rgb (H, W, 3) uint8, query_pixels (N_q, 2) float64
    child -> worker   {"type": "flow"} + array flow (N_q, T+1, 3|2) or (M, N_q, T+1, 3|2)
                       float64, or {"type": "error", "error": STR}

CAMERA is ``{"intrinsics": 3x3, "width", "height", "pose": 4x4, "gravity": [3]}`` in JSON numbers
(docs/models.md, "Inputs").

Each message is a 4-byte little-endian length, a JSON header of that many bytes, and
then the raw bytes of the arrays the header lists under "arrays" (``[{"name", "dtype",
"shape"}]``, little-endian, C order), back to back: the arrays cross the pipe once, as bytes.
The process ends when the worker closes its stdin.
"""

from __future__ import annotations

import json
import math
import os
import signal
import struct
import sys
from collections.abc import Sequence
from io import BufferedReader, BufferedWriter
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # numpy is imported with the plugin interface, once the protocol is up (main)
    import numpy as np

# Kept: a plugin named as a module (`python:policies.examples.x:Class`) imports from the project
# root, as on the in-process path, in a Python that may not have the project (flow.sealed_python).
sys.path.append(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
# The plugin interface, imported once the protocol is up (``main``): a Python without numpy is
# told so in a reply, which the run reports in one line, not in a traceback before the first one.
flowbench_plugin = None

# Limits that keep a garbled length from allocating the machine's memory.
MAX_HEADER = 1 << 20
MAX_ARRAY = 1 << 30


def protocol_streams() -> tuple[BufferedReader, BufferedWriter]:
    """Private copies of stdin and stdout for the protocol; fd 0 becomes /dev/null and fd 1 the
    stderr, so nothing the plugin reads or prints (Python or C) touches the protocol."""
    rx = os.fdopen(os.dup(0), "rb")
    tx = os.fdopen(os.dup(1), "wb")
    null = os.open(os.devnull, os.O_RDONLY)
    os.dup2(null, 0)
    os.close(null)
    os.dup2(2, 1)
    sys.stdin = open(os.devnull)
    sys.stdout = sys.stderr
    return rx, tx


def read_exactly(rx: BufferedReader, n: int) -> bytearray | None:
    """n bytes into a fresh bytearray (writable, so numpy views of it are too); None at a clean
    end of stream before the first byte."""
    buf = bytearray(n)
    view, got = memoryview(buf), 0
    while got < n:
        k = rx.readinto(view[got:])
        if not k:
            if got == 0:
                return None
            raise EOFError(f"the stream ended {got} bytes into a {n}-byte block")
        got += k
    return buf


def read_message(rx: BufferedReader) -> tuple[dict[str, Any], dict[str, np.ndarray]] | tuple[None, None]:
    """(header, {name: array}), or (None, None) when the worker has closed the stream."""
    raw = read_exactly(rx, 4)
    if raw is None:
        return None, None
    (size,) = struct.unpack("<I", raw)
    if size > MAX_HEADER:
        raise ValueError(f"a header of {size} bytes (at most {MAX_HEADER})")
    text = read_exactly(rx, size)
    if text is None:
        raise EOFError("the stream ended before the header")
    header = json.loads(text)
    arrays = {}
    for a in header.get("arrays", []):
        if a["dtype"] not in flowbench_plugin.DTYPES:
            raise ValueError(f"unsupported dtype {a['dtype']!r}")
        nbytes = math.prod(int(n) for n in a["shape"]) * flowbench_plugin.ITEMSIZE[a["dtype"]]
        if not 0 <= nbytes <= MAX_ARRAY:
            raise ValueError(f"an array of {nbytes} bytes (at most {MAX_ARRAY})")
        buf = read_exactly(rx, nbytes)
        if buf is None:
            raise EOFError(f"the stream ended before array {a['name']}")
        arrays[a["name"]] = flowbench_plugin.array_from_buffer(a["dtype"], a["shape"], buf)
    return header, arrays


def write_message(tx: BufferedWriter, header: dict[str, Any], arrays: Sequence[tuple[str, np.ndarray]] = ()) -> None:
    """Writes one message; `arrays` are (name, C-contiguous little-endian float64 array)."""
    header = dict(header, arrays=[{"name": n, "dtype": "float64", "shape": list(x.shape)} for n, x in arrays])
    head = json.dumps(header).encode()
    tx.write(struct.pack("<I", len(head)))
    tx.write(head)
    for _, x in arrays:
        tx.write(memoryview(x).cast("B"))
    tx.flush()


def serve(rx: BufferedReader, tx: BufferedWriter, model: Any) -> None:
    """Answers predict requests until the worker closes the stream."""
    while True:
        header, arrays = read_message(rx)
        if header is None:
            return
        try:
            flowbench_plugin.check_version(header)
            if header.get("type") != "predict":
                raise ValueError(f"a {header.get('type')!r} message where a predict request belongs")
            flow = flowbench_plugin.predict(
                model,
                arrays.pop("scene"),
                arrays.pop("query"),
                header["instruction"],
                int(header["horizon"]),
                int(header["seed"]),
                header.get("camera"),
                arrays,
            )
        except Exception as e:  # the plugin's own failure: model_error for that episode
            write_message(tx, {"type": "error", "error": flowbench_plugin.describe(e)})
            continue
        write_message(tx, {"type": "flow"}, [("flow", flowbench_plugin.flow_to_wire(flow))])


def main() -> None:
    # Ctrl-C reaches the whole process group: the worker ends, and with it this process
    # (PR_SET_PDEATHSIG), without a KeyboardInterrupt trace per worker in the log.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    rx, tx = protocol_streams()
    header, _ = read_message(rx)
    if header is None:
        return
    global flowbench_plugin
    try:
        import flowbench_plugin
    except ImportError as e:
        error = (
            f"flowbench's plugin interface cannot be imported ({type(e).__name__}: {e}): "
            "it needs numpy in the plugin's Python (pip install numpy)"
        )
        write_message(tx, {"type": "error", "error": error})
        return
    try:
        flowbench_plugin.check_version(header)
        target, cls = header["target"], header["class"]
        model = flowbench_plugin.load(target, cls, header.get("kwargs") or {})
        reply = dict(flowbench_plugin.info(model, flowbench_plugin.plugin_name(target, cls)), type="info")
    except Exception as e:  # a plugin that cannot load stops the run, with this message
        write_message(tx, {"type": "error", "error": flowbench_plugin.describe(e)})
        return
    write_message(tx, reply)
    serve(rx, tx, model)


if __name__ == "__main__":
    main()
