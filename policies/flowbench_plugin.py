"""flowbench's Python flow-model interface: loading a plugin class and calling it.

A plugin is any class with a ``predict`` method::

    class MyModel:
        needs_rgb = True            # optional; False lets the harness skip colour rendering
        wants = set()               # optional; any of {"camera", "rgbd", "pixels"} (below)

        def __init__(self, **kwargs):   # kwargs from the config's model map (``kwargs:``)
            ...

        def predict(self, scene, query, instruction, horizon, rng):
            '''
            scene        (N_s, 6) float32: X, Y, Z (metres) and R, G, B (0..1) of the scene cloud,
                         robot removed, in the camera's OpenCV optical frame (x right, y down,
                         z forward).
            query        (N_q, 3) float64: the query points near the gripper, same frame.
            instruction  str, the paper's wording, e.g. "open Safe".
            horizon      int T, the number of future steps (3 by default).
            rng          numpy.random.Generator, seeded per (trial, policy step): use it for
                         any sampling so results are reproducible.
            returns      (N_q, T+1, 3) positions, index 0 equal to ``query``; or (M, N_q, T+1, 3)
                         samples, from which the harness keeps one (``flow.sample_select``:
                         ``longest`` or ``mean``). Or pixels: (N_q, T+1, 2) or (M, N_q, T+1, 2),
                         (u, v) per point and step, index 0 equal to ``context["query_pixels"]``;
                         the harness lifts them to 3D (docs/models.md, "2D-track models").
            '''

A plugin that declares ``wants`` is called with one more keyword, ``context``, a dict holding
exactly what it declared (a plugin without ``wants`` is called as above, with five arguments):

    "camera"  intrinsics   (3, 3) float64 K: u = fx x / z + cx, v = fy y / z + cy, in pixels;
                           pixel (row r, column c) has its centre at (c + 0.5, r + 0.5), so
                           ``depth[int(v), int(u)]`` is the pixel a point projects into
              image_size   (width, height)
              camera_pose  (4, 4) float64: the camera's optical frame in the robot base frame
                           (base z up, the table top at z = 0)
              gravity      (3,) float64 unit vector: the direction of gravity, camera frame
    "rgbd"    depth        (H, W) float32 metres along z (depth noise included), 0 = no depth
              rgb          (H, W, 3) uint8, or None when ``needs_rgb`` is False
    "pixels"  query_pixels (N_q, 2) float64: the (u, v) of each query point

A served plugin (``policies/serve.py``, ``flowbench.evaluate``) may also define
``predict_batch(requests)``: the server then gathers the workers' pending requests (those that
arrive within ``batch_window_ms`` of the first, ``policies/batching.py``) into one call, for a
model that answers many at once for about the price of one (a GPU's). Each request is a
``Request`` with ``scene``, ``query``, ``instruction``, ``horizon``, ``rng`` and ``context``
(None without ``wants``), exactly ``predict``'s arguments, its ``rng`` seeded by that request
alone; it returns one answer per request, in order. Draw each request's numbers from its own
``rng`` and the results do not depend on how requests were batched.

flowbench constructs the class once per worker and calls ``predict`` once per policy step:
sealed in a child process of the worker (``--model python:path/to/file.py:MyModel`` or
``python:package.module:MyModel``; ``policies/sealed.py``), in the worker's own interpreter
through pyo3 (``flow.isolation: in_process``, for debugging), or behind ``policies/serve.py``
(``--model server:URL``). Every path goes through this module, so they hand the plugin the same
arrays and read its answer the same way. The harness then validates the answer (shape, NaN/Inf,
start equal to the query, at most 1 m per step); a bad answer or an exception ends that episode
as ``model_error``.
"""

from __future__ import annotations

import importlib
import importlib.util
import math
import os
import sys
import sysconfig
import traceback
from collections.abc import Sequence
from types import TracebackType
from typing import Any

import numpy as np

