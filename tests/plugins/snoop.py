"""Test plugin: a model that tries to read the simulator. At its `at_call`-th prediction (still
flows before it) it walks everything the garbage collector can reach, looking for a `MjData`
(MuJoCo's simulation state) and any other MuJoCo object, and looks for the engines among the
imported modules; then it raises with what it found, so the episode's `model_error` message
carries the finding. Sealed in its own process it must find nothing; in the simulator's
interpreter (`flow.isolation: in_process`) it finds the engine, and under robosuite's OSC
controller (`osc-robosuite`), whose robosuite wrapper holds the engine's `MjData`, the state itself."""

import gc
import sys
from collections.abc import Iterable
from typing import Any

import numpy as np

ENGINES = ("mujoco", "sapien")


def reachable() -> Iterable[Any]:
    """Every object reachable from those the collector tracks (MjData itself is not tracked;
    whatever holds it, a module, an instance, a frame, is)."""
    stack, seen = gc.get_objects(), {}
    while stack:
        o = stack.pop()
        if id(o) not in seen:
            seen[id(o)] = o
            stack.extend(gc.get_referents(o))
    return seen.values()


class Snoop:
    needs_rgb = False

    def __init__(self, at_call: int = 2):
        self.at_call, self.calls = int(at_call), 0

    def predict(
        self, scene: np.ndarray, query: np.ndarray, instruction: str, horizon: int, rng: np.random.Generator
    ) -> np.ndarray:
        self.calls += 1
        if self.calls < self.at_call:
            return np.repeat(query[:, None, :], horizon + 1, axis=1)
        found = list(reachable())
        mjdata = sum(type(o).__name__ == "MjData" for o in found)
        mujoco = sum(str(type(o).__dict__.get("__module__", "")).split(".")[0] in ENGINES for o in found)
        engines = sorted(m for m in sys.modules if m in ENGINES)
        raise RuntimeError(f"snoop: {mjdata} MjData, {mujoco} engine objects, engine modules {engines}")
