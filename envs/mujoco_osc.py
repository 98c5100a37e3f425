"""robosuite's own operational-space controller (``OSC_POSE``) on the MuJoCo model that flowbench
composes: set up the way robosuite's robot sets up its arm controller
(``robots/robot.py::_load_arm_controllers``) and stepped the way ``FixedBaseRobot.control`` steps
it, once per physics step.

Why Python here: the controller is a robosuite object that reads the simulator through robosuite's
own ``MjSim`` wrapper; building it takes a dozen robosuite calls that are simplest where they live.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from envs.mujoco_scene import quiet_robosuite

if TYPE_CHECKING:  # the engine's own objects, and robosuite's controllers (imported by `make`)
    import mujoco
    from robosuite.controllers.parts.arm.osc import OperationalSpaceController

ARM_JOINTS = [f"robot0_joint{i}" for i in range(1, 8)]
ARM_MOTORS = [f"robot0_torq_j{i}" for i in range(1, 8)]
# The gripper's important_sites["grip_site"]: the controlled frame, and flowbench's TCP.
REF_SITE = "gripper0_grip_site"
PART = "right"
PREFIX = "robot0_"
# The arm's base site (``{naming_prefix}{part_name}_center``): the origin of the controller's frame.
BASE_SITE = f"{PREFIX}{PART}_center"


def make(model: mujoco.MjModel, data: mujoco.MjData) -> OperationalSpaceController:
    """robosuite's OperationalSpaceController with its default OSC_POSE gains (kp 150, damping
    ratio 1), taking absolute goals (position, axis-angle) in the world frame. Its MjSim wraps
    ``model`` and reads ``data``, the engine's own MjData: the mass matrix, the site Jacobians, the
    joint state and the bias forces it uses are those of the state the engine steps."""
    quiet_robosuite()
    from robosuite.controllers.parts.controller_factory import controller_factory, load_part_controller_config
    from robosuite.utils.binding_utils import MjSim

    sim = MjSim(model)
    # MjSim makes an MjData of its own; point its wrapper at the engine's instead.
    sim.data._data = data
    joints = [sim.model.joint_name2id(j) for j in ARM_JOINTS]
    motors = [sim.model.actuator_name2id(a) for a in ARM_MOTORS]
    cfg = load_part_controller_config(default_controller="OSC_POSE")
    cfg.update(
        sim=sim,
        robot_name="Panda",
        ref_name=REF_SITE,
        part_name=PART,
        naming_prefix=PREFIX,
        ndim=len(joints),
        lite_physics=True,
        # flowbench's Ruckig reference is a pose at every physics step, not a per-policy-step delta,
        # and a world pose, as the engine's TCP is read (the world is the robot base frame).
        input_type="absolute",
        input_ref_frame="world",
        joint_indexes={
            "joints": joints,
            "qpos": [sim.model.get_joint_qpos_addr(j) for j in ARM_JOINTS],
            "qvel": [sim.model.get_joint_qvel_addr(j) for j in ARM_JOINTS],
        },
        actuator_range=(model.actuator_ctrlrange[motors, 0].copy(), model.actuator_ctrlrange[motors, 1].copy()),
    )
    controller = controller_factory(PART, cfg["type"], cfg)
    update_origin(controller)
    controller.reset_goal()
    return controller


def update_origin(controller: OperationalSpaceController) -> None:
    """The controller's frame from the arm's base site, as robosuite's composite controller does
    before every control call."""
    d, sid = controller.sim.data, controller.sim.model.site_name2id(BASE_SITE)
    controller.update_origin(np.array(d.site_xpos[sid]), np.array(d.site_xmat[sid].reshape(3, 3)))


def torques(controller: OperationalSpaceController, goal: np.ndarray) -> np.ndarray:
    """One control call, after mj_step1: the goal ``[x, y, z, rx, ry, rz]`` (world, axis-angle),
    then the torques, gravity and bias compensation (``qfrc_bias``) included."""
    update_origin(controller)
    controller.set_goal(goal)
    return controller.run_controller()
