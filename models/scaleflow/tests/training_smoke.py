"""Training smoke test (needs JAX: ``make test`` runs it with .venv-train): a few steps on the
committed sample shard lower the loss on a fixed batch, and the same seed gives the same weights."""

import os
import unittest

import jax
import jax.numpy as jnp
import numpy as np

from scaleflow import network, text
from scaleflow.train import augment, batch, clips, loop

HERE = os.path.dirname(os.path.abspath(__file__))
SAMPLE_SHARD = os.path.join(HERE, "..", "..", "..", "results", "datasets", "reference", "test-shard-00000.npz")
STEPS, BATCH = 25, 4


def fixed_batch(shard_clips, vocab, cfg):
    """Training samples from a seed of their own (evaluation samples differ in size)."""
    rng = np.random.default_rng(123)
    return batch.stack([augment.training_sample(c, rng, augment.VARIANTS["full"], vocab) for c in shard_clips[:BATCH]], cfg)


def train(shard_clips, vocab, cfg, step, opt):
    params = {k: jnp.asarray(v) for k, v in network.init(cfg, len(vocab), 0).items()}
    state = opt.init(params)
    key = jax.random.PRNGKey(0)
    for k, b in enumerate(loop.batches(shard_clips, augment.VARIANTS["full"], vocab, cfg, STEPS, BATCH, 0)):
        eps = jax.random.normal(jax.random.fold_in(key, k), (BATCH, b["query"].shape[1], cfg["latent"]))
        params, state, _, _ = step(params, state, b, eps)
    return params


class TrainingSmoke(unittest.TestCase):
    def test_steps_lower_the_loss_and_repeat_exactly(self):
        shard_clips = clips.read_shard(SAMPLE_SHARD)
        for i, c in enumerate(shard_clips):
            c.pool = clips.rebalance(clips.path_lengths(c.flow), np.random.default_rng([0, i]))
        vocab = text.vocabulary(c.instruction for c in shard_clips)
        cfg = dict(network.DEFAULT_CONFIG)
        opt = loop.optimiser(STEPS, 1e-3)
        step = loop.make_step(cfg, opt)
        evaluate = jax.jit(loop.loss_fn(cfg))
        fixed = fixed_batch(shard_clips, vocab, cfg)
        still = jnp.zeros((BATCH, fixed["query"].shape[1], cfg["latent"]))
        start = {k: jnp.asarray(v) for k, v in network.init(cfg, len(vocab), 0).items()}
        before = float(evaluate(start, fixed, still)[0])
        first = train(shard_clips, vocab, cfg, step, opt)
        after = float(evaluate(first, fixed, still)[0])
        self.assertLess(after, 0.8 * before, f"loss {before:.4f} -> {after:.4f} after {STEPS} steps")
        second = train(shard_clips, vocab, cfg, step, opt)
        for name in first:
            self.assertTrue(np.array_equal(np.asarray(first[name]), np.asarray(second[name])), name)


if __name__ == "__main__":
    unittest.main()
