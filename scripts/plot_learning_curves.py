"""Learning curves of the shipped models as an SVG (no dependencies).

    python3 scripts/plot_learning_curves.py [OUT.svg]

Reads models/sle{6,8,12}-run/metrics.jsonl: the training success rate of the last episodes
(thin line) and the greedy evaluation success rate (dots) against environment steps.
"""

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
OUT = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "docs" / "img" / "learning_curves.svg"
COLORS = {6: "#1f77b4", 8: "#2ca02c", 12: "#d62728"}
W, H, ML, MR, MT, MB = 760, 380, 60, 120, 30, 50


def load(size):
    train, evals = [], []
    for line in (ROOT / "models" / f"sle{size}-run" / "metrics.jsonl").read_text().splitlines():
        d = json.loads(line)
        if d.get("type") == "episode":
            train.append((d["env_steps"], d["recent_success"]))
        elif d.get("type") == "eval" and d.get("kind") == "eval":
            evals.append((d["env_steps"], d["result"]["success_rate"]))
    return train, evals


def main():
    data = {s: load(s) for s in COLORS}
    xmax = max(max(x for x, _ in t + e) for t, e in data.values())
    xmax = (int(xmax / 100_000) + 1) * 100_000

    def sx(x):
        return ML + (W - ML - MR) * x / xmax

    def sy(y):
        return MT + (H - MT - MB) * (1 - y)

    out = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" '
        f'font-family="sans-serif" font-size="12">',
        f'<rect width="{W}" height="{H}" fill="white"/>',
    ]
    for k in range(6):
        y = k / 5
        out.append(
            f'<line x1="{ML}" x2="{W - MR}" y1="{sy(y):.1f}" y2="{sy(y):.1f}" stroke="#ddd"/>'
        )
        out.append(f'<text x="{ML - 8}" y="{sy(y) + 4:.1f}" text-anchor="end">{y:.1f}</text>')
    step = 100_000
    for x in range(0, xmax + 1, step):
        out.append(
            f'<text x="{sx(x):.1f}" y="{H - MB + 18}" text-anchor="middle">{x // 1000}k</text>'
        )
    out.append(
        f'<text x="{(ML + W - MR) / 2}" y="{H - 12}" text-anchor="middle">environment steps</text>'
    )
    out.append(
        f'<text x="16" y="{(MT + H - MB) / 2}" text-anchor="middle" '
        f'transform="rotate(-90 16 {(MT + H - MB) / 2})">success rate</text>'
    )
    for i, (size, (train, evals)) in enumerate(data.items()):
        c = COLORS[size]
        stride = max(1, len(train) // 400)
        pts = " ".join(f"{sx(x):.1f},{sy(y):.1f}" for x, y in train[::stride])
        out.append(
            f'<polyline points="{pts}" fill="none" stroke="{c}" stroke-width="1" opacity="0.6"/>'
        )
        for x, y in evals:
            out.append(f'<circle cx="{sx(x):.1f}" cy="{sy(y):.1f}" r="3.5" fill="{c}"/>')
        ly = MT + 20 + 22 * i
        out.append(f'<circle cx="{W - MR + 16}" cy="{ly - 4}" r="4" fill="{c}"/>')
        out.append(f'<text x="{W - MR + 26}" y="{ly}">L = {size} m</text>')
    out.append(
        f'<text x="{W - MR + 10}" y="{MT + 100}" font-size="10">line: training</text>'
        f'<text x="{W - MR + 10}" y="{MT + 114}" font-size="10">(last episodes)</text>'
        f'<text x="{W - MR + 10}" y="{MT + 128}" font-size="10">dots: greedy eval</text>'
    )
    out.append("</svg>")
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text("\n".join(out))
    print(OUT)


if __name__ == "__main__":
    main()
