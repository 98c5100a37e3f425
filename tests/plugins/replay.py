"""Test plugin: replays the flows a run recorded (`run.record_flows`), keyed by the exact query
points, so a plugin can return the oracle's own flow without reading simulator state."""

import json

import numpy as np


class Replay:
    needs_rgb = False

    def __init__(self, flows: str):
        self.table = {}
        with open(flows) as f:
            for line in f:
                s = json.loads(line)
                key = (s["instruction"], np.asarray(s["query"], dtype=np.float64).tobytes())
                self.table[key] = np.asarray(s["flow"], dtype=np.float64)

    def predict(
        self, scene: np.ndarray, query: np.ndarray, instruction: str, horizon: int, rng: np.random.Generator
    ) -> np.ndarray:
        key = (instruction, np.ascontiguousarray(query, dtype=np.float64).tobytes())
        if key not in self.table:
            raise KeyError(f"no recorded flow for these {len(query)} query points")
        return self.table[key]
