"""Example plugin: every query point moves straight towards the camera, `step_m` per step.

A numpy-only heuristic with no learning: it "pulls" whatever is near the gripper towards the
viewer, which is roughly right for opening drawers and doors that face the robot, and wrong for
most else. Use it as a template and as a floor for real models.

    flowbench run --model python:policies/examples/toward_camera.py:TowardCamera
"""

import numpy as np


class TowardCamera:
    needs_rgb = False  # geometry only: the harness can skip colour rendering

    def __init__(self, step_m: float = 0.03):
        self.step_m = float(step_m)

    def predict(
        self, scene: np.ndarray, query: np.ndarray, instruction: str, horizon: int, rng: np.random.Generator
    ) -> np.ndarray:
        # The camera is the origin of the optical frame, so "towards the camera" is -query.
        direction = -query / np.linalg.norm(query, axis=1, keepdims=True)
        steps = np.arange(horizon + 1)[None, :, None] * self.step_m
        return query[:, None, :] + steps * direction[:, None, :]
