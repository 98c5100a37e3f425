"""The baseline's numpy side: no training framework needed (``make test`` runs these with the
project venv)."""

import os
import tempfile
import unittest

import numpy as np

from scaleflow import geometry, network, weights
from scaleflow.train import clips

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(HERE)))
SAMPLE_SHARD = os.path.join(ROOT, "results", "datasets", "reference", "test-shard-00000.npz")
FULL_WEIGHTS = os.path.join(ROOT, "models", "scaleflow", "weights", "full", "weights.npz")
REFERENCE_OUTPUT = os.path.join(HERE, "reference_output.npz")


def trajectories(rng, n=40, t=3):
    steps = rng.normal(0, 0.02, (n, t, 3))
    steps[:5] = 0.0  # still points
    start = rng.normal(0, 0.2, (n, 1, 3))
    return np.concatenate([start, start + np.cumsum(steps, axis=1)], axis=1)


class TotalLengthNormalisation(unittest.TestCase):
    def test_scale_and_unit_steps_rebuild_the_trajectory(self):
        traj = trajectories(np.random.default_rng(1))
        unit, scale = network.total_length_normalised(traj, np)
        np.testing.assert_allclose(network.positions(traj[:, 0], unit, scale, np), traj, atol=1e-9)
        moving = scale > 1e-5  # a still point's scale is the 1 µm-per-step floor
        lengths = np.linalg.norm(unit.reshape(-1, 3, 3), axis=-1).sum(axis=1)
        np.testing.assert_allclose(lengths[moving], 1.0, atol=1e-6)
        self.assertTrue(np.all(unit[~moving] == 0.0))


class Rebalance(unittest.TestCase):
    def test_a_rare_scale_is_drawn_about_as_often_as_the_common_one(self):
        lengths = np.concatenate([np.zeros(90), np.full(10, 0.1)])
        pool = clips.rebalance(lengths, np.random.default_rng(0))
        still, moving = np.sum(lengths[pool] == 0.0), np.sum(lengths[pool] > 0.0)
        self.assertEqual(still, 90)  # the largest cluster keeps its size
        # softmax of the fractions (0.9, 0.1): the rare cluster goes to 90 · e^(0.1 - 0.9) = 40.
        self.assertEqual(moving, 40)

    def test_kmeans_separates_clear_groups(self):
        values = np.array([0.0, 0.0, 0.01, 0.5, 0.52, 1.0, 1.01, 2.0])
        labels = clips.kmeans_1d(values, 4)
        self.assertEqual(len(set(labels[:3])), 1)
        self.assertEqual(len(set(labels)), 4)


class FarthestPoints(unittest.TestCase):
    def test_matches_the_definition(self):
        pts = np.random.default_rng(2).normal(size=(2, 300, 3)).astype(np.float32)
        got = geometry.farthest_points(pts, 20)
        for b in range(2):
            chosen = [0]
            for _ in range(19):
                d = np.min(((pts[b][:, None] - pts[b][chosen][None]) ** 2).sum(-1), axis=1)
                chosen.append(int(d.argmax()))
            self.assertEqual(got[b].tolist(), chosen)


class Weights(unittest.TestCase):
    def test_a_file_with_a_wrong_shape_is_refused_by_name(self):
        cfg = dict(network.DEFAULT_CONFIG)
        params = network.init(cfg, 5, 0)
        params["dec/l2/w"] = params["dec/l2/w"][:, :3]
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "w.npz")
            weights.save(path, params, cfg, ["<unk>", "a", "b", "c", "d"])
            with self.assertRaisesRegex(weights.WeightsError, "dec/l2/w"):
                weights.load(path)


def reference_input():
    """Clip 0 of the committed sample shard, as evaluation hands it to a model."""
    with np.load(SAMPLE_SHARD) as d:
        ns, nq = int(d["scene_count"][0]), int(d["query_count"][0])
        scene = d["scene"][0, :ns][d["scene_label"][0, :ns] != clips.HAND]
        return scene, d["query"][0, :nq][:128].astype(np.float64), str(d["instruction"][0])


@unittest.skipUnless(os.path.isfile(FULL_WEIGHTS), "no committed weights yet (make train)")
class CommittedWeights(unittest.TestCase):
    def test_inference_on_fixed_inputs_matches_the_committed_output(self):
        from scaleflow.plugin import ScaleFlow

        scene, query, instruction = reference_input()
        flow = ScaleFlow().predict(scene, query, instruction, 3, np.random.default_rng(0))
        self.assertEqual(flow.shape, (20, len(query), 4, 3))
        self.assertTrue(np.array_equal(flow[:, :, 0], np.broadcast_to(query, flow[:, :, 0].shape)))
        expected = np.load(REFERENCE_OUTPUT)["flow"]
        # A millimetre's tenth: far above one CPU's rounding, far below a model change's effect.
        np.testing.assert_allclose(flow, expected, atol=1e-4)


if __name__ == "__main__":
    unittest.main()
