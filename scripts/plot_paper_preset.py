"""The paper preset's learning curves as an SVG (no dependencies).

    python3 scripts/plot_paper_preset.py [OUT.svg]

Three panels against training episodes: the success rate of the last 100 training episodes
(and the greedy evaluations, dots), the mean Q of the chosen actions and the TD loss (both on a
log scale), for each run folder's metrics.jsonl listed in RUNS.
"""

import json
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
OUT = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "docs" / "img" / "paper_preset.svg"
RUNS = [
    (
        "target every 32 iterations (diverges)",
        ROOT / "docs/data/paper_preset/iter32.jsonl",
        "#d62728",
    ),
    (
        "target every 32 iterations, learning from 50k steps",
        ROOT / "docs/data/paper_preset/iter32_start50k.jsonl",
        "#ff7f0e",
    ),
    (
        "target every 32 episodes (the preset), ε over 2000 episodes",
        ROOT / "models/paper6-run/metrics.jsonl",
        "#1f77b4",
    ),
    (
        "the preset, ε over 500 episodes",
        ROOT / "docs/data/paper_preset/eps500_seed0.jsonl",
        "#2ca02c",
    ),
    (
        "the preset, ε over 500 episodes, double DQN",
        ROOT / "docs/data/paper_preset/eps500_ddqn_seed0.jsonl",
        "#9467bd",
    ),
    (
        "ε over 500, target every round, Huber (diverges)",
        ROOT / "docs/data/paper_preset/eps500_target200_huber_seed0.jsonl",
        "#8c564b",
    ),
    (
        "ε over 500, double DQN + 3-step",
        ROOT / "docs/data/paper_preset/eps500_ddqn_nstep3_seed0.jsonl",
        "#e377c2",
    ),
    (
        "ε over 1000, 20 iterations per episode",
        ROOT / "docs/data/paper_preset/eps1000_iters20_seed0.jsonl",
        "#17becf",
    ),
    (
        "the preset with half the episodes greedy",
        ROOT / "docs/data/paper_preset/greedy50_seed0.jsonl",
        "#bcbd22",
    ),
]
W, PH, ML, MR, MT, GAP = 760, 170, 70, 20, 40, 45


def load(path):
    rows, evals = [], []
    for line in path.read_text().splitlines():
        d = json.loads(line)
        if d.get("type") == "episode":
            rows.append(d)
        elif d.get("type") == "eval" and d.get("kind") == "eval":
            evals.append((d["episodes"], d["result"]["success_rate"]))
    return rows, evals


def main():
    data = [(name, *load(p), c) for name, p, c in RUNS if p.exists()]
    max_ep = max(r[-1]["episodes"] for _, r, _, _ in data if r)
    panels = [
        (
            "training success (last 100) and evaluations",
            lambda d: d["recent_success"],
            False,
            (0.0, 1.0),
        ),
        ("mean Q of the chosen actions", lambda d: d["mean_q"], True, None),
        ("TD loss", lambda d: d["loss"], True, None),
    ]
    legend_rows = (len(data) + 1) // 2
    H = MT + len(panels) * (PH + GAP) + 40 + 16 * legend_rows
    out = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" font-family="sans-serif" font-size="11">',
        f'<rect width="{W}" height="{H}" fill="white"/>',
    ]

    def x(e):
        return ML + (W - ML - MR) * e / max_ep

    for k, (title, f, log, rng) in enumerate(panels):
        top = MT + k * (PH + GAP)
        vals = [f(d) for _, rows, _, _ in data for d in rows if f(d) > 0 or not log]
        if log:
            lo, hi = math.log10(max(min(vals), 1e-9)), math.log10(max(vals))
            lo, hi = math.floor(lo), math.ceil(hi)

            def t(v):
                return math.log10(max(v, 10**lo))
        else:
            lo, hi = rng

            def t(v):
                return v

        def y(v):
            return top + PH - PH * (t(v) - lo) / max(hi - lo, 1e-9)

        out.append(f'<text x="{ML}" y="{top - 8}" font-weight="bold">{title}</text>')
        out.append(
            f'<rect x="{ML}" y="{top}" width="{W - ML - MR}" height="{PH}" fill="none" stroke="#999"/>'
        )
        ticks = (
            range(int(lo), int(hi) + 1, max(1, (int(hi) - int(lo)) // 5)) if log else [0, 0.5, 1.0]
        )
        for tv in ticks:
            v = 10**tv if log else tv
            label = f"1e{tv}" if log else f"{tv:g}"
            out.append(f'<text x="{ML - 6}" y="{y(v) + 4:.1f}" text-anchor="end">{label}</text>')
            out.append(
                f'<line x1="{ML}" x2="{W - MR}" y1="{y(v):.1f}" y2="{y(v):.1f}" stroke="#eee"/>'
            )
        for _, rows, evals, c in data:
            pts = " ".join(
                f"{x(d['episodes']):.1f},{y(f(d)):.1f}" for d in rows if f(d) > 0 or not log
            )
            out.append(f'<polyline points="{pts}" fill="none" stroke="{c}" stroke-width="1.2"/>')
            if k == 0:
                for e, s in evals:
                    out.append(f'<circle cx="{x(e):.1f}" cy="{y(s):.1f}" r="3.5" fill="{c}"/>')
    base = MT + len(panels) * (PH + GAP) - GAP + 18
    for e in range(0, max_ep + 1, max(100, (max_ep // 8) // 100 * 100)):
        out.append(f'<text x="{x(e):.1f}" y="{base}" text-anchor="middle">{e}</text>')
    out.append(
        f'<text x="{(W + ML) / 2}" y="{base + 16}" text-anchor="middle">training episodes (L = 6 m, seed 0)</text>'
    )
    # The legend: two columns, as many rows as needed, below the axis label.
    for i, (name, _, _, c) in enumerate(data):
        lx = 10 + (i % 2) * (W // 2)
        ly = base + 26 + (i // 2) * 16
        out.append(f'<rect x="{lx}" y="{ly}" width="10" height="10" fill="{c}"/>')
        out.append(f'<text x="{lx + 14}" y="{ly + 9}">{name}</text>')
    out.append("</svg>")
    OUT.write_text("\n".join(out))
    print(OUT)


if __name__ == "__main__":
    main()
