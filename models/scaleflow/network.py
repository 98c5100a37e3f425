"""The ScaleFlow-style network, one function per part, over an array module ``xp`` (numpy or
jax.numpy) so inference and training run the same code. Single cloud, no batch axis: training
maps it over a batch with ``jax.vmap``.

Shape of the network (docs/baseline.md):
- the instruction's words → mean of a learned word table → MLP → 6-d LayerNormed text vector,
  concatenated to every point's input (early fusion);
- query points appended to the scene, their input a learned 6-d embedding in place of RGB + XYZ;
- two set-abstraction levels (farthest points + kNN, one linear on [offset / radius, feature]
  then max) and a global max-pool; each query reads 3-NN interpolated features of both levels,
  its own stem feature and the global feature;
- a conditional VAE over the Total-Length-Normalised trajectory: a scale s (path length) and a
  unit trajectory u (steps / s), conditioned on [query XYZ, query feature].
LayerNorm stands where the paper has BatchNorm: no running statistics to carry through JAX.
"""

from collections.abc import Sequence
from types import ModuleType
from typing import Any

import numpy as np

# An array of the module ``xp``: numpy's at inference, jax.numpy's in training.
Array = Any
# The parameters by name (``shapes``), and a network config (``DEFAULT_CONFIG``'s keys).
Params = dict[str, Array]
Config = dict[str, Any]

DEFAULT_CONFIG = {
    "horizon": 3,
    "word_dim": 32,
    "text_dim": 6,
    "c1": 64,
    "c2": 128,
    "global": 256,
    "query_dim": 64,
    "centres1": 256,
    "centres2": 64,
    "k": 16,
    "r1": 0.05,
    "r2": 0.15,
    "hidden": 128,
    "head": 64,
    "latent": 16,
}

# The paper's colour normalisation (RGB in [0, 1]).
RGB_MEAN = np.array([0.4626, 0.4625, 0.4625], dtype=np.float32)
RGB_STD = np.array([0.6936, 0.6853, 0.6806], dtype=np.float32)


def shapes(cfg: Config, vocab_size: int) -> dict[str, tuple[int, ...]]:
    """Every parameter's name and shape."""
    out: dict[str, tuple[int, ...]] = {}

    def linear(name: str, i: int, o: int) -> None:
        out[name + "/w"], out[name + "/b"] = (i, o), (o,)

    def norm(name: str, n: int) -> None:
        out[name + "/scale"], out[name + "/shift"] = (n,), (n,)

    t, c1, c2, g, fq, h = cfg["text_dim"], cfg["c1"], cfg["c2"], cfg["global"], cfg["query_dim"], cfg["hidden"]
    out["text/words"] = (vocab_size, cfg["word_dim"])
    linear("text/l1", cfg["word_dim"], cfg["word_dim"])
    linear("text/l2", cfg["word_dim"], t)
    norm("text/norm", t)
    out["query_embedding"] = (6,)
    out["sa1/text"] = (t, c1)
    for name, cin, cout in (("sa1", 6, c1), ("sa2", c1, c2)):
        linear(name + "/feature", cin, cout)
        out[name + "/offset"] = (3, cout)
        norm(name + "/norm1", cout)
        linear(name + "/l2", cout, cout)
        norm(name + "/norm2", cout)
    linear("global", c2, g)
    norm("global/norm", g)
    linear("query/l1", c1 + c2 + g, 128)
    norm("query/norm", 128)
    linear("query/l2", 128, fq)
    cond, traj = 3 + fq, 3 * cfg["horizon"]
    linear("enc/l1", traj + 1 + cond, h)
    linear("enc/l2", h, h)
    linear("enc/mu", h, cfg["latent"])
    linear("enc/logvar", h, cfg["latent"])
    linear("dec/l1", cfg["latent"] + cond, h)
    linear("dec/l2", h, h)
    linear("dec/step1", h, cfg["head"])
    linear("dec/step2", cfg["head"], traj)
    linear("dec/scale1", h, cfg["head"])
    linear("dec/scale2", cfg["head"], 1)
    return out


# Layers whose outputs are the network's answers: small at the start, so the first steps are not
# spent undoing metre-sized trajectories.
OUTPUT_LAYERS = ("dec/step2", "dec/scale2", "enc/mu", "enc/logvar")


def init(cfg: Config, vocab_size: int, seed: int) -> dict[str, np.ndarray]:
    """Seeded initial parameters (numpy float32): He-normal weights, zero biases, unit norms."""
    rng = np.random.default_rng(seed)
    params = {}
    for name, shape in shapes(cfg, vocab_size).items():
        if name.rsplit("/", 1)[0] in OUTPUT_LAYERS:
            params[name] = rng.normal(0.0, 0.01, shape) if name.endswith("/w") else np.zeros(shape)
        elif name.endswith("/w") or name.endswith("/offset"):
            params[name] = rng.normal(0.0, np.sqrt(2.0 / shape[0]), shape)
        elif name.endswith("/scale"):
            params[name] = np.ones(shape)
        elif name in ("text/words", "query_embedding"):
            params[name] = rng.normal(0.0, 1.0, shape)
        else:
            params[name] = np.zeros(shape)
    return {k: v.astype(np.float32) for k, v in params.items()}


