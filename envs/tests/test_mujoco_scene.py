"""envs/mujoco_scene.py: a scene composed from the world a worker keeps is the one a fresh world
gives, text for text, and the objects alone are the fragment without the robot."""

import sys
import unittest

from envs import mujoco_scene
from envs.tests.scenes import fragment


class Compose(unittest.TestCase):
    def test_the_kept_world_composes_the_fresh_world_s_scene_and_stays_as_it_was(self):
        once = mujoco_scene.compose(fragment())
        self.assertEqual(once, mujoco_scene.compose_fresh(fragment()))
        mujoco_scene.compose(fragment(distractor=True))
        self.assertEqual(mujoco_scene.compose(fragment()), once, "merging left the kept world as it was")

    def test_the_scene_holds_the_robot_and_the_objects_and_the_objects_alone_no_robot(self):
        scene, alone = mujoco_scene.compose(fragment()), mujoco_scene.objects_alone(fragment())
        for name in ('"door_hinge"', '"mug_g0"', '"view"'):
            self.assertIn(name, scene)
            self.assertIn(name, alone)
        self.assertIn('"gripper0_grip_site"', scene)
        self.assertNotIn("robot0_", alone)
        self.assertNotIn("gripper0_", alone)

    def test_the_robot_alone_is_the_panda_with_its_gripper(self):
        robot = mujoco_scene.robot_xml()
        self.assertIn('"robot0_joint7"', robot)
        self.assertIn('"gripper0_grip_site"', robot)
        self.assertNotIn('"door_hinge"', robot)


class QuietImport(unittest.TestCase):
    def test_the_stand_ins_for_robosuite_s_extras_are_gone_after_its_import(self):
        mujoco_scene.quiet_robosuite()
        for name in ("numba", "cv2"):
            self.assertNotIsInstance(sys.modules.get(name), mujoco_scene._Unused, name)

    def test_a_stand_in_passes_a_decorated_function_through(self):
        stub = mujoco_scene._Unused("numba")

        def f(x: int) -> int:
            return x + 1

        self.assertIs(stub.jit(f), f)
        self.assertIs(stub.jit(nopython=True)(f), f)
        with self.assertRaises(AttributeError):
            stub.__version__


if __name__ == "__main__":
    unittest.main()
