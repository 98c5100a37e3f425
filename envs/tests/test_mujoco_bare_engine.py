"""envs/mujoco_bare_engine.py and envs/doctor.py's engine-free checks: the floor's physics loops count
the solver's iterations as the harness does, the replay steps from the marked states, and both
leave the episode's state as it was."""

import unittest

import mujoco

from envs import doctor, mujoco_bare_engine


class BareEngine(unittest.TestCase):
    def setUp(self):
        self.m = mujoco.MjModel.from_xml_string(doctor.MJCF)
        self.d = mujoco.MjData(self.m)

    def test_a_state_without_constraints_has_no_solver_iterations(self):
        mujoco.mj_forward(self.m, self.d)
        self.assertEqual(self.d.nefc, 0)
        self.assertEqual(mujoco_bare_engine.solver_iterations(self.d), 0)

    def test_the_floor_times_its_steps_from_copies_and_counts_the_box_s_contacts(self):
        # The box starts 0.1 m above the plane and lands within the steps.
        before = (self.d.time, self.d.qpos.copy())
        seconds, iterations = mujoco_bare_engine.physics(mujoco, self.m, self.d, 2 * mujoco_bare_engine.CHUNK + 10)
        self.assertGreater(seconds, 0.0)
        self.assertGreater(iterations, 0)
        self.assertEqual((self.d.time, self.d.qpos.tolist()), (before[0], before[1].tolist()), "the state as it was")

    def test_the_replay_steps_each_chunk_from_its_marked_state(self):
        # Without controls, stepping from the marks again is the run itself: the box falls and
        # lands in the second chunk, with the same solver iterations step for step.
        marks, iterations = [], 0
        for steps in (60, 40):
            marks.append((mujoco_bare_engine.mark(mujoco, self.m, self.d), steps))
            for _ in range(steps):
                mujoco.mj_step(self.m, self.d)
                iterations += mujoco_bare_engine.solver_iterations(self.d)
        after = (self.d.time, self.d.qpos.tolist())
        seconds, replayed = mujoco_bare_engine.replay(mujoco, self.m, self.d, marks)
        self.assertGreater(seconds, 0.0)
        self.assertGreater(iterations, 0, "the box never landed")
        self.assertEqual(replayed, iterations)
        self.assertEqual((self.d.time, self.d.qpos.tolist()), after, "the state as it was")
        # From the last state alone the box lies still: its floor meets the contacts at once.
        _, from_last = mujoco_bare_engine.physics(mujoco, self.m, self.d, 100)
        self.assertNotEqual(from_last, replayed)


class Doctor(unittest.TestCase):
    def test_the_checks_without_a_renderer_name_their_versions(self):
        self.assertEqual(doctor.numpy_check().split()[0], "numpy")
        self.assertTrue(doctor.mujoco_check().startswith(f"mujoco {mujoco.__version__}: stepped"))
        self.assertTrue(doctor.pinocchio_check().startswith("pinocchio "))


if __name__ == "__main__":
    unittest.main()