def linear(p: Params, name: str, x: Array) -> Array:
    return x @ p[name + "/w"] + p[name + "/b"]


def layer_norm(p: Params, name: str, x: Array, xp: ModuleType) -> Array:
    mean = x.mean(axis=-1, keepdims=True)
    var = ((x - mean) ** 2).mean(axis=-1, keepdims=True)
    return (x - mean) / xp.sqrt(var + 1e-5) * p[name + "/scale"] + p[name + "/shift"]


def relu(x: Array, xp: ModuleType) -> Array:
    return xp.maximum(x, 0.0)


def elu(x: Array, xp: ModuleType) -> Array:
    return xp.where(x > 0, x, xp.exp(xp.minimum(x, 0.0)) - 1.0)


def text_vector(p: Params, word_ids: Array, word_mask: Array, xp: ModuleType) -> Array:
    table = p["text/words"][word_ids]
    mean = (table * word_mask[:, None]).sum(axis=0) / xp.maximum(word_mask.sum(), 1.0)
    return layer_norm(p, "text/norm", linear(p, "text/l2", elu(linear(p, "text/l1", mean), xp)), xp)


def pooled(p: Params, name: str, y: Array, xp: ModuleType) -> Array:
    """ReLU, max over the neighbours, LayerNorm, then a pointwise layer. Normalising after the
    max rather than per neighbour keeps the (centres, k, C) tensor to two passes."""
    y = layer_norm(p, name + "/norm1", relu(y, xp).max(axis=1), xp)
    return relu(layer_norm(p, name + "/norm2", linear(p, name + "/l2", y), xp), xp)


def first_abstraction(
    p: Params,
    points: Array,
    point_input: Array,
    is_query: Array,
    text: Array,
    centres: Array,
    neighbours: Array,
    radius: float,
    xp: ModuleType,
) -> Array:
    """Level 1: one linear on [offset / radius, point input (RGB + XYZ, or the query embedding),
    text] per neighbour, written as a sum so that only data is gathered (no gradient flows
    through the gather)."""
    offsets = (points[neighbours] - centres[:, None, :]) / radius
    per_query = p["query_embedding"] @ p["sa1/feature/w"]
    y = point_input[neighbours] @ p["sa1/feature/w"] + is_query[neighbours][..., None] * per_query
    y = y + offsets @ p["sa1/offset"] + text @ p["sa1/text"] + p["sa1/feature/b"]
    return pooled(p, "sa1", y, xp)


def set_abstraction(
    p: Params, name: str, points: Array, feat: Array, centres: Array, neighbours: Array, radius: float, xp: ModuleType
) -> Array:
    """A later level: one linear on [offset / radius, neighbour feature], the feature half run
    once per point before the gather."""
    offsets = (points[neighbours] - centres[:, None, :]) / radius
    y = linear(p, name + "/feature", feat)[neighbours] + offsets @ p[name + "/offset"]
    return pooled(p, name, y, xp)


def interpolate(feat: Array, idx: Array, weights: Array, xp: ModuleType) -> Array:
    return (feat[idx] * weights[..., None]).sum(axis=-2)


def condition(
    p: Params,
    cfg: Config,
    scene: Array,
    query: Array,
    word_ids: Array,
    word_mask: Array,
    graph: Sequence[Array],
    xp: ModuleType,
) -> Array:
    """The CVAE's condition per query, (Q, 3 + query_dim). ``scene`` (N, 6) is XYZ + normalised
    RGB and ``query`` (Q, 3), both centred on the queries' mean; ``graph`` is geometry.Graph's
    arrays in order."""
    c1_idx, nbr1, c2_idx, nbr2, i1, w1, i2, w2 = graph
    n_query = query.shape[0]
    text = text_vector(p, word_ids, word_mask, xp)
    points = xp.concatenate([scene[:, :3], query], axis=0)
    # A query point's input is the learned embedding in place of RGB + XYZ (zeros here).
    rgb_xyz = xp.concatenate([scene[:, 3:6], scene[:, :3]], axis=1)
    point_input = xp.concatenate([rgb_xyz, xp.zeros((n_query, 6), scene.dtype)], axis=0)
    is_query = xp.concatenate([xp.zeros(scene.shape[0], scene.dtype), xp.ones(n_query, scene.dtype)])
    level1 = points[c1_idx]
    h1 = first_abstraction(p, points, point_input, is_query, text, level1, nbr1, cfg["r1"], xp)
    level2 = level1[c2_idx]
    h2 = set_abstraction(p, "sa2", level1, h1, level2, nbr2, cfg["r2"], xp)
    glob = relu(layer_norm(p, "global/norm", linear(p, "global", h2), xp), xp).max(axis=0)
    f = xp.concatenate(
        [interpolate(h1, i1, w1, xp), interpolate(h2, i2, w2, xp), xp.broadcast_to(glob, (n_query, glob.shape[0]))], axis=1
    )
    fq = linear(p, "query/l2", relu(layer_norm(p, "query/norm", linear(p, "query/l1", f), xp), xp))
    return xp.concatenate([query, fq], axis=1)


