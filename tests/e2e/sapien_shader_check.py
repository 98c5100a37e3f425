"""For tests/e2e/sapien_shader.rs: builds each SAPIEN scene given (builder inputs as JSON files),
lets it move for a few physics steps, and takes its observation three ways: without colour (the
project's shader, envs/sapien_observation_shader/), with colour (the camera with SAPIEN's default
shaders, made on that first request), and from a fresh default-shader camera at the same pose.
Depth and labels must agree to the bit across all three, and RGB between the last two. One line
per scene; exit 1 if any differs. The test puts the project root on PYTHONPATH, for ``envs``."""

import json
import sys

import numpy as np

from envs.sapien_scene import World, build, pictures


def default_shader_frame(world: World) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Depth, labels and RGB as SAPIEN's default shaders draw them, from a camera of its own."""
    camera = world.add_camera("reference", "default")
    world.scene.update_render()
    camera.take_picture()
    return pictures(camera, default_shaders=True, rgb=True)


def main(paths: list[str]) -> int:
    failed = not paths
    for path in paths:
        spec = json.load(open(path))
        world = build(spec)
        # Not the state the cameras were made in: the free objects settle.
        for _ in range(50):
            world.scene.step()
        depth, labels, none = world.render(False)
        depth_c, labels_c, rgb = world.render(True)
        ref = default_shader_frame(world)
        same = [
            none is None and all(np.array_equal(ref[0], d, equal_nan=True) for d in (depth, depth_c)),
            all(np.array_equal(ref[1], each) for each in (labels, labels_c)),
            np.array_equal(ref[2], rgb),
        ]
        drawn = float(np.isfinite(depth).mean())
        depth_same, labels_same, rgb_same = (str(s).lower() for s in same)
        print(f"{path}: depth {depth_same}, labels {labels_same}, rgb {rgb_same}, {drawn:.3f} of the pixels drawn")
        failed |= not all(same) or drawn < 0.5
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
