"""A training run's checkpoint: everything the loop needs to go on from step k exactly as an
uninterrupted run would (parameters, optimiser state, the kept best, the curves, the clocks),
and the run's identity, so a checkpoint is never resumed into a different run."""

import hashlib
import json
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

FILE = "checkpoint.npz"


class CheckpointError(ValueError):
    pass


def data_fingerprint(paths: Sequence[str]) -> str:
    """sha256 of the shards' bytes, in order: a resumed run must read the very same clips."""
    h = hashlib.sha256()
    for p in paths:
        h.update(os.path.basename(p).encode())
        with open(p, "rb") as f:
            for chunk in iter(lambda: f.read(1 << 22), b""):
                h.update(chunk)
    return h.hexdigest()


@dataclass
class Progress:
    """The loop's state besides the parameters and optimiser state."""

    step: int = 0  # steps done
    history: list[dict[str, float]] = field(default_factory=list)
    validation: list[dict[str, float]] = field(default_factory=list)
    best_ade: float = float("inf")
    best_step: int = -1
    best_params: dict[str, np.ndarray] | None = None
    clocks: dict[str, float] = field(
        default_factory=lambda: {
            "seconds": 0.0,
            "compute_s": 0.0,
            "batch_wait_s": 0.0,
            "batch_make_s": 0.0,
            "validation_s": 0.0,
            "compile_s": 0.0,
        }
    )
    sessions: int = 0


def save(path: str, identity: dict[str, Any], params: dict[str, jax.Array], opt_state: Any, progress: Progress) -> None:
    """Written to a temporary file and renamed, so a kill mid-write leaves the last checkpoint."""
    arrays = {"param/" + k: np.asarray(v) for k, v in params.items()}
    for i, leaf in enumerate(jax.tree_util.tree_leaves(opt_state)):
        arrays[f"opt/{i:04d}"] = np.asarray(leaf)
    for k, v in (progress.best_params or {}).items():
        arrays["best/" + k] = np.asarray(v)
    doc = {
        "identity": identity,
        "step": progress.step,
        "history": progress.history,
        "validation": progress.validation,
        "best_ade": progress.best_ade,
        "best_step": progress.best_step,
        "clocks": progress.clocks,
        "sessions": progress.sessions,
    }
    arrays["state"] = np.array(json.dumps(doc, sort_keys=True))
    tmp = path + ".tmp"
    with open(tmp, "wb") as f:
        np.savez(f, **arrays)
    os.replace(tmp, path)


def load(path: str, identity: dict[str, Any], opt_template: Any) -> tuple[dict[str, jax.Array], Any, Progress]:
    """(params, opt_state, progress) from ``path``; a checkpoint of another run says how it differs."""
    with np.load(path, allow_pickle=False) as f:
        doc = json.loads(str(f["state"]))
        if doc["identity"] != identity:
            differ = sorted(k for k in set(identity) | set(doc["identity"]) if identity.get(k) != doc["identity"].get(k))
            raise CheckpointError(
                f"{path}: a checkpoint of another run (it differs in {', '.join(differ)}); remove it or pass --fresh"
            )
        params = {k[len("param/") :]: jnp.asarray(f[k]) for k in f.files if k.startswith("param/")}
        best = {k[len("best/") :]: f[k] for k in f.files if k.startswith("best/")}
        leaves = [jnp.asarray(f[k]) for k in sorted(k for k in f.files if k.startswith("opt/"))]
    treedef = jax.tree_util.tree_structure(opt_template)
    if treedef.num_leaves != len(leaves):
        raise CheckpointError(f"{path}: {len(leaves)} optimiser arrays, this optimiser has {treedef.num_leaves}")
    progress = Progress(
        doc["step"],
        doc["history"],
        doc["validation"],
        doc["best_ade"],
        doc["best_step"],
        best or None,
        doc["clocks"],
        doc["sessions"],
    )
    return params, jax.tree_util.tree_unflatten(treedef, leaves), progress
