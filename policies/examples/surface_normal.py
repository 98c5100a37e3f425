"""Example plugin: move the gripper's neighbourhood along the local surface normal.

The normal is the smallest principal axis of the scene points within `radius_m` of the query
points' centroid, turned to face the camera (the side the camera sees is the outside). Opening and
picking up move away from the surface; closing, pushing and putting down move into it. All query
points move together, `step_m` per step: a rigid translation the policy's Kabsch fit recovers.

    flowbench run --model python:policies/examples/surface_normal.py:SurfaceNormal
"""

import numpy as np

INTO_THE_SURFACE = ("close", "push", "putdown", "fold")


class SurfaceNormal:
    needs_rgb = False

    def __init__(self, step_m: float = 0.03, radius_m: float = 0.06):
        self.step_m = float(step_m)
        self.radius_m = float(radius_m)

    def normal(self, scene: np.ndarray, centre: np.ndarray) -> np.ndarray:
        xyz = scene[:, :3].astype(np.float64)
        near = xyz[np.linalg.norm(xyz - centre, axis=1) < self.radius_m]
        if len(near) < 3:
            return -centre / np.linalg.norm(centre)  # too few points: face the camera
        _, _, vt = np.linalg.svd(near - near.mean(axis=0), full_matrices=False)
        n = vt[-1]
        return n if np.dot(n, -centre) > 0 else -n

    def predict(
        self, scene: np.ndarray, query: np.ndarray, instruction: str, horizon: int, rng: np.random.Generator
    ) -> np.ndarray:
        centre = query.mean(axis=0)
        n = self.normal(scene, centre)
        if instruction.split()[0].lower() in INTO_THE_SURFACE:
            n = -n
        steps = np.arange(horizon + 1)[None, :, None] * self.step_m
        return query[:, None, :] + steps * n[None, None, :]
