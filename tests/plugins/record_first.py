"""Test plugin: wants every input and writes what its first `predict` is handed to the npz `out`
(each argument, the `context` keys, and the first draws of its `rng`), then answers with still
tracks. The test compares the file with what `flowbench.observe` returns for the same episode."""

import os
from typing import Any

import numpy as np


class RecordFirst:
    wants = {"camera", "rgbd", "pixels"}

    def __init__(self, out: str):
        self.out = out

    def predict(
        self,
        scene: np.ndarray,
        query: np.ndarray,
        instruction: str,
        horizon: int,
        rng: np.random.Generator,
        context: dict[str, Any],
    ) -> np.ndarray:
        if not os.path.exists(self.out):
            arrays = {k: np.asarray(v) for k, v in context.items()}
            part = self.out + ".part.npz"
            np.savez(part, scene=scene, query=query, instruction=instruction, horizon=horizon, rng_draws=rng.random(4), **arrays)
            os.rename(part, self.out)
        return np.repeat(query[:, None, :], horizon + 1, axis=1)
