"""A model's greedy successes on several blocks of 100 SLE episodes.

    python scripts/seed_blocks.py MODEL.safetensors [SLE_SIZE]

The blocks start at seeds 1,000,000 (the trainer's first evaluation), 2,000,000 (its final
test), 3,000,000, 4,000,000 and 2,000,000,000 (`tsd eval --sle-size L`'s held-out set), so the
spread between them shows how much one evaluation of 100 episodes can move for one network.
"""

from __future__ import annotations

import sys

import gymnasium as gym
import numpy as np
import tsd
from greedy_cycles import HELD_OUT, episode

BASES = (1_000_000, 2_000_000, 3_000_000, 4_000_000, HELD_OUT)


def main() -> None:
    policy = tsd.Policy.load(sys.argv[1])
    size = float(sys.argv[2]) if len(sys.argv) > 2 else 6.0
    env = gym.make("tsd/PushBox-v0", sle_size=size)
    rng = np.random.default_rng(0)
    for base in BASES:
        wins = sum(episode(env, policy, base + j, 0.0, rng)[1] for j in range(100))
        print(f"seeds {base}..{base + 99}: {wins}/100")


if __name__ == "__main__":
    main()
