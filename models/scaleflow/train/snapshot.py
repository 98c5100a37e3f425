"""``python -m scaleflow.train.snapshot --run OUT --data DIR --to FILE``: the best weights so far of
an unfinished training (its ``checkpoint.npz``) as a weights file, for a look at a long training
in the closed loop before it ends (``flowbench run --model baseline:FILE``)."""

import argparse
import json
import os
import sys

import numpy as np

from .. import network, text, weights
from . import checkpoint, clips


def instructions(data_dir: str) -> list[str]:
    """Every training clip's instruction, read without loading the clips' arrays."""
    out = []
    for path in clips.shard_paths(data_dir, "train"):
        with np.load(path, allow_pickle=False) as d:
            out.extend(str(s) for s in d["instruction"])
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m scaleflow.train.snapshot", description=__doc__)
    ap.add_argument("--run", required=True, help="the training's --out folder (holding checkpoint.npz)")
    ap.add_argument("--data", required=True, help="the training's --data")
    ap.add_argument("--to", required=True, help="the weights file to write")
    args = ap.parse_args(argv)
    path = os.path.join(args.run, checkpoint.FILE)
    if not os.path.isfile(path):
        print(f"error: {path}: no checkpoint (the training has finished, or not reached its first)", file=sys.stderr)
        return 2
    with np.load(path, allow_pickle=False) as f:
        state = json.loads(str(f["state"]))
        best = {k[len("best/") :]: f[k] for k in f.files if k.startswith("best/")}
    if not best:
        print(f"error: {path}: no validated weights yet (before the first validation)", file=sys.stderr)
        return 2
    meta = {**state["identity"], "snapshot_of_step": state["step"]}
    meta.update(best_step=state["best_step"], best_val_ade_cm=state["best_ade"])
    weights.save(args.to, best, dict(network.DEFAULT_CONFIG), text.vocabulary(instructions(args.data)), meta)
    said = f"validation ADE {state['best_ade']:.2f} cm at step {state['best_step']} of {state['step']}"
    print(f"{args.to}: the best weights of {path} ({said})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
