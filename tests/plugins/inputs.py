"""Test plugin: wants every input, checks what arrives in `context` against what the test put
in the request (`expect`), and raises naming the first thing that differs; it answers with its
query pixels, still, as a 2D model would."""

from typing import Any

import numpy as np


class Inputs:
    wants = {"camera", "rgbd", "pixels"}

    def __init__(self, expect: dict[str, Any]):
        self.expect = expect

    def predict(
        self,
        scene: np.ndarray,
        query: np.ndarray,
        instruction: str,
        horizon: int,
        rng: np.random.Generator,
        context: dict[str, Any],
    ) -> np.ndarray:
        e = self.expect
        assert sorted(context) == sorted(e["keys"]), f"context keys {sorted(context)}"
        k = context["intrinsics"]
        assert context["image_size"] == tuple(e["image_size"]), f"image_size {context['image_size']}"
        assert np.allclose(context["gravity"], e["gravity"]), f"gravity {context['gravity']}"
        assert np.allclose(context["camera_pose"], e["camera_pose"]), f"camera_pose {context['camera_pose']}"
        depth, rgb = context["depth"], context["rgb"]
        w, h = context["image_size"]
        assert depth.shape == (h, w) and depth.dtype == np.float32, f"depth {depth.shape} {depth.dtype}"
        r, c, z = e["depth_at"]
        assert depth[r, c] == np.float32(z), f"depth[{r}, {c}] = {depth[r, c]}"
        if e["rgb_at"] is None:
            assert rgb is None, "an rgb image without needs_rgb"
        else:
            r, c, colour = e["rgb_at"]
            assert rgb.shape == (h, w, 3) and rgb.dtype == np.uint8, f"rgb {rgb.shape} {rgb.dtype}"
            assert list(rgb[r, c]) == colour, f"rgb[{r}, {c}] = {rgb[r, c]}"
        px = context["query_pixels"]
        uvw = query @ k.T
        assert np.allclose(px, uvw[:, :2] / uvw[:, 2:3]), "the query pixels are not the query's projection"
        return np.repeat(px[:, None, :], horizon + 1, axis=1)
