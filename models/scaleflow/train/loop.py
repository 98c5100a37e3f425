"""The training loop: AdamW on the paper's loss, a cosine schedule with warm-up, the best
validation ADE kept, everything seeded."""

import json
import os
import queue
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
import optax
from tqdm import tqdm

from .. import geometry, network, text, weights
from . import augment, batch, checkpoint, clips, svg

WEIGHT_DECAY = 1e-4
CLIP_NORM = 10.0
WARMUP = 0.05  # of the steps: the paper's 10 of 200 epochs
VAL_SAMPLES = 4
# What train.json's "data" is relative to.
PROJECT_ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))


# The parameters as the step holds them, and a batch as `batch.stack` makes it.
Params = dict[str, jax.Array]
Batch = dict[str, Any]
# The jitted step: (params, optimiser state, batch, noise) -> (params, state, loss, loss terms).
Step = Callable[[Params, optax.OptState, Batch, jax.Array], tuple[Params, optax.OptState, jax.Array, dict[str, jax.Array]]]


def optimiser(steps: int, lr: float) -> optax.GradientTransformation:
    schedule = optax.warmup_cosine_decay_schedule(lr / 1000, lr, max(1, int(WARMUP * steps)), steps, lr / 1000)
    # No decay on biases, norms and embeddings: only on the 2-D weight matrices.
    decay = lambda params: {k: k.endswith("/w") or k.endswith("/offset") for k in params}  # noqa: E731
    return optax.chain(optax.clip_by_global_norm(CLIP_NORM), optax.adamw(schedule, weight_decay=WEIGHT_DECAY, mask=decay))


def loss_fn(cfg: network.Config) -> Callable[[Params, Batch, jax.Array], tuple[jax.Array, dict[str, jax.Array]]]:
    def one(
        p: Params,
        scene: jax.Array,
        query: jax.Array,
        traj: jax.Array,
        ids: jax.Array,
        mask: jax.Array,
        graph: list[jax.Array],
        eps: jax.Array,
    ) -> dict[str, jax.Array]:
        return network.losses(p, cfg, scene, query, traj, ids, mask, graph, eps, jnp)

    def batch_loss(p: Params, b: Batch, eps: jax.Array) -> tuple[jax.Array, dict[str, jax.Array]]:
        per_cloud = jax.vmap(one, in_axes=(None, 0, 0, 0, 0, 0, 0, 0))
        terms = per_cloud(p, b["scene"], b["query"], b["traj"], b["ids"], b["mask"], b["graph"], eps)
        terms = {k: v.mean() for k, v in terms.items()}
        return network.total(terms), terms

    return batch_loss


def make_step(cfg: network.Config, opt: optax.GradientTransformation) -> Step:
    grad = jax.value_and_grad(loss_fn(cfg), has_aux=True)

    @jax.jit
    def step(
        p: Params, state: optax.OptState, b: Batch, eps: jax.Array
    ) -> tuple[Params, optax.OptState, jax.Array, dict[str, jax.Array]]:
        (total, terms), g = grad(p, b, eps)
        updates, state = opt.update(g, state, p)
        return optax.apply_updates(p, updates), state, total, terms

    return step


_COMPILED: dict[tuple[str, int, float], tuple[optax.GradientTransformation, Step]] = {}


def compiled(cfg: network.Config, steps: int, lr: float) -> tuple[optax.GradientTransformation, Step]:
    """The optimiser and jitted step of a (config, budget, rate), made once per process: a resumed
    or repeated run in the same process reuses the compiled step instead of compiling it again."""
    key = (json.dumps(cfg, sort_keys=True), steps, lr)
    if key not in _COMPILED:
        opt = optimiser(steps, lr)
        _COMPILED[key] = (opt, make_step(cfg, opt))
    return _COMPILED[key]


def batches(
    train_clips: list[clips.Clip],
    variant: augment.Variant,
    vocab: list[str],
    cfg: network.Config,
    start: int,
    steps: int,
    size: int,
    seed: int,
    clocks: dict[str, float],
) -> Iterator[Batch]:
    """The batch of every step from ``start`` on, made in a thread ahead of the step; step k's
    batch depends only on (seed, k), so a run is the same however the thread is scheduled and
    wherever it was resumed. ``clocks["batch_make_s"]`` counts the thread's own time."""
    out: queue.Queue[Batch] = queue.Queue(maxsize=3)

    def work() -> None:
        for k in range(start, steps):
            t = time.perf_counter()
            rng = np.random.default_rng([seed, k])
            picked = rng.choice(len(train_clips), size, replace=len(train_clips) < size)
            made = batch.stack([augment.training_sample(train_clips[i], rng, variant, vocab) for i in picked], cfg)
            clocks["batch_make_s"] += time.perf_counter() - t
            out.put(made)

    threading.Thread(target=work, daemon=True).start()
    for _ in range(start, steps):
        yield out.get()


