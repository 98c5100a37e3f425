"""Test plugin with ``predict_batch`` (policies/batching.py): the surface-normal example's motion
plus noise drawn from each request's ``rng``, so an episode changes if a request gets another's
rng or another's answer. ``predict`` answers one request the same way, so a served run with and
without batching must give the same episodes. Each call appends a line to ``log`` (JSON: which
method, how many requests, their instructions). ``faults`` maps an instruction to what a call
holding it does: ``raise``, ``count`` (one answer too few) or ``shape`` (that request's answer
has the wrong shape)."""

from __future__ import annotations

import json
from typing import TYPE_CHECKING, Any

import numpy as np

# policies/examples is on PYTHONPATH: the tests serve this plugin so (tests/e2e/plugins.rs).
from surface_normal import SurfaceNormal

if TYPE_CHECKING:  # served by policies/serve.py, beside which the plugin interface is
    from flowbench_plugin import Request


class Jittered(SurfaceNormal):
    def __init__(self, log: str | None = None, faults: dict[str, str] | None = None, noise_m: float = 0.002):
        super().__init__()
        self.log, self.faults, self.noise_m = log, dict(faults or {}), float(noise_m)

    def one(self, scene: np.ndarray, query: np.ndarray, instruction: str, horizon: int, rng: np.random.Generator) -> np.ndarray:
        flow = super().predict(scene, query, instruction, horizon, rng)
        # One offset per step for every point (a rigid motion still), the start left on the query.
        noise = rng.normal(0.0, self.noise_m, size=(horizon, 3)).cumsum(axis=0)
        flow[:, 1:, :] += noise[None, :, :]
        return flow

    def record(self, method: str, instructions: list[str]) -> None:
        if self.log:
            with open(self.log, "a") as f:
                f.write(json.dumps({"method": method, "size": len(instructions), "instructions": instructions}) + "\n")

    def predict(
        self, scene: np.ndarray, query: np.ndarray, instruction: str, horizon: int, rng: np.random.Generator
    ) -> np.ndarray:
        self.record("predict", [instruction])
        return self.one(scene, query, instruction, horizon, rng)

    def predict_batch(self, requests: list[Request]) -> list[Any]:
        self.record("predict_batch", [r.instruction for r in requests])
        faults = {self.faults.get(r.instruction) for r in requests}
        if "raise" in faults:
            raise RuntimeError("out of GPU memory for this batch")
        answers = [self.one(r.scene, r.query, r.instruction, r.horizon, r.rng) for r in requests]
        for i, r in enumerate(requests):
            if self.faults.get(r.instruction) == "shape":
                answers[i] = answers[i][:, :, :1]
        return answers[:-1] if "count" in faults else answers