PROTOCOL = "flowbench-flow"
# Version 2 adds the camera, the image, the query pixels and 2D answers; a version-1 request
# (an older flowbench) is still served, as before, without them.
VERSION = 2
VERSIONS = (1, 2)
# The inputs a plugin may declare in ``wants``, in the order the harness lists them.
WANTS = ("camera", "rgbd", "pixels")
# The protocol's array types: little-endian, C order; numpy's own spellings of them
# (``arr.dtype.str``) are accepted too, as on the harness's side (harness/flow/wire.rs).
DTYPES = {"float32": "<f4", "float64": "<f8", "uint8": "|u1", "<f4": "<f4", "<f8": "<f8", "|u1": "|u1"}
ITEMSIZE = {"float32": 4, "float64": 8, "uint8": 1, "<f4": 4, "<f8": 8, "|u1": 1}
DTYPE_WORDS = '"float32" or "float64" (numpy\'s "<f4" or "<f8" also), little-endian'

# A plugin class's instance: any object with ``predict`` (above).
Plugin = Any


def load(target: str, class_name: str, kwargs: dict[str, Any] | None = None) -> Plugin:
    """Imports ``target`` (a ``.py`` file path, or a dotted module name) and returns
    ``class_name(**kwargs)``."""
    if target.endswith(".py") or os.sep in target:
        path = os.path.abspath(target)
        if not os.path.isfile(path):
            raise FileNotFoundError(f"no plugin file {path}")
        # The loader's rule (docs/models.md): a plugin file imports its neighbours.
        folder = os.path.dirname(path)
        if folder not in sys.path:
            sys.path.insert(0, folder)
        name = "flowbench_plugin_" + os.path.splitext(os.path.basename(path))[0]
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    else:
        # The loader's rule (docs/models.md): a module resolves against the current folder.
        if os.getcwd() not in sys.path:
            sys.path.insert(0, os.getcwd())
        module = importlib.import_module(target)
    cls = getattr(module, class_name, None)
    if cls is None:
        raise AttributeError(f"{target} has no class {class_name}")
    model = cls(**(kwargs or {}))
    if not callable(getattr(model, "predict", None)):
        raise TypeError(f"{class_name} has no predict(scene, query, instruction, horizon, rng) method")
    wants(model)  # an unknown name stops the run here, before any episode
    return model


def needs_rgb(model: Plugin) -> bool:
    return bool(getattr(model, "needs_rgb", True))


def wants(model: Plugin) -> list[str]:
    """The inputs the plugin declared (``wants``), as a list in ``WANTS`` order."""
    declared = getattr(model, "wants", ())
    if isinstance(declared, str) or not all(isinstance(w, str) for w in declared):
        raise TypeError(f"wants must be a set of names from {', '.join(WANTS)}; got {declared!r}")
    unknown = sorted(set(declared) - set(WANTS))
    if unknown:
        raise ValueError(f"wants names {', '.join(unknown)}, which is not an input; the inputs are {', '.join(WANTS)}")
    return [w for w in WANTS if w in declared]


def plugin_name(target: str, class_name: str) -> str:
    """The name a plugin reports in the handshake: ``file.py:Class`` or ``module:Class``."""
    return f"{os.path.basename(target)}:{class_name}"


def info(model: Plugin, name: str, version: int = VERSION, model_version: str | None = None) -> dict[str, Any]:
    """The protocol's handshake answer for a loaded plugin, in ``version``'s words. ``name`` (and
    ``model_version``, when given) is the model's name in flowbench's results: a served model is
    recorded as ``NAME`` or ``NAME@MODEL_VERSION``, never by its URL."""
    answer = {"protocol": PROTOCOL, "version": version, "model": name, "needs_rgb": needs_rgb(model)}
    if model_version is not None:
        answer["model_version"] = str(model_version)
    if version >= 2:
        answer["wants"] = wants(model)
    return answer


def check_version(request: dict[str, Any]) -> None:
    """Refuses a request of a protocol version this side does not speak."""
    if request.get("version") not in VERSIONS:
        raise ValueError(f"protocol version {request.get('version')} requested; this side speaks {', '.join(map(str, VERSIONS))}")


