"""``python -m scaleflow.train --data DIR --out DIR [--variant full] [--steps N] [--seed S]``
(run from models/; ``make train`` does it for the four variants)."""

import argparse
import sys

from .loop import train
from .augment import VARIANTS


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m scaleflow.train", description=__doc__)
    ap.add_argument("--data", required=True, help="a flowbench export (make dataset: data/reference)")
    ap.add_argument("--out", required=True, help="folder for weights.npz, train.json and loss.svg")
    ap.add_argument("--variant", default="full", choices=sorted(VARIANTS))
    ap.add_argument("--steps", type=int, default=1200)
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--eval-every", type=int, default=100)
    ap.add_argument("--lr", type=float, default=1e-3)
    args = ap.parse_args(argv)
    for flag, value in (("--steps", args.steps), ("--batch", args.batch), ("--eval-every", args.eval_every)):
        if value < 1:
            ap.error(f"{flag} must be >= 1, got {value}")
    train(args.data, args.out, VARIANTS[args.variant], args.variant, args.steps, args.batch, args.seed, args.eval_every, args.lr)


if __name__ == "__main__":
    sys.exit(main())
