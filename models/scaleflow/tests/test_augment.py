"""The ablation variants against the paper's definitions: "w/o HM Augmentation" sets p_h1 = 1.0
(every hand point erased in every sample), "w/o QPS Augmentation" sets p_s1 = 1.0 (random query
sampling only), "w/o Scale Rebalance" uses the original labels. numpy only."""

import unittest

import numpy as np

from scaleflow import text
from scaleflow.train import augment, clips

DRAWS = 600


def line_flow(n=1000):
    """Candidates on a line, one per centimetre: the anchor rule's picks are a contiguous run of
    indices, which a uniform draw of 128 out of 1000 practically never is."""
    start = np.zeros((n, 3))
    start[:, 0] = np.arange(n) * 0.01
    return np.repeat(start[:, None], 4, axis=1)


def is_anchor_run(picked):
    s = np.sort(picked)
    return bool(np.all(np.diff(s) == 1))


def clip_with_far_hand(n_scene=600, n_hand=200):
    """A clip whose hand points stand 10 m away: any of them in a sample is unmistakable."""
    rng = np.random.default_rng(5)
    xyz = rng.uniform(-0.2, 0.2, (n_scene + n_hand, 3)).astype(np.float32)
    xyz[n_scene:, 0] += 10.0
    label = np.zeros(n_scene + n_hand, dtype=np.uint8)
    label[n_scene:] = clips.HAND
    flow = np.repeat(xyz[:300, None], 4, axis=1)
    return clips.Clip(
        xyz=xyz,
        rgb=rng.uniform(0, 1, (len(xyz), 3)).astype(np.float32),
        label=label,
        flow=flow,
        part=np.ones(300, dtype=np.uint8),
        instruction="open Safe",
        task="safe-open",
        pool=np.arange(300),
    )


def hand_in_sample(sample):
    return bool(np.any(np.linalg.norm(sample.scene[:, :3], axis=1) > 3.0))


class HandMaskAugmentation(unittest.TestCase):
    def test_without_hma_every_hand_point_is_erased_in_every_sample(self):
        clip, vocab = clip_with_far_hand(), text.vocabulary(["open Safe"])
        rng = np.random.default_rng(0)
        for _ in range(200):
            self.assertFalse(hand_in_sample(augment.training_sample(clip, rng, augment.VARIANTS["no-hma"], vocab)))
        label = clip.label
        for _ in range(DRAWS):
            keep = augment.hand_mask(clip.xyz, label, rng, augment.VARIANTS["no-hma"].hma_rules)
            self.assertFalse(np.any(keep[label == clips.HAND]))
            self.assertTrue(np.all(keep[label != clips.HAND]))

    def test_the_full_recipe_draws_the_three_rules_at_the_papers_rates(self):
        clip, vocab = clip_with_far_hand(), text.vocabulary(["open Safe"])
        rng = np.random.default_rng(1)
        hand = clip.label == clips.HAND
        counts = np.zeros(3)
        for _ in range(DRAWS * 2):
            kept = augment.hand_mask(clip.xyz, clip.label, rng, augment.VARIANTS["full"].hma_rules)[hand].mean()
            counts[0 if kept == 0 else 1 if kept == 1 else 2] += 1
        np.testing.assert_allclose(counts / counts.sum(), (0.5, 0.2, 0.3), atol=0.05)
        # The full recipe's samples do show the hand, so the test above can fail.
        full = augment.VARIANTS["full"]
        self.assertTrue(any(hand_in_sample(augment.training_sample(clip, rng, full, vocab)) for _ in range(50)))


class QueryPointSampling(unittest.TestCase):
    def test_without_qps_the_anchor_rule_is_never_taken(self):
        flow, pool, rng = line_flow(), np.arange(1000), np.random.default_rng(2)
        for _ in range(DRAWS):
            picked = augment.sample_queries(pool, flow, rng, augment.VARIANTS["no-qps"].qps_random)
            self.assertEqual(len(np.unique(picked)), augment.QUERIES)
            self.assertFalse(is_anchor_run(picked))

    def test_the_full_recipe_takes_the_anchor_rule_three_times_in_ten(self):
        flow, pool, rng = line_flow(), np.arange(1000), np.random.default_rng(3)
        p_random = augment.VARIANTS["full"].qps_random
        anchored = np.mean([is_anchor_run(augment.sample_queries(pool, flow, rng, p_random)) for _ in range(DRAWS)])
        self.assertAlmostEqual(anchored, 0.3, delta=0.06)


class ScaleRebalance(unittest.TestCase):
    def test_only_no_rebalance_reads_the_original_labels(self):
        self.assertFalse(augment.VARIANTS["no-rebalance"].rebalance)
        for name in ("full", "no-hma", "no-qps"):
            self.assertTrue(augment.VARIANTS[name].rebalance, name)
        for name in ("no-rebalance", "no-hma", "no-qps"):
            knobs = ("rebalance", "hma_rules", "qps_random")
            changed = [f for f in knobs if getattr(augment.VARIANTS[name], f) != getattr(augment.VARIANTS["full"], f)]
            self.assertEqual(len(changed), 1, f"{name} changes {changed}: an ablation variant drops one augmentation")


if __name__ == "__main__":
    unittest.main()
