"""Weights on disk: one ``.npz`` (loaded with ``allow_pickle=False``, so a file cannot run code),
holding every parameter, the vocabulary and the network config as JSON."""

import json
import os
from typing import Any

import numpy as np

from . import network


def save(
    path: str | os.PathLike[str],
    params: network.Params,
    cfg: network.Config,
    vocab: list[str],
    meta: dict[str, Any] | None = None,
) -> None:
    arrays = {"param/" + k: np.asarray(v, dtype=np.float32) for k, v in params.items()}
    arrays["vocabulary"] = np.array(vocab)
    arrays["config"] = np.array(json.dumps(cfg, sort_keys=True))
    arrays["meta"] = np.array(json.dumps(meta or {}, sort_keys=True))
    np.savez(path, **arrays)


class WeightsError(ValueError):
    pass


def load(path: str | os.PathLike[str]) -> tuple[dict[str, np.ndarray], network.Config, list[str], dict[str, Any]]:
    """(params, cfg, vocab, meta) from ``path``; a file that is not this network's says why."""
    with np.load(path, allow_pickle=False) as f:
        names = set(f.files)
        if "config" not in names or "vocabulary" not in names:
            raise WeightsError(f"{path}: not a ScaleFlow weights file (no config or vocabulary)")
        cfg = {**network.DEFAULT_CONFIG, **json.loads(str(f["config"]))}
        vocab = [str(w) for w in f["vocabulary"]]
        params = {k[len("param/") :]: f[k] for k in names if k.startswith("param/")}
        meta = json.loads(str(f["meta"])) if "meta" in names else {}
    expected = network.shapes(cfg, len(vocab))
    for name, shape in expected.items():
        if name not in params:
            raise WeightsError(f"{path}: parameter {name} missing")
        if params[name].shape != tuple(shape):
            raise WeightsError(f"{path}: parameter {name} has shape {params[name].shape}, expected {tuple(shape)}")
    return params, cfg, vocab, meta
