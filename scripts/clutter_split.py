"""Where a model fails in the clutter SLE: episodes split by where the box starts.

    python scripts/clutter_split.py MODEL.safetensors [SLE_SIZE] [EPISODES]
        [--robot NAME] [--model-env]

Runs EPISODES greedy episodes (held-out seeds 2,000,000,000 + j, as `tsd eval --sle-size L`
uses) of the `buildings_clutter` SLE and prints successes and collisions for three kinds of
episode:

- ``under table``: the box starts under the first table (the regime does that in half of the
  episodes whose first table can hold the object: its centre within 3 cm of the table's,
  crates/tsd-sim/src/building_sle.rs), so it must leave between two legs;
- ``legs elsewhere``: the layout has furniture but the box does not start under it;
- ``no legs``: a layout with no room for furniture (a narrow corridor).

``--robot`` picks the robot profile (default: the paper's); ``--model-env`` runs the model's
own training environment (its robot, objects drawn, sensing, lidar sectors) in the clutter
regime. The table is what models/README.md cites ("The any family").
"""

from __future__ import annotations

import argparse
import json

import gymnasium as gym
import numpy as np
import tsd

HELD_OUT = 2_000_000_000
#: The generator puts an under-table box within 3 cm of the table's centre; 6 cm leaves room
#: for the legs' centroid (legs are squares or octagons) without reaching any other start.
UNDER_TABLE_M = 0.06
KINDS = ("under table", "legs elsewhere", "no legs")


def start_kind(env: gym.Env, box_pos: np.ndarray) -> str:
    """Which of ``KINDS`` the episode just reset is."""
    m = env.unwrapped.native.map
    names = list(m.obstacle_names)
    table = [
        np.mean(np.asarray(p, dtype=np.float64), axis=0)
        for name, p in zip(names, m.obstacles, strict=True)
        if name.startswith("table 0 leg")
    ]
    if len(table) == 4 and np.linalg.norm(np.mean(table, axis=0) - box_pos) < UNDER_TABLE_M:
        return "under table"
    return "legs elsewhere" if any(" leg " in n for n in names) else "no legs"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("model")
    ap.add_argument("sle_size", nargs="?", type=float, default=12.0)
    ap.add_argument("episodes", nargs="?", type=int, default=200)
    ap.add_argument("--robot", default=None)
    ap.add_argument("--model-env", action="store_true")
    a = ap.parse_args()
    policy = tsd.Policy.load(a.model)
    if a.model_env:
        cfg = json.loads(policy.env_config)
        cfg["sle_regime"] = "buildings_clutter"
        env = gym.make("tsd/PushBox-v0", sle_size=a.sle_size, config=cfg)
    else:
        kw = {"robot": a.robot} if a.robot else {}
        env = gym.make("tsd/PushBox-v0", sle_size=a.sle_size, sle_regime="buildings_clutter", **kw)
    counts = {k: [0, 0, 0] for k in KINDS}  # successes, episodes, collisions
    for j in range(a.episodes):
        obs, info = env.reset(seed=HELD_OUT + j)
        kind = start_kind(env, np.asarray(info["box_pos"], dtype=np.float64))
        while True:
            obs, _, terminated, truncated, info = env.step(int(policy.act(obs)))
            if terminated or truncated:
                break
        c = counts[kind]
        c[0] += bool(info["is_success"])
        c[1] += 1
        c[2] += info["end_reason"] == "collision"
    total = [sum(c[i] for c in counts.values()) for i in range(3)]
    print("| start | successes / episodes | rate | collisions |")
    print("|---|---|---|---|")
    for kind, (w, n, col) in [*counts.items(), ("all", total)]:
        rate = f"{w / n:.2f}" if n else "-"
        print(f"| {kind} | {w}/{n} | {rate} | {col} |")


if __name__ == "__main__":
    main()
