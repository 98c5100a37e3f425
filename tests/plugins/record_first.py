"""Test plugin: wants every input and writes what its first `predict` is handed to the npz `out`
(each argument, the `context` keys, and the first draws of its `rng`), then answers with still
tracks. The test compares the file with what `flowbench.observe` returns for the same episode."""

import os

import numpy as np


class RecordFirst:
    wants = {"camera", "rgbd", "pixels"}

    def __init__(self, out):
        self.out = out

    def predict(self, scene, query, instruction, horizon, rng, context):
        if not os.path.exists(self.out):
            arrays = {k: np.asarray(v) for k, v in context.items()}
            part = self.out + ".part.npz"
            np.savez(part, scene=scene, query=query, instruction=instruction, horizon=horizon, rng_draws=rng.random(4), **arrays)
            os.rename(part, self.out)
        return np.repeat(query[:, None, :], horizon + 1, axis=1)
