"""flowbench.Observation on the arrays `flowbench observe` writes: the context a plugin may ask
for, and a model called as the harness calls it at that step (tests/e2e/observe.rs checks the
arrays against a real run's)."""

import unittest
from pathlib import Path

import numpy as np

import flowbench

ROOT = Path(__file__).resolve().parents[2]


def observed() -> dict:
    """The npz's arrays of a first call at a 4×3 image, two query points."""
    rng = np.random.default_rng(0)
    return {
        "task": np.array("safe-open"),
        "trial": np.array(0),
        "episode_seed": np.array(11),
        "step": np.array(1),
        "scene": rng.random((5, 6), dtype=np.float32),
        "query": np.array([[0.0, 0.0, 0.8], [0.01, 0.0, 0.8]]),
        "instruction": np.array("open Safe"),
        "horizon": np.array(3),
        "seed": np.array(42),
        "image_size": np.array([4, 3]),
        "intrinsics": np.eye(3),
        "camera_pose": np.eye(4),
        "gravity": np.array([0.0, 1.0, 0.0]),
        "depth": np.full((3, 4), 0.8, dtype=np.float32),
        "rgb": np.zeros((3, 4, 3), dtype=np.uint8),
        "query_pixels": np.array([[2.0, 1.5], [2.1, 1.5]]),
        "oracle_flow": np.zeros((2, 4, 3)),
    }


class Pixels:
    """Answers with its query pixels, still; sees no colour."""

    needs_rgb = False
    wants = {"pixels"}

    def __init__(self):
        self.calls = []

    def predict(self, scene, query, instruction, horizon, rng, context):
        self.calls.append((instruction, horizon, sorted(context), rng.random()))
        return np.repeat(context["query_pixels"][:, None, :], horizon + 1, axis=1)


class Observation(unittest.TestCase):
    def test_the_context_holds_every_input_a_plugin_may_want(self):
        obs = flowbench.Observation(observed(), "mujoco", True, ROOT)
        self.assertEqual(sorted(obs.context), sorted(k for keys in flowbench._observe.CONTEXT_KEYS.values() for k in keys))
        self.assertEqual(obs.context["image_size"], (4, 3))
        self.assertEqual((obs.task, obs.trial, obs.step, obs.instruction, obs.horizon), ("safe-open", 0, 1, "open Safe", 3))
        self.assertEqual(repr(obs), "Observation(safe-open #0 on mujoco, step 1: 5 scene points, 2 query points, 'open Safe')")

    def test_a_model_is_called_with_what_it_wants_and_the_step_s_rng(self):
        obs, model = flowbench.Observation(observed(), "mujoco", False, ROOT), Pixels()
        flow = obs.predict(model)
        self.assertEqual(flow.shape, (2, 4, 2))
        self.assertEqual(model.calls, [("open Safe", 3, ["query_pixels"], obs.rng().random())])
        self.assertEqual(obs.rng().random(), np.random.default_rng(42).random(), "a fresh rng of the call's seed")

    def test_a_model_that_reads_colour_otherwise_than_observed_is_refused(self):
        obs = flowbench.Observation(observed(), None, True, ROOT)
        with self.assertRaisesRegex(ValueError, r"observed with needs_rgb=True, and Pixels\.needs_rgb is False.*needs_rgb=False"):
            obs.predict(Pixels())


if __name__ == "__main__":
    unittest.main()
