"""``observe``: what a model is handed at an episode's first model call, and the oracle's flow for
it, to debug a model on the real inputs before a run.

The flowbench binary runs the episode up to that call (``flowbench observe``, the episode's own
code path) and writes the call's arrays to an npz, which this module reads.
"""

from __future__ import annotations

import os
import subprocess
import tempfile
from collections.abc import Mapping
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from ._run import find_binary, install_paths, run_flags, serve_module


class ObserveError(RuntimeError):
    """The flowbench binary could not observe the episode (a bad task, flag or config, or an
    episode that ended before its first model call)."""


# The ``context`` keys a plugin gets for each of its ``wants`` (policies/flowbench_plugin.py).
CONTEXT_KEYS = {
    "camera": ("intrinsics", "image_size", "camera_pose", "gravity"),
    "rgbd": ("depth", "rgb"),
    "pixels": ("query_pixels",),
}


class Observation:
    """One episode's first model call.

    scene (N_s, 6) float32, query (N_q, 3) float64, instruction, horizon and seed are
    ``predict``'s arguments (``rng()`` is the ``rng`` it gets); ``context`` holds every input a
    plugin may ask for in ``wants`` (a plugin gets the keys it declared); ``oracle_flow``
    (N_q, T+1, 3) is the oracle's flow for the query points, the reference of the run's ADE/FDE.
    ``step`` is the policy step of the call (1 unless steps without query points came first).
    """

    def __init__(self, arrays: Mapping[str, np.ndarray], backend: str | None, needs_rgb: bool, root: str):
        self.task = str(arrays["task"])
        self.trial = int(arrays["trial"])
        self.episode_seed = int(arrays["episode_seed"])
        self.step = int(arrays["step"])
        self.backend = backend
        self.needs_rgb = needs_rgb
        self.scene = arrays["scene"]
        self.query = arrays["query"]
        self.instruction = str(arrays["instruction"])
        self.horizon = int(arrays["horizon"])
        self.seed = int(arrays["seed"])
        width, height = (int(n) for n in arrays["image_size"])
        self.camera = {
            "intrinsics": arrays["intrinsics"],
            "width": width,
            "height": height,
            "pose": arrays["camera_pose"],
            "gravity": arrays["gravity"],
        }
        self.arrays = {k: arrays[k] for k in ("depth", "rgb", "query_pixels") if k in arrays}
        self.oracle_flow = arrays["oracle_flow"]
        self._root = root
        everything = type("Everything", (), {"wants": set(CONTEXT_KEYS)})()
        self.context = self._glue().context(everything, self.camera, self.arrays)

    def _glue(self) -> ModuleType:
        """The project's plugin glue (policies/flowbench_plugin.py), which every model path calls
        a plugin through."""
        return serve_module(self._root).flowbench_plugin

    def rng(self) -> np.random.Generator:
        """A fresh copy of the ``rng`` the model is handed for this call."""
        return np.random.default_rng(self.seed)

    def predict(self, model: Any) -> np.ndarray:
        """Calls ``model.predict`` as the harness would at this step (with ``context`` holding
        what its ``wants`` declares) and returns its answer as a float64 array, unchecked."""
        glue = self._glue()
        if glue.needs_rgb(model) != self.needs_rgb:
            raise ValueError(
                f"observed with needs_rgb={self.needs_rgb}, and {type(model).__name__}.needs_rgb is {glue.needs_rgb(model)}: "
                f"observe(..., needs_rgb={glue.needs_rgb(model)}) shows what it is handed"
            )
        return glue.predict(model, self.scene, self.query, self.instruction, self.horizon, self.seed, self.camera, self.arrays)

    def __repr__(self) -> str:
        return (
            f"Observation({self.task} #{self.trial} on {self.backend or 'the default backend'}, step {self.step}: "
            f"{len(self.scene)} scene points, {len(self.query)} query points, {self.instruction!r})"
        )


def observe(
    task: str,
    trial: int = 0,
    backend: str | None = None,
    *,
    seed: int | None = None,
    config: str | os.PathLike[str] | None = None,
    sets: Mapping[str, Any] | None = None,
    needs_rgb: bool = True,
) -> Observation:
    """What a model is handed at trial ``trial`` of ``task``'s first model call, and the oracle's
    flow for it, as an :class:`Observation`.

    backend, seed (the base seed, run.seed), config and sets are ``evaluate``'s; the same values
    give the episode ``evaluate`` would run. needs_rgb: as the model's attribute (False: no colour
    render, the cloud's RGB as a model without it sees it, and ``context["rgb"]`` None).
    """
    binary = find_binary()
    root = install_paths(binary)["root"]
    with tempfile.TemporaryDirectory(prefix="flowbench-observe-") as tmp:
        out = Path(tmp) / "observed.npz"
        args = [binary, "observe", "--task", task, "--trial", str(trial), "--out", str(out)]
        args += run_flags(None, None, backend, seed, None, config, sets)
        if not needs_rgb:
            args.append("--no-rgb")
        done = subprocess.run(args, capture_output=True, text=True)
        if done.returncode != 0:
            errors = (line for line in reversed(done.stderr.splitlines()) if line.startswith("error:"))
            said = next(errors, f"exit status {done.returncode}")
            raise ObserveError(f"flowbench observe failed ({said})")
        with np.load(out) as npz:
            arrays = {k: npz[k] for k in npz.files}
    return Observation(arrays, backend, needs_rgb, root)