def array_from_buffer(dtype: str, shape: Sequence[int], buffer: bytes | bytearray) -> np.ndarray:
    """The array a protocol ARRAY describes, over ``buffer`` (no copy: a writable buffer gives a
    writable array). Checks the dtype and that the buffer holds exactly the shape."""
    if dtype not in DTYPES:
        raise ValueError(f"unsupported dtype {dtype!r}: the protocol's dtype is {DTYPE_WORDS}")
    shape = tuple(int(n) for n in shape)
    if any(n < 0 for n in shape):
        raise ValueError(f"negative extent in shape {shape}")
    if len(buffer) != math.prod(shape) * ITEMSIZE[dtype]:
        raise ValueError(f"{len(buffer)} bytes for a {dtype} array of shape {shape}")
    return np.frombuffer(buffer, dtype=DTYPES[dtype]).reshape(shape)


def flow_to_wire(flow: np.ndarray) -> np.ndarray:
    """A flow as the protocol sends it: C-contiguous little-endian float64."""
    return np.ascontiguousarray(flow, dtype=DTYPES["float64"])


def context(model: Plugin, camera: dict[str, Any] | None, arrays: dict[str, np.ndarray]) -> dict[str, Any]:
    """The ``context`` keyword for a plugin that declared ``wants``: exactly what it declared.
    ``camera`` is the request's camera (a dict, None from a version-1 client) and ``arrays`` its
    extra arrays (``depth``, ``rgb``, ``query_pixels``)."""
    ctx: dict[str, Any] = {}
    for want in wants(model):
        if want == "camera":
            if camera is None:
                raise ValueError(
                    "the plugin wants the camera, which this request does not carry (a version-1 client, or the offline score)"
                )
            ctx["intrinsics"] = np.array(camera["intrinsics"], dtype=np.float64)
            ctx["image_size"] = (int(camera["width"]), int(camera["height"]))
            ctx["camera_pose"] = np.array(camera["pose"], dtype=np.float64)
            ctx["gravity"] = np.array(camera["gravity"], dtype=np.float64)
        elif want == "rgbd":
            if "depth" not in arrays:
                raise ValueError("the plugin wants the depth image, which this request does not carry")
            ctx["depth"], ctx["rgb"] = arrays["depth"], arrays.get("rgb")
        elif "query_pixels" not in arrays:
            raise ValueError("the plugin wants the query pixels, which this request does not carry")
        else:
            ctx["query_pixels"] = arrays["query_pixels"]
    return ctx


class Request:
    """One policy step's call, as ``predict_batch`` gets it: ``predict``'s arguments by name, and
    ``context`` (None for a plugin without ``wants``)."""

    __slots__ = ("scene", "query", "instruction", "horizon", "rng", "context")

    def __init__(
        self,
        scene: np.ndarray,
        query: np.ndarray,
        instruction: str,
        horizon: int,
        rng: np.random.Generator,
        context: dict[str, Any] | None = None,
    ):
        self.scene, self.query, self.instruction, self.horizon = scene, query, instruction, horizon
        self.rng, self.context = rng, context


def request(
    model: Plugin,
    scene: np.ndarray,
    query: np.ndarray,
    instruction: str,
    horizon: int,
    seed: int,
    camera: dict[str, Any] | None = None,
    arrays: dict[str, np.ndarray] | None = None,
) -> Request:
    """The call for one request of the harness. Its ``rng`` is seeded by the request's own seed
    alone, so a request draws the same numbers whether it is answered alone or in a batch."""
    ctx = context(model, camera, arrays or {}) if wants(model) else None
    return Request(scene, query, instruction, horizon, np.random.default_rng(seed), ctx)


def answer_array(answer: Any, who: str = "predict") -> np.ndarray:
    """A plugin's answer as a C-contiguous float64 array of 3 or 4 dimensions, positions or
    pixels. The content is checked by the harness, not here."""
    out = np.ascontiguousarray(np.asarray(answer, dtype=np.float64))
    if out.ndim not in (3, 4) or out.shape[-1] not in (2, 3):
        raise ValueError(
            f"{who} returned an array of shape {out.shape}; expected (N_q, T+1, 3) or (M, N_q, T+1, 3), "
            "or pixels (N_q, T+1, 2) or (M, N_q, T+1, 2)"
        )
    return out


def call(model: Plugin, req: Request) -> np.ndarray:
    """``model.predict`` on one request (with ``context`` when the plugin declared ``wants``)."""
    args = (req.scene, req.query, req.instruction, req.horizon, req.rng)
    answer = model.predict(*args) if req.context is None else model.predict(*args, context=req.context)
    return answer_array(answer)


