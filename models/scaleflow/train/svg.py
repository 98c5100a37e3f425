"""The loss curve as a small standalone SVG: training loss (log scale) above, validation ADE
below, against the step."""

import math
from collections.abc import Sequence

# A curve: (step, value) pairs.
Points = Sequence[tuple[float, float]]


def polyline(points: Points, x0: float, y0: float, w: float, h: float, xmax: float, ymin: float, ymax: float, log: bool) -> str:
    def fy(v: float) -> float:
        if log:
            v, lo, hi = math.log10(max(v, 1e-9)), math.log10(ymin), math.log10(ymax)
        else:
            lo, hi = ymin, ymax
        return y0 + h - (v - lo) / max(hi - lo, 1e-12) * h

    return " ".join(f"{x0 + x / max(xmax, 1) * w:.1f},{fy(y):.1f}" for x, y in points)


def panel(title: str, points: Points, y0: float, xmax: float, log: bool, colour: str, unit: str) -> str:
    if not points:
        return ""
    ys = [y for _, y in points]
    ymin, ymax = min(ys), max(ys)
    if ymin == ymax:
        ymax = ymin * 1.1 + 1e-6
    x0, w, h = 70, 600, 150
    line = polyline(points, x0, y0, w, h, xmax, ymin, ymax, log)
    return (
        f'<text x="{x0}" y="{y0 - 8}" font-size="13">{title}</text>'
        f'<rect x="{x0}" y="{y0}" width="{w}" height="{h}" fill="none" stroke="#999"/>'
        f'<text x="{x0 - 6}" y="{y0 + 10}" font-size="10" text-anchor="end">{ymax:.3g}{unit}</text>'
        f'<text x="{x0 - 6}" y="{y0 + h}" font-size="10" text-anchor="end">{ymin:.3g}{unit}</text>'
        f'<text x="{x0 + w}" y="{y0 + h + 14}" font-size="10" text-anchor="end">step {xmax}</text>'
        f'<polyline fill="none" stroke="{colour}" stroke-width="1.5" points="{line}"/>'
    )


def loss_curve(path: str, title: str, train: Points, val: Points) -> None:
    """``train`` and ``val``: lists of (step, value); val ADE in cm."""
    xmax = max([s for s, _ in train] + [s for s, _ in val] + [1])
    body = panel(f"{title}: training loss (log)", train, 40, xmax, True, "#1f77b4", "")
    body += panel("validation ADE", val, 250, xmax, False, "#d62728", " cm")
    svg = f'<svg xmlns="http://www.w3.org/2000/svg" width="700" height="440" font-family="sans-serif">{body}</svg>\n'
    with open(path, "w") as f:
        f.write(svg)
