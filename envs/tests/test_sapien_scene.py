"""envs/sapien_scene.py's parts that need no SAPIEN: the robot's body tree from the MuJoCo model,
the rotations, MuJoCo's contact filtering as collision bits; and envs/sapien_task.py's index maps
between Pinocchio's coordinates and SAPIEN's joints."""

import types
import unittest

import numpy as np

from envs import sapien_scene, sapien_task

ARM = [f"robot0_joint{i}" for i in range(1, 8)]
FINGERS = ["gripper0_finger_joint1", "gripper0_finger_joint2"]


def matrix(q: list[float]) -> np.ndarray:
    """The rotation of a unit quaternion (w, x, y, z)."""
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def body(name: str, jointed: bool, *children: dict) -> dict:
    joint = {"name": name + "_joint", "kind": "hinge"} if jointed else None
    return {"name": name, "joint": joint, "children": list(children)}


class Rotations(unittest.TestCase):
    def test_the_joint_frame_takes_x_to_the_axis(self):
        for axis in ([0, 0, 1], [0, 1, 0], [1, 0, 0], [-1, 0, 0], [1, 2, -2]):
            q = sapien_scene._quat_x_to(axis)
            np.testing.assert_allclose(np.linalg.norm(q), 1.0, atol=1e-12)
            np.testing.assert_allclose(matrix(q) @ [1, 0, 0], np.array(axis) / np.linalg.norm(axis), atol=1e-12)

    def test_the_product_is_the_rotations_composed(self):
        a, b = sapien_scene._quat_x_to([1, 2, 3]), sapien_scene._X_TO_Z
        np.testing.assert_allclose(matrix(sapien_scene._quat_mul(a, b)), matrix(a) @ matrix(b), atol=1e-12)
        np.testing.assert_allclose(matrix(b) @ [1, 0, 0], [0, 0, 1], atol=1e-12)


class CollisionBits(unittest.TestCase):
    def test_welded_bodies_share_a_bit_and_a_jointed_group_one_with_its_parent_group(self):
        # base (fixed) - a (hinge) - b (welded to a) - c (hinge on b)
        root = body("base", False, body("a", True, body("b", False, body("c", True))))
        weld, parent_of = sapien_scene._weld_groups(root, world_welded=True)
        self.assertEqual(weld, {"base": "world", "a": "a", "b": "a", "c": "c"})
        self.assertEqual(parent_of, {"a": "world", "c": "a"})
        bits = sapien_scene._ignore_bits(root, world_welded=True)
        self.assertEqual(bits["base"], 0, "nothing is filtered against the world")
        self.assertEqual(bits["a"], bits["b"])
        self.assertTrue(bits["a"] & bits["c"], "a jointed child does not collide with its parent's group")
        self.assertNotEqual(bits["a"], bits["c"])


class RobotTree(unittest.TestCase):
    def test_the_panda_s_tree_has_its_joints_actuators_tcp_and_the_physics_step(self):
        tree = sapien_scene.robot_tree()
        self.assertEqual(tree["root"]["name"], "robot0_base")
        names = sapien_scene._names(tree["root"])
        self.assertEqual(len(names), len(set(names)))
        self.assertEqual(sorted(tree["actuators"]), sorted(ARM + FINGERS))
        self.assertTrue(all(tree["actuators"][j]["kp"] == 0.0 for j in ARM), "the arm is torque-driven")
        self.assertTrue(all(tree["actuators"][j]["kp"] > 0.0 for j in FINGERS), "the fingers are position servos")
        self.assertEqual(tree["tcp"]["body"], "gripper0_eef")
        self.assertEqual(tree["timestep"], 0.002)

    def test_a_flat_mesh_has_a_unit_normal_per_corner(self):
        verts, faces, normals, uvs = sapien_scene._flat_mesh(0)
        self.assertEqual(len(verts), 3 * len(faces))
        self.assertEqual(normals.shape, verts.shape)
        np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-5)
        self.assertEqual(uvs.shape, (len(verts), 2))


class PinocchioModel(unittest.TestCase):
    def test_the_index_maps_follow_sapien_s_joint_order(self):
        # SAPIEN's active joints carry the MJCF's names, in SAPIEN's own order: here reversed.
        world = types.SimpleNamespace(robot_joint_names=list(reversed(ARM + FINGERS)))
        model, data, tcp, from_sapien, arm = sapien_task.model_for(world)
        self.assertEqual([model.names[j] for j in range(1, model.njoints)], ARM + FINGERS)
        self.assertEqual(from_sapien, list(range(8, -1, -1)))
        self.assertEqual(arm, list(range(7)))
        self.assertEqual(model.frames[tcp].name, sapien_task.TCP_FRAME)


if __name__ == "__main__":
    unittest.main()
