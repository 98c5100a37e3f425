"""The paper's training augmentations, in its order: query sampling, hand-mask augmentation,
rotation, centring, scale and shift, colour auto-contrast, colour drop, colour normalisation."""

from dataclasses import dataclass

import numpy as np

from .. import inputs, text
from .clips import HAND, Clip

SCENE_POINTS = 2048
QUERIES = 128
# The paper's probabilities (appendix, "Augmentation"): QPS rule 1, complete random sampling,
# p_s1 = 0.7, else rule 2, the nearest to a random anchor; HMA rules 1-3, all hand points deleted,
# all kept, or only those over 12 cm from a random hand anchor kept, p_h = (0.5, 0.2, 0.3).
QPS_RANDOM = 0.7
HMA_RULES = (0.5, 0.2, 0.3)
HMA_RADIUS_M = 0.12
ROTATE_PI = np.array([0.3, 0.3, 0.1])  # ± this × π about the camera's x, y, z
SCALE = (0.75, 1.25)
SHIFT_M = 0.2
AUTO_CONTRAST_P = 0.2
DROP_COLOUR_P = 0.2


@dataclass(frozen=True)
class Variant:
    """A training recipe as the paper's three augmentation knobs: scale rebalance on or off, the
    HMA rule probabilities (p_h1, p_h2, p_h3) and QPS's p_s1."""

    rebalance: bool = True
    hma_rules: tuple[float, float, float] = HMA_RULES
    qps_random: float = QPS_RANDOM


# The paper's ablation, by its own definitions: "w/o Scale Rebalance" uses the original labels,
# "w/o HM Augmentation" sets p_h1 = 1.0 (every hand point erased throughout training), "w/o QPS
# Augmentation" sets p_s1 = 1.0 (random sampling only).
VARIANTS = {
    "full": Variant(),
    "no-rebalance": Variant(rebalance=False),
    "no-hma": Variant(hma_rules=(1.0, 0.0, 0.0)),
    "no-qps": Variant(qps_random=1.0),
}


@dataclass
class Sample:
    scene: np.ndarray  # (N, 6) centred XYZ + normalised RGB
    query: np.ndarray  # (Q, 3) centred
    traj: np.ndarray  # (Q, T+1, 3) centred
    ids: np.ndarray
    mask: np.ndarray


def sample_queries(pool: np.ndarray, flow: np.ndarray, rng: np.random.Generator, p_random: float) -> np.ndarray:
    """QPS: 128 random pool entries (probability ``p_random``, the paper's p_s1), else the 128
    nearest a random anchor. A pool under 128 is drawn with replacement."""
    if len(pool) < QUERIES:
        return rng.choice(pool, QUERIES, replace=True)
    if rng.random() < p_random:
        return rng.choice(pool, QUERIES, replace=False)
    start = flow[pool, 0]
    anchor = start[rng.integers(len(pool))]
    return pool[np.argsort(np.linalg.norm(start - anchor, axis=1), kind="stable")[:QUERIES]]


def hand_mask(xyz: np.ndarray, label: np.ndarray, rng: np.random.Generator, rules: tuple[float, float, float]) -> np.ndarray:
    """HMA: which scene points to keep. With probabilities ``rules`` (p_h1, p_h2, p_h3): rule 0
    drops the hand, rule 1 keeps it, rule 2 drops the hand within 12 cm of a random hand point."""
    keep = np.ones(len(label), dtype=bool)
    hand = np.flatnonzero(label == HAND)
    if len(hand) == 0:
        return keep
    rule = rng.choice(3, p=rules)
    if rule == 0:
        keep[hand] = False
    elif rule == 2:
        keep[hand] = np.linalg.norm(xyz[hand] - xyz[rng.choice(hand)], axis=1) > HMA_RADIUS_M
    return keep


def refill(n: int, rng: np.random.Generator, size: int = SCENE_POINTS) -> np.ndarray:
    """Indices of ``n`` points, topped up to ``size`` with random repeats (the paper's refill)."""
    idx = np.arange(n)
    if n >= size:
        return idx[:size]
    return np.concatenate([idx, rng.integers(0, n, size - n)])


def rotation(rng: np.random.Generator) -> np.ndarray:
    ax, ay, az = rng.uniform(-1.0, 1.0, 3) * ROTATE_PI * np.pi
    rx = np.array([[1, 0, 0], [0, np.cos(ax), -np.sin(ax)], [0, np.sin(ax), np.cos(ax)]])
    ry = np.array([[np.cos(ay), 0, np.sin(ay)], [0, 1, 0], [-np.sin(ay), 0, np.cos(ay)]])
    rz = np.array([[np.cos(az), -np.sin(az), 0], [np.sin(az), np.cos(az), 0], [0, 0, 1]])
    return rz @ ry @ rx


def colours(rgb: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Auto-contrast (p = 0.2, blended by a random factor), then the whole cloud's colour dropped
    to zero (p = 0.2)."""
    if rng.random() < AUTO_CONTRAST_P:
        lo, hi = rgb.min(axis=0), rgb.max(axis=0)
        stretched = (rgb - lo) / np.maximum(hi - lo, 1e-6)
        b = rng.random()
        rgb = (1 - b) * rgb + b * stretched
    if rng.random() < DROP_COLOUR_P:
        rgb = np.zeros_like(rgb)
    return rgb


def training_sample(clip: Clip, rng: np.random.Generator, variant: Variant, vocab: list[str]) -> Sample:
    """One augmented training sample of ``clip``."""
    picked = sample_queries(clip.pool, clip.flow, rng, variant.qps_random)
    traj = clip.flow[picked].astype(np.float64)
    kept = np.flatnonzero(hand_mask(clip.xyz, clip.label, rng, variant.hma_rules))
    kept = kept[refill(len(kept), rng)]
    xyz, rgb = clip.xyz[kept].astype(np.float64), clip.rgb[kept]
    r = rotation(rng)
    xyz, traj = xyz @ r.T, traj @ r.T
    centre = traj[:, 0].mean(axis=0)
    scale, shift = rng.uniform(*SCALE), rng.uniform(-SHIFT_M, SHIFT_M, 3)
    xyz, traj = (xyz - centre) * scale + shift, (traj - centre) * scale + shift
    rgb = colours(rgb, rng)
    scene = np.concatenate([xyz, inputs.colour(rgb)], axis=1).astype(np.float32)
    ids, mask = text.encode(clip.instruction, vocab)
    return Sample(scene, traj[:, 0].astype(np.float32), traj.astype(np.float32), ids, mask)


def evaluation_queries(n_candidates: int, count: int = QUERIES) -> np.ndarray:
    """Evenly strided candidates (all of them, repeated, when there are fewer): deterministic."""
    return np.floor(np.arange(count) * n_candidates / count).astype(np.int64)


def evaluation_sample(clip: Clip, vocab: list[str]) -> Sample:
    """``clip`` as evaluation shows it: no hand, no augmentation, strided queries, centred."""
    traj = clip.flow[evaluation_queries(len(clip.flow))].astype(np.float64)
    kept = np.flatnonzero(clip.label != HAND)
    centre = traj[:, 0].mean(axis=0)
    xyz = clip.xyz[kept] - centre
    scene = np.concatenate([xyz, inputs.colour(clip.rgb[kept])], axis=1).astype(np.float32)
    ids, mask = text.encode(clip.instruction, vocab)
    q = traj - centre
    return Sample(scene, q[:, 0].astype(np.float32), q.astype(np.float32), ids, mask)
