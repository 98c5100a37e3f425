"""The Pinocchio model from which the SAPIEN backend reads the arm's Jacobian and mass matrix for
the native operational-space controller (harness/sim/sapien/task.rs makes the calls each step).

Why Pinocchio and not SAPIEN: SAPIEN 3.0.3's PhysX articulation exposes neither its mass matrix
nor its Jacobians (only `compute_passive_force`), and its `create_pinocchio_model` exports a URDF,
which has no joint armature: on robosuite's Panda, whose armature is most of the wrist's inertia,
that model's diagonal is 2-5 times too small. Pinocchio built from the very MJCF the scene's Panda
comes from has the armature (Pinocchio 4.1 reads it, and `crba` adds it), which PhysX adds to the
joints' inertia the same way: one step from rest under the torque M·a accelerates the arm by a, to
the joints' dry friction (tests/e2e/osc.rs).
"""

from __future__ import annotations

import functools
import os
import tempfile
from typing import TYPE_CHECKING

from envs.mujoco_scene import robot_xml

if TYPE_CHECKING:  # Pinocchio and SAPIEN are imported when the first SAPIEN scene asks
    import pinocchio

    from envs.sapien_scene import World

# The TCP in Pinocchio: the gripper0_eef body, where robosuite's grip_site sits (its origin,
# unrotated); harness/control/kinematics.rs says why not the site itself.
TCP_FRAME = "gripper0_eef"
ARM_JOINTS = [f"robot0_joint{i}" for i in range(1, 8)]


@functools.lru_cache(maxsize=1)
def _model() -> pinocchio.Model:
    """Pinocchio's model of the robot-only MJCF, built once per process (the parser reads files)."""
    import pinocchio

    fd, path = tempfile.mkstemp(suffix=".xml", prefix="flowbench_sapien_robot_")
    try:
        with os.fdopen(fd, "w") as f:
            f.write(robot_xml())
        return pinocchio.buildModelFromMJCF(path)
    finally:
        os.remove(path)


def model_for(world: World) -> tuple[pinocchio.Model, pinocchio.Data, int, list[int], list[int]]:
    """The model, a data of its own for this world, the TCP frame's id, and two index maps:
    for each of Pinocchio's coordinates the robot articulation's DoF it is (SAPIEN's active joints
    carry the MJCF's names), and the arm joints' columns in Pinocchio's velocity vector."""
    model = _model()
    sapien_names = list(world.robot_joint_names)
    pin_names = [model.names[j] for j in range(1, model.njoints)]
    # Every Panda joint has one coordinate, so q and v indices agree.
    from_sapien = [sapien_names.index(n) for n in pin_names]
    arm = [int(model.idx_vs[model.getJointId(n)]) for n in ARM_JOINTS]
    return model, model.createData(), int(model.getFrameId(TCP_FRAME)), from_sapien, arm
