"""A split of a flowbench dataset (``flowbench export``) as per-clip arrays, with each clip's
scale-rebalanced query pool."""

import glob
import json
import os
from dataclasses import dataclass

import numpy as np

HAND = 4  # scene_label of the embodiment (docs/dataset.md)


@dataclass
class Clip:
    xyz: np.ndarray  # (N, 3) float32, camera frame
    rgb: np.ndarray  # (N, 3) float32 in [0, 1]
    label: np.ndarray  # (N,) uint8
    flow: np.ndarray  # (C, T+1, 3) float32, candidates' positions
    part: np.ndarray  # (C,) uint8, 1 moving / 2 static
    instruction: str
    task: str
    pool: np.ndarray  # candidate indices to draw queries from (rebalanced or not)


def shard_paths(data_dir: str, split: str) -> list[str]:
    manifest = os.path.join(data_dir, "manifest.json")
    if not os.path.isfile(manifest):
        raise FileNotFoundError(f"{manifest}: no dataset there (make dataset writes data/reference)")
    with open(manifest) as f:
        m = json.load(f)
    if m.get("schema_version") != 1:
        raise ValueError(f"{manifest}: schema_version {m.get('schema_version')}, this trainer reads 1")
    paths = sorted(glob.glob(os.path.join(data_dir, split, "shard-*.npz")))
    if not paths:
        raise FileNotFoundError(f"{data_dir}/{split}: no shards")
    return paths


def read_shard(path: str) -> list[Clip]:
    """Every clip of one shard, padding removed."""
    clips = []
    with np.load(path, allow_pickle=False) as d:
        names = ("scene", "scene_count", "scene_label", "flow", "query_count", "query_label", "instruction", "task")
        arrays = {k: d[k] for k in names}
    for i in range(len(arrays["scene_count"])):
        ns, nq = int(arrays["scene_count"][i]), int(arrays["query_count"][i])
        scene = arrays["scene"][i, :ns]
        clips.append(
            Clip(
                xyz=scene[:, :3].copy(),
                rgb=scene[:, 3:6].copy(),
                label=arrays["scene_label"][i, :ns].copy(),
                flow=arrays["flow"][i, :nq].copy(),
                part=arrays["query_label"][i, :nq].copy(),
                instruction=str(arrays["instruction"][i]),
                task=str(arrays["task"][i]),
                pool=np.arange(nq),
            )
        )
    return clips


def read_split(data_dir: str, split: str, rebalanced: bool, seed: int, limit: int | None = None) -> list[Clip]:
    """The split's clips in shard order (the first ``limit`` of them); ``rebalanced`` gives each
    clip its scale-rebalanced pool."""
    clips = []
    for p in shard_paths(data_dir, split):
        if limit is not None and len(clips) >= limit:
            break
        clips.extend(read_shard(p))
    if limit is not None:
        if len(clips) < limit:
            raise ValueError(f"{data_dir}/{split}: {len(clips)} clips, fewer than the {limit} asked for")
        clips = clips[:limit]
    for i, clip in enumerate(clips):
        if rebalanced:
            clip.pool = rebalance(path_lengths(clip.flow), np.random.default_rng([seed, i]))
    return clips


def path_lengths(flow: np.ndarray) -> np.ndarray:
    return np.linalg.norm(np.diff(flow, axis=1), axis=-1).sum(axis=1)


def kmeans_1d(values: np.ndarray, k: int, iterations: int = 50) -> np.ndarray:
    """Cluster labels of 1-D ``values`` by k-means from evenly spaced quantile starts
    (deterministic, no library needed for one dimension)."""
    centres = np.quantile(values, (np.arange(k) + 0.5) / k)
    for _ in range(iterations):
        labels = np.abs(values[:, None] - centres[None]).argmin(axis=1)
        new = np.array([values[labels == j].mean() if np.any(labels == j) else centres[j] for j in range(k)])
        if np.allclose(new, centres):
            break
        centres = new
    return labels


def rebalance(lengths: np.ndarray, rng: np.random.Generator, clusters: int = 4, temperature: float = 1.0) -> np.ndarray:
    """The paper's scale rebalance: cluster the candidates by path length, then resample each
    cluster to n_max · softmax-weight ratio (never fewer than it has), so rare scales are
    drawn about as often as common ones. Returns a pool of candidate indices with repeats."""
    n = len(lengths)
    if n <= clusters:
        return np.arange(n)
    labels = kmeans_1d(lengths, clusters)
    members = [np.flatnonzero(labels == j) for j in range(clusters) if np.any(labels == j)]
    frac = np.array([len(m) for m in members]) / n
    weight = np.exp(frac / temperature)
    weight /= weight.sum()
    n_max = max(len(m) for m in members)
    pool = []
    for m, w in zip(members, weight):
        target = max(1, int(w / weight.max() * n_max))
        pool.append(rng.choice(m, target, replace=len(m) < target))
    return np.concatenate(pool)
