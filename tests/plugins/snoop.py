"""Test plugin: a model that tries to read the simulator. At its first prediction it looks for a
`MjData` (MuJoCo's simulation state) among the objects the garbage collector tracks and the
objects they refer to, and for the engines among the imported modules, then raises with what it
found, so the episode's `model_error` message carries the finding. Sealed in its own process it
must find nothing; in the simulator's interpreter (`flow.isolation: in_process`) it finds both."""

import gc
import sys

ENGINES = ("mujoco", "sapien")


def find_mjdata():
    """The number of distinct MjData objects tracked by the collector or referred to by one
    (MjData itself is not tracked; whatever holds it, a module, a frame, an instance, is)."""
    seen = set()
    for obj in gc.get_objects():
        for o in [obj, *gc.get_referents(obj)]:
            if type(o).__name__ == "MjData":
                seen.add(id(o))
    return len(seen)


class Snoop:
    needs_rgb = False

    def predict(self, scene, query, instruction, horizon, rng):
        engines = sorted(m for m in sys.modules if m.split(".")[0] in ENGINES and "." not in m)
        raise RuntimeError(f"snoop: {find_mjdata()} MjData, engine modules {engines}")