def validation_ade_cm(params: dict[str, np.ndarray], cfg: network.Config, val_samples: list[augment.Sample], seed: int) -> float:
    """Mean over clips and VAL_SAMPLES latents of the ADE (cm), with numpy inference: the same
    code path the plugin runs."""
    z = np.random.default_rng([seed, 1]).standard_normal((VAL_SAMPLES, cfg["latent"])).astype(np.float32)
    errors = []
    for s in val_samples:
        graph = geometry.graphs(np.concatenate([s.scene[:, :3], s.query])[None], len(s.query), cfg)[0].arrays()
        pred = network.sample(params, cfg, s.scene, s.query, s.ids, s.mask, graph, z, np)
        errors.append(np.linalg.norm(pred[:, :, 1:] - s.traj[None, :, 1:], axis=-1).mean())
    return 100.0 * float(np.mean(errors))


@dataclass(frozen=True)
class Run:
    """What decides a training run's result: a checkpoint resumes only into the same run."""

    data_dir: str
    out_dir: str
    variant: augment.Variant
    variant_name: str
    steps: int
    batch_size: int
    seed: int
    eval_every: int
    lr: float
    checkpoint_every: int = 250
    # The first this many training clips (None: all). The export orders clips scene by scene
    # across the tasks, so a prefix keeps every task and the smaller subsets nest in the larger.
    train_clips: int | None = None

    def identity(self, fingerprint: str) -> dict[str, Any]:
        return {
            "variant": self.variant_name,
            "augmentations": augmentations(self.variant),
            "steps": self.steps,
            "batch": self.batch_size,
            "seed": self.seed,
            "eval_every": self.eval_every,
            "lr": self.lr,
            "data_sha256": fingerprint,
            "train_clips_limit": self.train_clips,
        }


def augmentations(variant: augment.Variant) -> dict[str, Any]:
    return {"rebalance": variant.rebalance, "hma_rules": list(variant.hma_rules), "qps_random": variant.qps_random}


def train(run: Run, stop_after: int | None = None, fresh: bool = False) -> dict[str, Any] | None:
    """Train ``run`` from its checkpoint (or from scratch), at most ``stop_after`` steps in this
    process; the weights, train.json and loss.svg are written when the last step is done."""
    os.makedirs(run.out_dir, exist_ok=True)
    train_clips = clips.read_split(run.data_dir, "train", run.variant.rebalance, run.seed, run.train_clips)
    vocab = text.vocabulary(c.instruction for c in train_clips)
    val = [augment.evaluation_sample(c, vocab) for c in clips.read_split(run.data_dir, "val", False, run.seed)]
    shards = clips.shard_paths(run.data_dir, "train") + clips.shard_paths(run.data_dir, "val")
    identity = run.identity(checkpoint.data_fingerprint(shards))
    cfg = dict(network.DEFAULT_CONFIG)
    opt, step = compiled(cfg, run.steps, run.lr)
    params = {k: jnp.asarray(v) for k, v in network.init(cfg, len(vocab), run.seed).items()}
    state = opt.init(params)
    progress = checkpoint.Progress()
    ckpt = os.path.join(run.out_dir, checkpoint.FILE)
    done = finished(run.out_dir, identity)
    if done is not None and not os.path.isfile(ckpt) and not fresh:
        print(f"{run.variant_name}: already trained ({run.out_dir}/train.json is this run); --fresh trains it again")
        return done
    if os.path.isfile(ckpt) and not fresh:
        params, state, progress = checkpoint.load(ckpt, identity, state)
        print(f"{run.variant_name}: resuming at step {progress.step} of {run.steps} from {ckpt}")
    progress.sessions += 1
    until = run.steps if stop_after is None else min(run.steps, progress.step + stop_after)
    params, state = steps(run, identity, cfg, step, params, state, progress, train_clips, vocab, val, until)
    if progress.step < run.steps:
        checkpoint.save(ckpt, identity, params, state, progress)
        print(f"{run.variant_name}: stopped at step {progress.step} of {run.steps}; the next run resumes from {ckpt}")
        return None
    meta = write_outputs(run, identity, cfg, vocab, progress, len(train_clips), len(val))
    if os.path.isfile(ckpt):
        os.remove(ckpt)
    return meta


def finished(out_dir: str, identity: dict[str, Any]) -> dict[str, Any] | None:
    """The train.json of a completed run with this identity in ``out_dir``, or None."""
    path = os.path.join(out_dir, "train.json")
    if not (os.path.isfile(path) and os.path.isfile(os.path.join(out_dir, "weights.npz"))):
        return None
    with open(path) as f:
        meta = json.load(f)
    return meta if all(meta.get(k) == v for k, v in identity.items()) else None


