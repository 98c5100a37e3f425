"""Benchmark plugin for batched serving (benches/batching.py): a model whose every call costs the
same wall time however many requests it holds, as a GPU model's nearly does, and whose answers are
the surface-normal example's (deterministic, so batched and one-at-a-time runs are the same
episodes). ``predict`` answers one request, ``predict_batch`` many, each after sleeping ``ms``;
with ``log``, each call appends its number of requests as a line."""

import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "policies", "examples"))
from surface_normal import SurfaceNormal  # noqa: E402


class FixedCost(SurfaceNormal):
    def __init__(self, ms=50.0, log=None):
        super().__init__()
        self.seconds, self.log = float(ms) / 1000.0, log

    def record(self, n):
        if self.log:
            with open(self.log, "a") as f:
                f.write(f"{n}\n")

    def predict(self, scene, query, instruction, horizon, rng):
        time.sleep(self.seconds)
        self.record(1)
        return super().predict(scene, query, instruction, horizon, rng)

    def predict_batch(self, requests):
        time.sleep(self.seconds)
        self.record(len(requests))
        return [super(FixedCost, self).predict(r.scene, r.query, r.instruction, r.horizon, r.rng) for r in requests]
