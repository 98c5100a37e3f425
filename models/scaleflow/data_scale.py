"""Success against data scale: the table and plot of results/data-scale/ (`make data-scale`).

Reads what the other commands wrote and computes nothing of its own but the layout:
- ``DIR/sweep.csv`` and each point's ``config.json`` (``flowbench sweep sweeps/data-scale.yaml``):
  the closed-loop success of each point with its 95 % interval, and the weights it ran;
- ``train.json`` beside those weights (the training): how many clips it learned from, its best
  validation ADE and the step it was reached at;
- ``DIR/scores/<point>/score.json`` (``flowbench score`` on the dataset's test split): the offline
  ADE with its bootstrap interval.

Writes ``DIR/data-scale.md`` and ``DIR/data-scale.svg``. numpy-free, standard library only.
"""

import argparse
import csv
import json
import math
import os
from collections.abc import Callable
from typing import Any

# The paper's per-task columns worth a glance beside the total: the openings its ablation reads.
OPENINGS = ("safe-open", "drawer-open-pull", "drawer-open-grasp", "fridge-open-pull", "laptop-open")


class ReportError(Exception):
    """A missing or malformed input, named by its path."""


def _read_json(path: str) -> Any:
    try:
        with open(path) as f:
            return json.load(f)
    except FileNotFoundError:
        raise ReportError(f"{path}: missing") from None
    except json.JSONDecodeError as e:
        raise ReportError(f"{path}: not JSON ({e})") from None


def weights_of(run_dir: str) -> str:
    """The weights file a point's run evaluated, from its config.json's run.model."""
    path = os.path.join(run_dir, "config.json")
    model = _read_json(path).get("run", {}).get("model", "")
    kind, _, weights = model.partition(":")
    if kind != "baseline" or not weights:
        raise ReportError(f"{path}: run.model is {model!r}, not baseline:PATH")
    return weights


def point_row(sweep_row: dict[str, str], root: str, out_dir: str) -> dict[str, Any]:
    """One point of the study: its success from the sweep, its training, its offline score."""
    point = sweep_row["point"]
    weights = weights_of(os.path.join(out_dir, point))
    train = _read_json(os.path.join(root, os.path.dirname(weights), "train.json"))
    score = _read_json(os.path.join(out_dir, "scores", point, "score.json"))
    ade = score["overall"]["ade_cm"]
    return {
        "point": point,
        "weights": weights,
        "clips": int(train["train_clips"]),
        "steps": int(train["steps"]),
        "best_step": int(train["best_step"]),
        "val_ade_cm": float(train["best_val_ade_cm"]),
        "successes": int(sweep_row["successes"]),
        "trials": int(sweep_row["trials"]),
        "rate": float(sweep_row["rate"]),
        "ci": (float(sweep_row["ci_low"]), float(sweep_row["ci_high"])),
        "loop_ade_cm": float(sweep_row["ade_cm"]) if sweep_row.get("ade_cm") else None,
        "test_ade_cm": (float(ade["mean"]), float(ade["ci_low"]), float(ade["ci_high"])),
        "test_clips": int(score["overall"]["clips"]),
        "openings": {
            t: (int(sweep_row[f"{t}_successes"]), int(sweep_row[f"{t}_trials"])) for t in OPENINGS if f"{t}_trials" in sweep_row
        },
        "verdict": sweep_row.get("verdict") or "reference",
        "p": sweep_row.get("p") or "",
    }


def read_points(out_dir: str, root: str) -> list[dict[str, Any]]:
    path = os.path.join(out_dir, "sweep.csv")
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
    except FileNotFoundError:
        raise ReportError(f"{path}: missing (run `flowbench sweep sweeps/data-scale.yaml --out {out_dir}` first)") from None
    if not rows:
        raise ReportError(f"{path}: no points")
    points = [point_row(r, root, out_dir) for r in rows]
    return sorted(points, key=lambda p: p["clips"])


