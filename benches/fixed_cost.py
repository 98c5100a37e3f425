"""Benchmark plugin for batched serving (benches/batching.py): a model whose every call costs the
same wall time however many requests it holds, as a GPU model's nearly does, and whose answers are
the surface-normal example's (deterministic, so batched and one-at-a-time runs are the same
episodes). ``predict`` answers one request, ``predict_batch`` many, each after sleeping ``ms``;
with ``log``, each call appends its number of requests as a line."""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np

# policies/examples is on PYTHONPATH: benches/batching.py serves this plugin so.
from surface_normal import SurfaceNormal

if TYPE_CHECKING:  # served by policies/serve.py, beside which the plugin interface is
    from flowbench_plugin import Request


class FixedCost(SurfaceNormal):
    def __init__(self, ms: float = 50.0, log: str | None = None):
        super().__init__()
        self.seconds, self.log = float(ms) / 1000.0, log

    def record(self, n: int) -> None:
        if self.log:
            with open(self.log, "a") as f:
                f.write(f"{n}\n")

    def predict(
        self, scene: np.ndarray, query: np.ndarray, instruction: str, horizon: int, rng: np.random.Generator
    ) -> np.ndarray:
        time.sleep(self.seconds)
        self.record(1)
        return super().predict(scene, query, instruction, horizon, rng)

    def predict_batch(self, requests: list[Request]) -> list[np.ndarray]:
        time.sleep(self.seconds)
        self.record(len(requests))
        return [super(FixedCost, self).predict(r.scene, r.query, r.instruction, r.horizon, r.rng) for r in requests]
