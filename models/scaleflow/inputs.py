"""A cloud as the network reads it: centred on the query points' mean (the paper's frame), RGB
normalised, the instruction as word ids, and the grouping graph."""

import numpy as np

from . import geometry, network, text


def colour(rgb: np.ndarray) -> np.ndarray:
    return (rgb - network.RGB_MEAN) / network.RGB_STD


def prepare(
    scene_xyz: np.ndarray, scene_rgb: np.ndarray, query: np.ndarray, instruction: str, vocab: list[str], cfg: network.Config
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, list[np.ndarray], np.ndarray]:
    """(scene (N, 6), query (Q, 3), ids, mask, graph arrays, centre): float32, centred."""
    centre = query.mean(axis=0)
    xyz = (scene_xyz - centre).astype(np.float32)
    q = (query - centre).astype(np.float32)
    scene = np.concatenate([xyz, colour(scene_rgb.astype(np.float32))], axis=1)
    ids, mask = text.encode(instruction, vocab)
    graph = geometry.graphs(np.concatenate([xyz, q])[None], len(q), cfg)[0]
    return scene, q, ids, mask, graph.arrays(), centre