def steps(
    run: Run,
    identity: dict[str, Any],
    cfg: network.Config,
    step: Step,
    params: Params,
    state: optax.OptState,
    progress: checkpoint.Progress,
    train_clips: list[clips.Clip],
    vocab: list[str],
    val: list[augment.Sample],
    until: int,
) -> tuple[Params, optax.OptState]:
    """Steps ``progress.step`` to ``until``: validation every ``eval_every``, a checkpoint every
    ``checkpoint_every``. The step is waited for, so the clocks split data from compute."""
    key, clocks = jax.random.PRNGKey(run.seed), progress.clocks
    ckpt = os.path.join(run.out_dir, checkpoint.FILE)
    feed = batches(train_clips, run.variant, vocab, cfg, progress.step, until, run.batch_size, run.seed, clocks)
    bar = tqdm(total=run.steps, initial=progress.step, desc=run.variant_name, unit="step")
    first = True
    for k in range(progress.step, until):
        t0 = time.perf_counter()
        b = next(feed)
        t1 = time.perf_counter()
        eps = jax.random.normal(jax.random.fold_in(key, k), (run.batch_size, b["query"].shape[1], cfg["latent"]))
        params, state, loss, terms = step(params, state, b, eps)
        loss.block_until_ready()
        t2 = time.perf_counter()
        clocks["batch_wait_s"] += t1 - t0
        clocks["compile_s" if first else "compute_s"] += t2 - t1
        first = False
        if k % 10 == 0 or k == run.steps - 1:
            progress.history.append({"step": k, "loss": float(loss), **{n: float(v) for n, v in terms.items()}})
            bar.set_postfix(loss=f"{float(loss):.4f}")
        progress.step = k + 1
        if progress.step % run.eval_every == 0 or progress.step == run.steps:
            validate(params, cfg, val, run.seed, progress, bar)
        clocks["seconds"] += time.perf_counter() - t0
        bar.update(1)
        if progress.step % run.checkpoint_every == 0 and progress.step < until:
            checkpoint.save(ckpt, identity, params, state, progress)
    bar.close()
    return params, state


def validate(
    params: Params, cfg: network.Config, val: list[augment.Sample], seed: int, progress: checkpoint.Progress, bar: tqdm
) -> None:
    t = time.perf_counter()
    host = {n: np.asarray(v) for n, v in params.items()}
    ade = validation_ade_cm(host, cfg, val, seed)
    progress.validation.append({"step": progress.step, "val_ade_cm": ade})
    if ade < progress.best_ade:
        progress.best_ade, progress.best_params, progress.best_step = ade, host, progress.step
    progress.clocks["validation_s"] += time.perf_counter() - t
    bar.write(f"step {progress.step}: validation ADE {ade:.2f} cm (best {progress.best_ade:.2f} at {progress.best_step})")


def throughput(clocks: dict[str, float], steps_done: int) -> dict[str, float | None]:
    """Steps per second and where a step's time goes, over every session of the run (the first
    step of each session, which compiles, counted apart)."""
    timed = max(1, steps_done - 1)
    return {
        "steps_per_s": round(steps_done / clocks["seconds"], 3) if clocks["seconds"] > 0 else None,
        "compute_s_per_step": round(clocks["compute_s"] / timed, 4),
        "batch_wait_s_per_step": round(clocks["batch_wait_s"] / steps_done, 4),
        "batch_make_s_per_step": round(clocks["batch_make_s"] / steps_done, 4),
        "validation_s": round(clocks["validation_s"], 1),
        "compile_s": round(clocks["compile_s"], 1),
    }


def write_outputs(
    run: Run,
    identity: dict[str, Any],
    cfg: network.Config,
    vocab: list[str],
    progress: checkpoint.Progress,
    n_train: int,
    n_val: int,
) -> dict[str, Any]:
    meta = {
        **identity,
        "best_step": progress.best_step,
        "best_val_ade_cm": progress.best_ade,
        "train_clips": n_train,
        "val_clips": n_val,
        "seconds": round(progress.clocks["seconds"], 1),
        "sessions": progress.sessions,
        "throughput": throughput(progress.clocks, progress.step),
        "parameters": int(sum(v.size for v in progress.best_params.values())),
        "data": os.path.relpath(os.path.abspath(run.data_dir), PROJECT_ROOT),
    }
    weights.save(os.path.join(run.out_dir, "weights.npz"), progress.best_params, cfg, vocab, meta)
    with open(os.path.join(run.out_dir, "train.json"), "w") as f:
        json.dump({**meta, "config": cfg, "history": progress.history, "validation": progress.validation}, f, indent=1)
    svg.loss_curve(
        os.path.join(run.out_dir, "loss.svg"),
        run.variant_name,
        [(h["step"], h["loss"]) for h in progress.history],
        [(v["step"], v["val_ade_cm"]) for v in progress.validation],
    )
    print(
        f"{run.variant_name}: {run.steps} steps in {meta['seconds']:.0f} s, best validation ADE {progress.best_ade:.2f} cm "
        f"at step {progress.best_step} -> {run.out_dir}"
    )
    return meta
