"""``python -m scaleflow.train --data DIR --out DIR [--variant full] [--steps N] [--seed S]``
(run from models/; ``make train`` does it for the four variants). A run resumes from
OUT/checkpoint.npz when one is there, and a finished run is not trained again."""

import argparse
import sys

from .augment import VARIANTS
from .loop import Run, train


def main(argv: list[str] | None = None) -> int | None:
    ap = argparse.ArgumentParser(prog="python -m scaleflow.train", description=__doc__)
    ap.add_argument("--data", required=True, help="a flowbench export (make dataset: data/reference)")
    ap.add_argument("--out", required=True, help="folder for weights.npz, train.json and loss.svg")
    ap.add_argument("--variant", default="full", choices=sorted(VARIANTS))
    ap.add_argument("--steps", type=int, default=1200)
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--eval-every", type=int, default=100)
    ap.add_argument("--lr", type=float, default=1e-3)
    ap.add_argument("--checkpoint-every", type=int, default=250, help="steps between checkpoints (OUT/checkpoint.npz)")
    ap.add_argument("--stop-after", type=int, default=None, help="checkpoint and stop after this many steps in this process")
    ap.add_argument("--train-clips", type=int, default=None, help="train on the first N training clips (the data-scale study)")
    ap.add_argument("--fresh", action="store_true", help="ignore a checkpoint or finished run in OUT and start again")
    args = ap.parse_args(argv)
    counts = {
        "--steps": args.steps,
        "--batch": args.batch,
        "--eval-every": args.eval_every,
        "--checkpoint-every": args.checkpoint_every,
        "--stop-after": args.stop_after,
        "--train-clips": args.train_clips,
    }
    for flag, value in counts.items():
        if value is not None and value < 1:
            ap.error(f"{flag} must be >= 1, got {value}")
    run = Run(
        args.data,
        args.out,
        VARIANTS[args.variant],
        args.variant,
        args.steps,
        args.batch,
        args.seed,
        args.eval_every,
        args.lr,
        args.checkpoint_every,
        args.train_clips,
    )
    try:
        train(run, stop_after=args.stop_after, fresh=args.fresh)
    except (FileNotFoundError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
