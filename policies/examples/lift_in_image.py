"""Example 2D-track plugin: every query point's pixel moves up the image, the way a point rising
`step_m` per step against gravity would appear.

A template for image-space models (ATM, Track2Act, Im2Flow2Act and the like): it declares the
inputs it wants, reads the camera from ``context`` and answers with pixels, (N_q, T+1, 2), which
the harness lifts to 3D (docs/models.md, "2D-track models"). A numpy-only heuristic with no
learning, right for picking things up and wrong for most else: a floor, not a model.

    flowbench run --model python:policies/examples/lift_in_image.py:LiftInImage
"""

from typing import Any

import numpy as np


class LiftInImage:
    needs_rgb = False  # no colour read: the harness can skip colour rendering
    # The camera (intrinsics, pose, gravity) and the query points' pixels. A model that reads
    # the image adds "rgbd": context["depth"] (H, W) float32 metres (0 = none), context["rgb"].
    wants = {"camera", "pixels"}

    def __init__(self, step_m: float = 0.03):
        self.step_m = float(step_m)

    def predict(
        self,
        scene: np.ndarray,
        query: np.ndarray,
        instruction: str,
        horizon: int,
        rng: np.random.Generator,
        context: dict[str, Any],
    ) -> np.ndarray:
        k = context["intrinsics"]
        up = -context["gravity"]  # camera frame, unit length
        start = context["query_pixels"]  # (N_q, 2): step 0 of every track

        def pixel(points: np.ndarray) -> np.ndarray:
            uvw = points @ k.T
            return uvw[:, :2] / uvw[:, 2:3]

        # Where each point would be in the image after rising k * step_m: the per-point pixel
        # direction of "up", from the point's own place in the image.
        tracks = [start] + [pixel(query + up * (self.step_m * s)) for s in range(1, horizon + 1)]
        return np.stack(tracks, axis=1)
