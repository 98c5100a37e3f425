"""Training smoke test (needs JAX: ``make test`` runs it with .venv-train): a few steps on the
committed sample shard lower the loss on a fixed batch, the same seed gives the same weights, and
a run stopped and resumed from its checkpoint ends bit for bit where an uninterrupted one does."""

import json
import os
import tempfile
import unittest

import jax
import jax.numpy as jnp
import numpy as np

from scaleflow import network, text, weights
from scaleflow.train import augment, batch, checkpoint, clips, loop, snapshot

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
    clocks = {"batch_make_s": 0.0}
    for k, b in enumerate(loop.batches(shard_clips, augment.VARIANTS["full"], vocab, cfg, 0, STEPS, BATCH, 0, clocks)):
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


def tiny_dataset(folder, clips_per_split=8):
    """The sample shard's first clips as a dataset's train and val splits."""
    with np.load(SAMPLE_SHARD) as d:
        arrays = {k: d[k][:clips_per_split] for k in d.files}
    for split in ("train", "val"):
        os.makedirs(os.path.join(folder, split))
        np.savez(os.path.join(folder, split, "shard-00000.npz"), **arrays)
    with open(os.path.join(folder, "manifest.json"), "w") as f:
        json.dump({"schema_version": 1}, f)


class Resume(unittest.TestCase):
    def test_a_resumed_run_equals_the_uninterrupted_one(self):
        with tempfile.TemporaryDirectory() as tmp:
            data = os.path.join(tmp, "data")
            tiny_dataset(data)

            def run(out):
                full = augment.VARIANTS["full"]
                return loop.Run(data, os.path.join(tmp, out), full, "full", 7, BATCH, 0, 3, 1e-3, checkpoint_every=2)

            whole = loop.train(run("whole"))
            self.assertIsNone(loop.train(run("parts"), stop_after=3))
            ckpt = os.path.join(tmp, "parts", "checkpoint.npz")
            self.assertTrue(os.path.isfile(ckpt))
            # A checkpoint is never resumed into another run.
            identity = json.loads(str(np.load(ckpt)["state"]))["identity"]
            with self.assertRaisesRegex(checkpoint.CheckpointError, "differs in seed"):
                checkpoint.load(ckpt, {**identity, "seed": 1}, None)
            # The unfinished run's best weights so far load as a weights file.
            snap = os.path.join(tmp, "snapshot.npz")
            self.assertEqual(snapshot.main(["--run", os.path.join(tmp, "parts"), "--data", data, "--to", snap]), 0)
            params, _, vocab, meta = weights.load(snap)
            self.assertEqual(meta["best_step"], 3)
            self.assertEqual(vocab, text.vocabulary(c.instruction for c in clips.read_split(data, "train", False, 0)))
            parts = loop.train(run("parts"))
            self.assertEqual(parts["sessions"], 2)
            self.assertFalse(os.path.exists(ckpt))
            with np.load(os.path.join(tmp, "whole", "weights.npz")) as a, np.load(os.path.join(tmp, "parts", "weights.npz")) as b:
                self.assertEqual(sorted(a.files), sorted(b.files))
                for name in a.files:
                    if name != "meta":
                        self.assertTrue(np.array_equal(a[name], b[name]), name)
            curves = []
            for d in ("whole", "parts"):
                with open(os.path.join(tmp, d, "train.json")) as f:
                    kept = ("history", "validation", "best_step", "best_val_ade_cm")
                    curves.append({k: v for k, v in json.load(f).items() if k in kept})
            self.assertEqual(curves[0], curves[1])
            self.assertEqual(whole["best_step"], parts["best_step"])
            # A finished run is not trained again.
            self.assertEqual(loop.train(run("parts"))["sessions"], 2)


if __name__ == "__main__":
    unittest.main()
