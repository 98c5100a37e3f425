"""The point-set indices the network groups by: farthest-point sampling, k nearest neighbours and
3-NN interpolation weights. Always numpy: indices are not differentiated, and computing them here
for both training and inference means the two cannot disagree on which points are grouped."""

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial import cKDTree


def farthest_points(points: np.ndarray, m: int) -> np.ndarray:
    """Indices of ``m`` farthest-point samples of each cloud in ``points`` (B, N, 3), starting at
    index 0 as PointNet++'s sampler does. Returns (B, min(m, N)) int32."""
    b, n, _ = points.shape
    m = min(m, n)
    # One contiguous (B, N) row per axis: the inner loop is three fused passes, not a (B, N, 3) temporary.
    x, y, z = (np.ascontiguousarray(points[..., i], dtype=np.float32) for i in range(3))
    idx = np.zeros((b, m), dtype=np.int32)
    nearest_sq = np.full((b, n), np.inf, dtype=np.float32)
    rows = np.arange(b)
    d, t = np.empty((b, n), np.float32), np.empty((b, n), np.float32)
    for i in range(1, m):
        last = idx[:, i - 1]
        np.subtract(x, x[rows, last][:, None], out=d)
        np.multiply(d, d, out=d)
        np.subtract(y, y[rows, last][:, None], out=t)
        d += t * t
        np.subtract(z, z[rows, last][:, None], out=t)
        d += t * t
        np.minimum(nearest_sq, d, out=nearest_sq)
        idx[:, i] = nearest_sq.argmax(axis=1)
    return idx


def nearest(points: np.ndarray, targets: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Indices (len(targets), k) int32 of the ``k`` points of ``points`` nearest each target, and
    their distances; fewer points than ``k`` repeat the farthest one."""
    k_eff = min(k, len(points))
    dist, idx = cKDTree(points).query(targets, k=k_eff)
    dist, idx = dist.reshape(len(targets), k_eff), idx.reshape(len(targets), k_eff)
    if k_eff < k:
        pad = k - k_eff
        idx = np.concatenate([idx, np.repeat(idx[:, -1:], pad, axis=1)], axis=1)
        dist = np.concatenate([dist, np.repeat(dist[:, -1:], pad, axis=1)], axis=1)
    return idx.astype(np.int32), dist.astype(np.float32)


def interpolation(sources: np.ndarray, targets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """3-NN inverse-distance weights from ``sources`` to ``targets``: indices (T, 3) and weights
    (T, 3) summing to 1, PointNet++'s feature propagation rule."""
    idx, dist = nearest(sources, targets, 3)
    w = 1.0 / (dist + 1e-8)
    return idx, (w / w.sum(axis=1, keepdims=True)).astype(np.float32)


@dataclass
class Graph:
    """One cloud's grouping: level-1 centres and their neighbours among all points, level-2
    centres (indices into level 1) and their neighbours among level 1, and each query's 3-NN
    interpolation from both levels."""

    centres1: np.ndarray
    neighbours1: np.ndarray
    centres2: np.ndarray
    neighbours2: np.ndarray
    interp1_idx: np.ndarray
    interp1_w: np.ndarray
    interp2_idx: np.ndarray
    interp2_w: np.ndarray

    FIELDS = ("centres1", "neighbours1", "centres2", "neighbours2", "interp1_idx", "interp1_w", "interp2_idx", "interp2_w")

    def arrays(self) -> list[np.ndarray]:
        return [getattr(self, f) for f in self.FIELDS]


def graphs(points: np.ndarray, n_query: int, cfg: dict[str, Any]) -> list[Graph]:
    """The [`Graph`] of each cloud in ``points`` (B, N, 3), whose last ``n_query`` rows are the
    query points. Farthest-point sampling runs over scene and queries together, as the paper's."""
    c1 = farthest_points(points, cfg["centres1"])
    level1 = np.take_along_axis(points, c1[..., None].astype(np.int64), axis=1)
    c2 = farthest_points(level1, cfg["centres2"])
    out = []
    for b in range(len(points)):
        l1 = level1[b]
        l2 = l1[c2[b]]
        queries = points[b, -n_query:]
        i1, w1 = interpolation(l1, queries)
        i2, w2 = interpolation(l2, queries)
        out.append(Graph(c1[b], nearest(points[b], l1, cfg["k"])[0], c2[b], nearest(l1, l2, cfg["k"])[0], i1, w1, i2, w2))
    return out


def stack(graph_list: list[Graph]) -> Graph:
    """The graphs of a batch as one array per field, batch first."""
    return Graph(*[np.stack([getattr(g, f) for g in graph_list]) for f in Graph.FIELDS])
