#!/usr/bin/env python3
"""The reference flowbench model server: wraps any plugin class behind flowbench's flow protocol
(version 2, HTTP on loopback; version 1 still served), for models that need their own
environment or machine.

    python policies/serve.py --plugin policies/examples/toward_camera.py:TowardCamera --port 8765
    flowbench run --model server:http://127.0.0.1:8765

Endpoints (version 2; a client first asks /v2/info, and an older server's 404 there means
version 1):
    GET  /v2/info     {"protocol": "flowbench-flow", "version": 2, "model": NAME, "needs_rgb": BOOL,
                       "wants": [NAME, ...]}, and "model_version": STR when --model-version
                      gives one; flowbench records the model as NAME (NAME@VERSION), not its URL
    POST /v2/predict  {"version": 2, "scene": ARRAY, "query": ARRAY, "instruction": STR,
                       "horizon": T, "seed": INT, "camera": CAMERA, and as the model wants them
                       "depth": ARRAY, "rgb": ARRAY, "query_pixels": ARRAY}  ->  {"flow": ARRAY}
                      or a 4xx/5xx status with {"error": STR}
    GET  /v1/info, POST /v1/predict: version 1, the same without "wants", "camera" and the image
                      (an older flowbench); a plugin that wants them cannot be served there.
An ARRAY is {"dtype": "float32" | "float64" | "uint8", "shape": [...], "data": BASE64 of the
little-endian, C-order buffer}; numpy's spellings "<f4", "<f8", "|u1" (``arr.dtype.str``) are
accepted too. The scene is (N_s, 6) float32 XYZRGB and the query (N_q, 3) float64, in the
camera's OpenCV optical frame; CAMERA is {"intrinsics": 3x3, "width", "height", "pose": 4x4,
"gravity": [3]} in JSON numbers; the depth (H, W) float32, the rgb (H, W, 3) uint8, the
query_pixels (N_q, 2) float64. The flow is (N_q, T+1, 3) or (M, N_q, T+1, 3) float64 positions,
or (N_q, T+1, 2) or (M, N_q, T+1, 2) pixels (docs/models.md).

Only the standard library and numpy. Each worker's connection is answered in a thread of its
own; the plugin is called with one request at a time (it need not be thread-safe), or, when it
defines predict_batch, with the requests pending together (policies/batching.py:
`--batch-window-ms`, `--max-batch`, `--no-batch`). It binds to 127.0.0.1 unless told otherwise.
`--port 0` picks a free port; the first line printed names the address.
"""

from __future__ import annotations

import argparse
import base64
import json
import os
import sys
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # numpy comes with the plugin interface below
    import numpy as np

# Kept: flowbench.evaluate loads this file by path in the user's Python, where (unlike a script's)
# its folder is not on the path, and its neighbours must import from there.
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import batching  # noqa: E402
import flowbench_plugin  # noqa: E402


def decode(a: dict[str, Any]) -> np.ndarray:
    # A bytearray, so the plugin gets a writable array as on the other paths.
    return flowbench_plugin.array_from_buffer(a.get("dtype"), a["shape"], bytearray(base64.b64decode(a["data"])))


def encode(flow: np.ndarray) -> dict[str, Any]:
    x = flowbench_plugin.flow_to_wire(flow)
    return {"dtype": "float64", "shape": list(x.shape), "data": base64.b64encode(x.tobytes()).decode("ascii")}


# The endpoints' path prefix of each protocol version served.
VERSION_OF = {"/v1": 1, "/v2": 2}