def encode(p: Params, unit: Array, scale: Array, cond: Array, xp: ModuleType) -> tuple[Array, Array]:
    h = elu(linear(p, "enc/l2", elu(linear(p, "enc/l1", xp.concatenate([unit, scale[:, None], cond], axis=1)), xp)), xp)
    return linear(p, "enc/mu", h), linear(p, "enc/logvar", h)


def decode(p: Params, z: Array, cond: Array, xp: ModuleType) -> tuple[Array, Array]:
    """The unit trajectory (.., 3T) and the scale (..,) for latents ``z`` and conditions."""
    h = elu(linear(p, "dec/l2", elu(linear(p, "dec/l1", xp.concatenate([z, cond], axis=-1)), xp)), xp)
    unit = linear(p, "dec/step2", elu(linear(p, "dec/step1", h), xp))
    scale = linear(p, "dec/scale2", elu(linear(p, "dec/scale1", h), xp))[..., 0]
    return unit, scale


def total_length_normalised(traj: Array, xp: ModuleType) -> tuple[Array, Array]:
    """Total Length Normalisation of trajectories (Q, T+1, 3): the steps divided by the path
    length s, flattened to (Q, 3T), and s (Q,). A step's length is sqrt(|d|² + 1e-12), so a
    still point's s is T µm rather than 0; its unit steps are 0 either way."""
    steps = traj[:, 1:] - traj[:, :-1]
    scale = xp.sqrt((steps**2).sum(axis=-1) + 1e-12).sum(axis=-1)
    divisor = xp.where(scale < 1e-6, 1.0, scale)
    unit = xp.where((scale < 1e-6)[:, None, None], 0.0, steps / divisor[:, None, None])
    return unit.reshape(traj.shape[0], -1), scale


def positions(query: Array, unit: Array, scale: Array, xp: ModuleType) -> Array:
    """Positions (.., Q, T+1, 3) from the query points and the predicted unit steps and scales."""
    steps = unit.reshape(unit.shape[:-1] + (-1, 3)) * scale[..., None, None]
    start = xp.broadcast_to(query[..., :, None, :], steps.shape[:-2] + (1, 3))
    return xp.concatenate([start, start + xp.cumsum(steps, axis=-2)], axis=-2)


LOSS_WEIGHTS = {"step": 1.0, "scale": 25.0, "kl": 1.0, "acc": 1.0}


def losses(
    p: Params,
    cfg: Config,
    scene: Array,
    query: Array,
    traj: Array,
    word_ids: Array,
    word_mask: Array,
    graph: Sequence[Array],
    eps: Array,
    xp: ModuleType,
) -> dict[str, Array]:
    """The paper's four loss terms for one cloud (each a sum over its features, a mean over the
    queries): unit trajectory, scale (m²), KL to N(0, I), and accumulated positions (m²)."""
    cond = condition(p, cfg, scene, query, word_ids, word_mask, graph, xp)
    unit, scale = total_length_normalised(traj, xp)
    mu, logvar = encode(p, unit, scale, cond, xp)
    z = mu + xp.exp(0.5 * logvar) * eps
    unit_hat, scale_hat = decode(p, z, cond, xp)
    reached = positions(query, unit_hat, scale_hat, xp)[:, 1:] - query[:, None]
    return {
        "step": ((unit_hat - unit) ** 2).sum(axis=-1).mean(),
        "scale": ((scale_hat - scale) ** 2).mean(),
        "kl": (-0.5 * (1.0 + logvar - mu**2 - xp.exp(logvar)).sum(axis=-1)).mean(),
        "acc": ((reached - (traj[:, 1:] - traj[:, :1])) ** 2).sum(axis=(-1, -2)).mean(),
    }


def total(terms: dict[str, Array]) -> Array:
    return sum(LOSS_WEIGHTS[k] * v for k, v in terms.items())


def sample(
    p: Params,
    cfg: Config,
    scene: Array,
    query: Array,
    word_ids: Array,
    word_mask: Array,
    graph: Sequence[Array],
    z: Array,
    xp: ModuleType,
) -> Array:
    """Positions (M, Q, T+1, 3) for latents ``z`` (M, latent): one latent per sample, shared by
    every query (the paper's consistent sampling)."""
    cond = condition(p, cfg, scene, query, word_ids, word_mask, graph, xp)
    zq = xp.broadcast_to(z[:, None, :], (z.shape[0], cond.shape[0], z.shape[1]))
    condm = xp.broadcast_to(cond[None], (z.shape[0],) + cond.shape)
    unit, scale = decode(p, zq, condm, xp)
    return positions(xp.broadcast_to(query[None], (z.shape[0],) + query.shape), unit, scale, xp)
