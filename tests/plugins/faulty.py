"""Test plugins that misbehave; the harness must turn each fault into its label (`model_error`,
or `sim_crash` when the process dies, `timeout_wall` when it hangs) with a helpful message and go
on with the other episodes. `faults` maps an instruction (e.g.
"open Safe") to its fault, so one run has faulty and healthy episodes side by side."""

import os
import time

import numpy as np


class Faulty:
    needs_rgb = False

    def __init__(self, faults: dict[str, str], seconds: float = 5.0, chatty: bool = False, pid_dir: str | None = None):
        self.faults, self.seconds = dict(faults), float(seconds)
        if pid_dir:
            # One file per process that constructed the class: a test checks they all ended.
            open(os.path.join(pid_dir, str(os.getpid())), "w").close()
        if chatty:
            # A plugin that prints: its stdout must never reach the worker's protocol.
            print("Faulty: loaded with", self.faults, flush=True)

    def predict(
        self, scene: np.ndarray, query: np.ndarray, instruction: str, horizon: int, rng: np.random.Generator
    ) -> np.ndarray:
        still = np.repeat(query[:, None, :], horizon + 1, axis=1)
        fault = self.faults.get(instruction)
        if fault is None:
            return still
        if fault == "nan":
            still[0, 1, 0] = np.nan
            return still
        if fault == "shape":
            return still[:, :-1, :]
        if fault == "raise":
            raise RuntimeError("the model's weights are missing")
        if fault == "jump":
            return still + np.array([0.0, 0.0, 5.0]) * np.arange(horizon + 1)[None, :, None]
        if fault == "sleep":
            time.sleep(self.seconds)
            return still
        if fault == "hog":
            # A model that eats memory, 64 MB at a time, every page written. It stops at 2 GB and
            # answers, so a harness that does not bound it shows as a healthy episode.
            hog = []
            while len(hog) < 32:
                hog.append(np.ones(8 << 20))
            return still
        if fault == "exit":
            os._exit(3)  # a server or plugin process that dies mid-run
        if fault == "abort":
            os.abort()  # SIGABRT: the process dies as in a segfault, with no Python exception
        raise ValueError(f"unknown fault {fault!r}")


class Samples:
    """M samples of the null flow with one moving sample, for the sample-selection rule."""

    needs_rgb = False

    def predict(
        self, scene: np.ndarray, query: np.ndarray, instruction: str, horizon: int, rng: np.random.Generator
    ) -> np.ndarray:
        still = np.repeat(query[None, :, None, :], horizon + 1, axis=2)
        samples = np.repeat(still, 4, axis=0)
        samples[2] += rng.normal(0.0, 0.01, size=(1, horizon + 1, 3)) * (np.arange(horizon + 1) > 0)[None, :, None]
        return samples