def make_handler(
    model: flowbench_plugin.Plugin,
    name: str,
    model_version: str | None = None,
    calls: batching.Serial | batching.Batcher | None = None,
) -> type[BaseHTTPRequestHandler]:
    """The request handler serving ``model``, which ``calls`` calls (``batching.caller``; default
    one request at a time)."""
    calls = batching.Serial(model) if calls is None else calls

    class Handler(BaseHTTPRequestHandler):
        protocol_version = "HTTP/1.1"

        def reply(self, code: int, body: dict[str, Any]) -> None:
            data = json.dumps(body).encode()
            self.send_response(code)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(data)))
            self.end_headers()
            self.wfile.write(data)

        def log_message(self, fmt: str, *args: Any) -> None:
            pass

        def do_GET(self) -> None:
            version = VERSION_OF.get(self.path.removesuffix("/info"))
            if version is None or not self.path.endswith("/info"):
                return self.reply(404, {"error": f"no endpoint {self.path}; try /v2/info"})
            self.reply(200, flowbench_plugin.info(model, name, version, model_version))

        def do_POST(self) -> None:
            version = VERSION_OF.get(self.path.removesuffix("/predict"))
            if version is None or not self.path.endswith("/predict"):
                return self.reply(404, {"error": f"no endpoint {self.path}; try /v2/predict"})
            try:
                req = json.loads(self.rfile.read(int(self.headers.get("Content-Length", 0))))
                flowbench_plugin.check_version(req)
                if req["version"] != version:
                    raise ValueError(f"a version-{req['version']} request at /v{version}/predict")
                scene, query = decode(req["scene"]), decode(req["query"])
                extra = {k: decode(req[k]) for k in ("depth", "rgb", "query_pixels") if k in req}
            except (ValueError, KeyError, TypeError) as e:
                return self.reply(400, {"error": f"bad request: {flowbench_plugin.describe(e)}"})
            try:
                call = flowbench_plugin.request(
                    model, scene, query, req["instruction"], int(req["horizon"]), int(req["seed"]), req.get("camera"), extra
                )
                flow = calls.predict(call)
            except flowbench_plugin.BatchFailure as e:  # already in words, the plugin's exception in them
                return self.reply(500, {"error": str(e)})
            except Exception as e:  # the plugin's own failure, reported to the harness as model_error
                return self.reply(500, {"error": flowbench_plugin.describe(e)})
            self.reply(200, {"flow": encode(flow)})

    return Handler


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--plugin", required=True, help="PATH.py:Class or package.module:Class")
    ap.add_argument("--kwargs", default="{}", help="keyword arguments for the class, as JSON")
    ap.add_argument("--host", default="127.0.0.1", help="address to bind (default: loopback only)")
    ap.add_argument("--port", type=int, default=8765, help="port (0: any free port)")
    ap.add_argument("--name", help="the model's name in flowbench's results (default: FILE.py:Class of --plugin)")
    ap.add_argument("--model-version", help="the model's version, recorded with its name as NAME@VERSION")
    ap.add_argument(
        "--batch-window-ms",
        type=float,
        default=batching.WINDOW_MS,
        help="for a plugin with predict_batch: how long the first pending request waits for others "
        f"(default {batching.WINDOW_MS:g})",
    )
    ap.add_argument(
        "--max-batch", type=int, help="for a plugin with predict_batch: the most requests in one call (default: no limit)"
    )
    ap.add_argument(
        "--no-batch", action="store_true", help="call predict on one request at a time even if the plugin has predict_batch"
    )
    args = ap.parse_args()
    try:
        batching.check_options(args.batch_window_ms, args.max_batch, ("--batch-window-ms", "--max-batch"))
    except ValueError as e:
        ap.error(str(e))
    target, _, cls = args.plugin.rpartition(":")
    if not target:
        ap.error("--plugin must be PATH.py:Class or module:Class")
    model = flowbench_plugin.load(target, cls, json.loads(args.kwargs))
    name = args.name or flowbench_plugin.plugin_name(target, cls)
    calls = batching.caller(model, not args.no_batch, args.batch_window_ms, args.max_batch)
    server = ThreadingHTTPServer((args.host, args.port), make_handler(model, name, args.model_version, calls))
    print(f"serve.py: {calls.mode()}", file=sys.stderr, flush=True)
    protocol = f"{flowbench_plugin.PROTOCOL}/{flowbench_plugin.VERSION}"
    print(f"serving {protocol} on http://{args.host}:{server.server_address[1]}", flush=True)
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        pass


if __name__ == "__main__":
    main()
