"""flowbench's learned baseline as an ordinary plugin: ``--model baseline`` (the committed full
weights) or ``baseline:PATH``. Numpy and scipy only; it sees only the model inputs.

    flowbench run --model python:models/scaleflow/plugin.py:ScaleFlow   # the same, by hand
"""

import os
import sys
from typing import Any

import numpy as np

# Kept: the harness loads this file by path, as any plugin file (harness/spec/model.rs), in whatever
# Python runs the plugin, and its own package is importable only from the folder above.
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from scaleflow import inputs, network, weights  # noqa: E402

DEFAULT_WEIGHTS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "weights", "full", "weights.npz")


class ScaleFlow:
    """Predicts ``samples`` flows per call (the harness keeps the longest, the paper's rule)."""

    def __init__(self, weights: str = DEFAULT_WEIGHTS, samples: int = 20):
        self.params, self.cfg, self.vocab, self.meta = weights_load(weights)
        self.samples = int(samples)
        if self.samples < 1:
            raise ValueError(f"samples must be >= 1, got {samples}")

    def predict(
        self, scene: np.ndarray, query: np.ndarray, instruction: str, horizon: int, rng: np.random.Generator
    ) -> np.ndarray:
        if horizon != self.cfg["horizon"]:
            raise ValueError(f"these weights predict {self.cfg['horizon']} steps; the harness asks for {horizon} (flow.horizon)")
        prepared = inputs.prepare(scene[:, :3], scene[:, 3:6], np.asarray(query), instruction, self.vocab, self.cfg)
        cloud, q, ids, mask, graph, centre = prepared
        z = rng.standard_normal((self.samples, self.cfg["latent"])).astype(np.float32)
        flows = network.sample(self.params, self.cfg, cloud, q, ids, mask, graph, z, np)
        out = flows.astype(np.float64) + centre
        out[:, :, 0] = query  # exactly the query, not its float32 round trip
        return out


def weights_load(path: str) -> tuple[dict[str, np.ndarray], dict[str, Any], list[str], dict[str, Any]]:
    if not os.path.isfile(path):
        raise FileNotFoundError(f"no ScaleFlow weights file {path}")
    return weights.load(path)