def table(points: list[dict[str, Any]]) -> str:
    head = ["training clips", "success", "95% CI", *OPENINGS]
    head += ["offline ADE, test (cm)", "best val ADE (cm) @ step", "in-loop ADE (cm)", "vs all clips"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for p in points:
        lo, hi = p["ci"]
        mean, alo, ahi = p["test_ade_cm"]
        openings = [f"{s}/{n}" for s, n in (p["openings"].get(t, (0, 0)) for t in OPENINGS)]
        vs = p["verdict"] if not p["p"] else f"{p['verdict']}, p = {float(p['p']):.2g}"
        loop = f"{p['loop_ade_cm']:.2f}" if p["loop_ade_cm"] is not None else "—"
        cells = [
            f"{p['clips']:,}",
            f"**{p['successes']}/{p['trials']}** ({100 * p['rate']:.0f}%)",
            f"[{100 * lo:.0f}%, {100 * hi:.0f}%]",
            *openings,
            f"{mean:.2f} [{alo:.2f}, {ahi:.2f}]",
            f"{p['val_ade_cm']:.2f} @ {p['best_step']:,}",
            loop,
            vs,
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _log_x(clips: float, lo: float, hi: float, x0: float, w: float) -> float:
    return x0 + (math.log10(clips) - math.log10(lo)) / max(math.log10(hi) - math.log10(lo), 1e-9) * w


def _panel(
    points: list[dict[str, Any]],
    y0: float,
    title: str,
    value: Callable[[dict[str, Any]], float],
    band: Callable[[dict[str, Any]], tuple[float, float]],
    ymax: float,
    unit: str,
) -> str:
    """One panel against log(clips): a marker per point, its interval as a whisker."""
    x0, w, h = 80, 560, 170
    lo, hi = points[0]["clips"] / 1.5, points[-1]["clips"] * 1.5
    fy = lambda v: y0 + h - v / ymax * h  # noqa: E731
    out = [
        f'<text x="{x0}" y="{y0 - 8}" font-size="13">{title}</text>',
        f'<rect x="{x0}" y="{y0}" width="{w}" height="{h}" fill="none" stroke="#999"/>',
        f'<text x="{x0 - 6}" y="{y0 + 10}" font-size="10" text-anchor="end">{ymax:g}{unit}</text>',
        f'<text x="{x0 - 6}" y="{y0 + h}" font-size="10" text-anchor="end">0{unit}</text>',
    ]
    line = []
    for p in points:
        x = _log_x(p["clips"], lo, hi, x0, w)
        v, (blo, bhi) = value(p), band(p)
        line.append(f"{x:.1f},{fy(v):.1f}")
        out.append(f'<line x1="{x:.1f}" x2="{x:.1f}" y1="{fy(blo):.1f}" y2="{fy(bhi):.1f}" stroke="#555"/>')
        out.append(f'<circle cx="{x:.1f}" cy="{fy(v):.1f}" r="4" fill="#1f77b4"/>')
        out.append(f'<text x="{x:.1f}" y="{y0 + h + 14}" font-size="10" text-anchor="middle">{p["clips"]:,}</text>')
    out.append(f'<polyline fill="none" stroke="#1f77b4" stroke-width="1.5" points="{" ".join(line)}"/>')
    return "".join(out)


def plot(points: list[dict[str, Any]], path: str, paper_rate: float | None = None) -> None:
    top = _panel(
        points,
        40,
        "closed-loop success (18 tasks × 10, MuJoCo), 95% CI",
        lambda p: 100 * p["rate"],
        lambda p: (100 * p["ci"][0], 100 * p["ci"][1]),
        100,
        "%",
    )
    if paper_rate is not None:
        y = 40 + 170 - paper_rate * 170
        top += f'<line x1="80" x2="640" y1="{y:.1f}" y2="{y:.1f}" stroke="#d62728" stroke-dasharray="4 3"/>'
        top += (
            f'<text x="636" y="{y - 4:.1f}" font-size="10" text-anchor="end" fill="#d62728">'
            f"paper, real robot: {100 * paper_rate:.0f}%</text>"
        )
    ymax = max(p["test_ade_cm"][2] for p in points) * 1.2
    bottom = _panel(
        points,
        280,
        "offline ADE on the test split (cm), 95% bootstrap CI",
        lambda p: p["test_ade_cm"][0],
        lambda p: p["test_ade_cm"][1:],
        round(ymax, 1) or 1,
        "",
    )
    label = '<text x="360" y="490" font-size="11" text-anchor="middle">training clips (log scale)</text>'
    head = '<svg xmlns="http://www.w3.org/2000/svg" width="700" height="500" font-family="sans-serif">'
    svg = f"{head}{top}{bottom}{label}</svg>\n"
    with open(path, "w") as f:
        f.write(svg)


def write(out_dir: str, root: str) -> list[dict[str, Any]]:
    points = read_points(out_dir, root)
    steps = sorted({p["steps"] for p in points})
    md = [
        "# Success against data scale",
        "",
        "The learned baseline's full recipe trained on nested subsets of the reference dataset's training clips, "
        f"{' / '.join(f'{s:,}' for s in steps)} steps of 32 clips each, seed 0; "
        "each evaluated closed loop on all 18 tasks × 10 trials "
        "(MuJoCo, seed 0) and offline on the test split. Made by `make data-scale`; "
        "`vs all clips` is the sweep's paired McNemar test against the model trained on every clip.",
        "",
        table(points),
        "",
        "![success and offline ADE against the number of training clips](data-scale.svg)",
        "",
    ]
    with open(os.path.join(out_dir, "data-scale.md"), "w") as f:
        f.write("\n".join(md))
    plot(points, os.path.join(out_dir, "data-scale.svg"), paper_rate=146 / 180)
    return points


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dir", required=True, help="the study's folder: the sweep's --out, with scores/<point>/score.json")
    ap.add_argument("--root", default=".", help="the project root the runs' weights paths are relative to")
    args = ap.parse_args(argv)
    try:
        points = write(args.dir, args.root)
    except ReportError as e:
        raise SystemExit(f"data-scale: {e}")
    for p in points:
        print(f"{p['clips']:>6} clips: {p['successes']}/{p['trials']}, offline ADE {p['test_ade_cm'][0]:.2f} cm")


if __name__ == "__main__":
    main()