def predict(
    model: Plugin,
    scene: np.ndarray,
    query: np.ndarray,
    instruction: str,
    horizon: int,
    seed: int,
    camera: dict[str, Any] | None = None,
    arrays: dict[str, np.ndarray] | None = None,
) -> np.ndarray:
    """Calls the plugin on one request and returns its answer (``answer_array``)."""
    return call(model, request(model, scene, query, instruction, horizon, seed, camera, arrays))


def batched(model: Plugin) -> bool:
    """Whether the plugin answers many requests in one call (``predict_batch``)."""
    return callable(getattr(model, "predict_batch", None))


class BatchFailure(Exception):
    """A request's share of a ``predict_batch`` call that failed: its message is the reply's
    whole error (the plugin's own exception is described in it)."""


def plural(n: int, word: str) -> str:
    return f"{n} {word}" if n == 1 else f"{n} {word}s"


def predict_batch(model: Plugin, requests: Sequence[Request]) -> list[np.ndarray | BatchFailure]:
    """``model.predict_batch(requests)``: one outcome per request, in order, each an answer
    (``answer_array``) or a ``BatchFailure`` to raise in that request's thread. A call that raises
    or answers with the wrong count fails every request in it; a bad answer fails only its own."""
    n = len(requests)
    try:
        answers = model.predict_batch(list(requests))
    except Exception as e:  # the plugin's own failure: every request of the call shares it
        why = f"predict_batch raised {describe(e)}; the {plural(n, 'request')} of that call failed with it"
        return [BatchFailure(why) for _ in requests]
    try:
        answers = list(answers)
    except TypeError:
        why = f"predict_batch returned a {type(answers).__name__}, not a list of {plural(n, 'answer')}, one per request"
        return [BatchFailure(why) for _ in requests]
    if len(answers) != n:
        why = (
            f"predict_batch returned {plural(len(answers), 'answer')} for {plural(n, 'request')}; "
            "it must return one per request, in order"
        )
        return [BatchFailure(why) for _ in requests]
    outcomes: list[np.ndarray | BatchFailure] = []
    for i, answer in enumerate(answers):
        try:
            outcomes.append(answer_array(answer, f"predict_batch (its answer {i + 1} of {n})"))
        except (ValueError, TypeError) as e:
            outcomes.append(BatchFailure(describe(e)))
    return outcomes


# The harness's own Python files: a location in one of them says nothing to a plugin's author.
HARNESS_FILES = {
    os.path.join(os.path.dirname(os.path.abspath(__file__)), f)
    for f in ("flowbench_plugin.py", "sealed.py", "serve.py", "batching.py")
}


def user_frame(filename: str) -> bool:
    """Whether a traceback frame is the user's: not the harness's glue, not the import machinery
    (``<frozen importlib._bootstrap>``, the standard library's importlib)."""
    if filename.startswith("<"):
        return False
    path = os.path.abspath(filename)
    return path not in HARNESS_FILES and f"{os.sep}importlib{os.sep}" not in path


# Installed code (the standard library, site-packages): a plugin's author looks for their own line.
LIBRARY_DIRS = tuple(
    {os.path.abspath(p) + os.sep for k, p in sysconfig.get_paths().items() if k in ("stdlib", "platstdlib", "purelib", "platlib")}
)


def describe(exc: BaseException, tb: TracebackType | None = None) -> str:
    """One line for an exception: its type and message, and where in the user's code it was
    raised: the innermost frame of their own files, else of the libraries they called; none when
    the harness itself refused (no such class: its message says so). A syntax error is located
    in the file it is in."""
    if isinstance(exc, SyntaxError) and exc.filename:
        return f"{type(exc).__name__}: {exc.msg} (at {os.path.basename(exc.filename)}:{exc.lineno})"
    frames = [f for f in traceback.extract_tb(tb or exc.__traceback__) if user_frame(f.filename)]
    own = [f for f in frames if not os.path.abspath(f.filename).startswith(LIBRARY_DIRS)]
    at = (own or frames or [None])[-1]
    where = f" (at {os.path.basename(at.filename)}:{at.lineno} in {at.name})" if at else ""
    return f"{type(exc).__name__}: {exc}{where}"
