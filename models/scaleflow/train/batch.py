"""Samples stacked into the arrays one training step takes, with their grouping graphs."""

from typing import Any

import numpy as np

from .. import geometry
from .augment import Sample


def stack(samples: list[Sample], cfg: dict[str, Any]) -> dict[str, Any]:
    """A dict of batch-first arrays: scene, query, traj, ids, mask, and the graph's fields."""
    scene = np.stack([s.scene for s in samples])
    query = np.stack([s.query for s in samples])
    points = np.concatenate([scene[:, :, :3], query], axis=1)
    graph = geometry.stack(geometry.graphs(points, query.shape[1], cfg))
    return {
        "scene": scene,
        "query": query,
        "traj": np.stack([s.traj for s in samples]),
        "ids": np.stack([s.ids for s in samples]),
        "mask": np.stack([s.mask for s in samples]),
        "graph": graph.arrays(),
    }
