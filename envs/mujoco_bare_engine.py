"""The bare engine for `flowbench perf` (its engine floor): what MuJoCo itself costs for the physics steps and the
observation renders an episode ran, with none of the harness around it.

Why Python here: the floor is the bare engine as any MuJoCo user drives it, a Python loop over
the bindings, in the same embedded interpreter the episode used. Every loop works on a copy, so
it changes nothing the episode recorded.

Two physics floors: `replay` steps each of the episode's chunks again from the state the chunk
started in (`mark`), so it meets the contacts the episode met (a held mug, a door in the hand);
`physics` steps the episode's last state instead, the floor's first definition, kept beside it
(a scene at rest after a release costs less than the episode did before it).
"""

from __future__ import annotations

import copy
import time
from types import ModuleType
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # the harness hands over its own mujoco module and objects
    from mujoco import MjData, MjModel, MjrContext, MjrRect, MjvCamera, MjvOption, MjvScene

    # The observation's render state (harness/sim/mujoco/render.rs): context, scene, options,
    # camera, viewport, and the RGB and depth buffers read back into.
    View = tuple[MjrContext, MjvScene, MjvOption, MjvCamera, MjrRect, np.ndarray, np.ndarray]

# Steps run from each fresh copy of a state: with the controls held as they are, the arm stays
# close to where the episode had it (in its grasp, its contacts as they were) over 0.2 s. The
# harness marks its chunks at most this long for `replay` (harness/perf/bare_engine.rs).
CHUNK = 100


def mark(mujoco: ModuleType, m: MjModel, d: MjData) -> np.ndarray:
    """The state the next steps start from: everything `mj_step` reads (MuJoCo's integration
    state: time, positions, velocities, controls, the solver's warm start, mocap poses)."""
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    state = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, state, spec)
    return state


def replay(mujoco: ModuleType, m: MjModel, d: MjData, marks: list[tuple[np.ndarray, int]]) -> tuple[float, int]:
    """Seconds for the marked chunks' `mj_step` calls, each chunk's steps from its own marked state
    with its controls held (setting the state is not timed), and the solver's iterations over
    them. `d` lends its sizes to one scratch copy and is left as it is."""
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    run = copy.copy(d)  # MjData's copy is a deep copy
    total, iterations = 0.0, 0
    for state, steps in marks:
        mujoco.mj_setState(m, run, state, spec)
        seconds, n = _timed_steps(mujoco, m, run, steps)
        total, iterations = total + seconds, iterations + n
    return total, iterations


def physics(mujoco: ModuleType, m: MjModel, d: MjData, steps: int) -> tuple[float, int]:
    """Seconds for `steps` calls of `mj_step`, in chunks of `CHUNK` from copies of `d` (the copies
    are not timed), and the solver's iterations over them, counted as the harness's step loop
    counts them (`solver_iterations`)."""
    total, iterations, left = 0.0, 0, steps
    while left > 0:
        n = min(CHUNK, left)
        seconds, counted = _timed_steps(mujoco, m, copy.copy(d), n)  # MjData's copy is a deep copy
        total, iterations, left = total + seconds, iterations + counted, left - n
    return total, iterations


def _timed_steps(mujoco: ModuleType, m: MjModel, d: MjData, steps: int) -> tuple[float, int]:
    """Seconds for `steps` calls of `mj_step` on `d`, and the solver's iterations over them."""
    total, iterations = 0.0, 0
    for _ in range(steps):
        # Each step timed alone, so that counting its iterations stays outside the timing.
        started = time.perf_counter()
        mujoco.mj_step(m, d)
        total += time.perf_counter() - started
        iterations += solver_iterations(d)
    return total, iterations


def solver_iterations(d: MjData) -> int:
    """The step's solver iterations: its slowest island's, none without constraints (MuJoCo keeps
    one count per island and leaves those past `nisland` stale)."""
    if d.nefc == 0:
        return 0
    return int(d.solver_niter[: max(d.nisland, 1)].max())


def render(mujoco: ModuleType, m: MjModel, d: MjData, view: View, frames: int) -> list[float]:
    """Per-frame seconds of `frames` renders of the observation's pass (the scene update, the
    segmentation render that also fills the depth buffer, the read-back), as the harness draws
    it but without turning the pixels into depth and labels."""
    con, scn, opt, cam, rect, rgb, depth = view
    rnd = mujoco.mjtRndFlag
    scn.flags[rnd.mjRND_SEGMENT] = True
    scn.flags[rnd.mjRND_IDCOLOR] = True
    times = []
    try:
        for _ in range(frames):
            started = time.perf_counter()
            mujoco.mjv_updateScene(m, d, opt, None, cam, mujoco.mjtCatBit.mjCAT_ALL.value, scn)
            mujoco.mjr_render(rect, scn, con)
            mujoco.mjr_readPixels(rgb, depth, rect, con)
            times.append(time.perf_counter() - started)
    finally:
        scn.flags[rnd.mjRND_SEGMENT] = False
        scn.flags[rnd.mjRND_IDCOLOR] = False
    return times
