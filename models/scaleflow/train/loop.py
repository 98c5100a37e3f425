"""The training loop: AdamW on the paper's loss, a cosine schedule with warm-up, the best
validation ADE kept, everything seeded."""

import json
import os
import queue
import threading
import time

import jax
import jax.numpy as jnp
import numpy as np
import optax
from tqdm import tqdm

from .. import geometry, network, text, weights
from . import augment, batch, clips, svg

WEIGHT_DECAY = 1e-4
CLIP_NORM = 10.0
WARMUP = 0.05  # of the steps: the paper's 10 of 200 epochs
VAL_SAMPLES = 4


def optimiser(steps, lr):
    schedule = optax.warmup_cosine_decay_schedule(lr / 1000, lr, max(1, int(WARMUP * steps)), steps, lr / 1000)
    # No decay on biases, norms and embeddings: only on the 2-D weight matrices.
    decay = lambda params: {k: k.endswith("/w") or k.endswith("/offset") for k in params}  # noqa: E731
    return optax.chain(optax.clip_by_global_norm(CLIP_NORM), optax.adamw(schedule, weight_decay=WEIGHT_DECAY, mask=decay))


def loss_fn(cfg):
    def one(p, scene, query, traj, ids, mask, graph, eps):
        return network.losses(p, cfg, scene, query, traj, ids, mask, graph, eps, jnp)

    def batch_loss(p, b, eps):
        terms = jax.vmap(one, in_axes=(None, 0, 0, 0, 0, 0, 0, 0))(p, b["scene"], b["query"], b["traj"], b["ids"], b["mask"], b["graph"], eps)
        terms = {k: v.mean() for k, v in terms.items()}
        return network.total(terms), terms

    return batch_loss


def make_step(cfg, opt):
    grad = jax.value_and_grad(loss_fn(cfg), has_aux=True)

    @jax.jit
    def step(p, state, b, eps):
        (total, terms), g = grad(p, b, eps)
        updates, state = opt.update(g, state, p)
        return optax.apply_updates(p, updates), state, total, terms

    return step


def batches(train_clips, variant, vocab, cfg, steps, size, seed):
    """The batch of every step, made in a thread ahead of the step; step k's batch depends only
    on (seed, k), so a run is the same however the thread is scheduled."""
    out = queue.Queue(maxsize=3)

    def work():
        for k in range(steps):
            rng = np.random.default_rng([seed, k])
            picked = rng.choice(len(train_clips), size, replace=len(train_clips) < size)
            out.put(batch.stack([augment.training_sample(train_clips[i], rng, variant, vocab) for i in picked], cfg))

    threading.Thread(target=work, daemon=True).start()
    for _ in range(steps):
        yield out.get()


def validation_ade_cm(params, cfg, val_samples, seed):
    """Mean over clips and VAL_SAMPLES latents of the ADE (cm), with numpy inference: the same
    code path the plugin runs."""
    z = np.random.default_rng([seed, 1]).standard_normal((VAL_SAMPLES, cfg["latent"])).astype(np.float32)
    errors = []
    for s in val_samples:
        graph = geometry.graphs(np.concatenate([s.scene[:, :3], s.query])[None], len(s.query), cfg)[0].arrays()
        pred = network.sample(params, cfg, s.scene, s.query, s.ids, s.mask, graph, z, np)
        errors.append(np.linalg.norm(pred[:, :, 1:] - s.traj[None, :, 1:], axis=-1).mean())
    return 100.0 * float(np.mean(errors))


# long: the loop reads top to bottom: data, model, optimiser, steps, validation, files.
def train(data_dir, out_dir, variant, variant_name, steps, batch_size, seed, eval_every, lr):
    os.makedirs(out_dir, exist_ok=True)
    train_clips = clips.read_split(data_dir, "train", variant.rebalance, seed)
    vocab = text.vocabulary(c.instruction for c in train_clips)
    val = [augment.evaluation_sample(c, vocab) for c in clips.read_split(data_dir, "val", False, seed)]
    cfg = dict(network.DEFAULT_CONFIG)
    params = {k: jnp.asarray(v) for k, v in network.init(cfg, len(vocab), seed).items()}
    opt = optimiser(steps, lr)
    state, step = opt.init(params), make_step(cfg, opt)
    key = jax.random.PRNGKey(seed)
    history, val_curve, best = [], [], (float("inf"), None, -1)
    started = time.time()
    bar = tqdm(batches(train_clips, variant, vocab, cfg, steps, batch_size, seed), total=steps, desc=variant_name, unit="step")
    for k, b in enumerate(bar):
        eps = jax.random.normal(jax.random.fold_in(key, k), (batch_size, b["query"].shape[1], cfg["latent"]))
        params, state, loss, terms = step(params, state, b, eps)
        if k % 10 == 0 or k == steps - 1:
            history.append({"step": k, "loss": float(loss), **{n: float(v) for n, v in terms.items()}})
            bar.set_postfix(loss=f"{float(loss):.4f}")
        if (k + 1) % eval_every == 0 or k == steps - 1:
            host = {n: np.asarray(v) for n, v in params.items()}
            ade = validation_ade_cm(host, cfg, val, seed)
            val_curve.append({"step": k + 1, "val_ade_cm": ade})
            if ade < best[0]:
                best = (ade, host, k + 1)
            bar.write(f"step {k + 1}: validation ADE {ade:.2f} cm (best {best[0]:.2f} at {best[2]})")
    seconds = time.time() - started
    meta = {
        "variant": variant_name,
        "augmentations": vars(variant),
        "seed": seed,
        "steps": steps,
        "batch": batch_size,
        "lr": lr,
        "best_step": best[2],
        "best_val_ade_cm": best[0],
        "train_clips": len(train_clips),
        "val_clips": len(val),
        "seconds": round(seconds, 1),
        "parameters": int(sum(v.size for v in best[1].values())),
        "data": os.path.abspath(data_dir),
    }
    weights.save(os.path.join(out_dir, "weights.npz"), best[1], cfg, vocab, meta)
    with open(os.path.join(out_dir, "train.json"), "w") as f:
        json.dump({**meta, "config": cfg, "history": history, "validation": val_curve}, f, indent=1)
    svg.loss_curve(os.path.join(out_dir, "loss.svg"), variant_name, [(h["step"], h["loss"]) for h in history], [(v["step"], v["val_ade_cm"]) for v in val_curve])
    print(f"{variant_name}: {steps} steps in {seconds:.0f} s, best validation ADE {best[0]:.2f} cm at step {best[2]} -> {out_dir}")
    return meta
