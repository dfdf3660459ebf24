"""How a model's greedy policy fails in the SLE, and what a little exploration does to it.

    python scripts/greedy_cycles.py MODEL.safetensors [SLE_SIZE] [EPISODES]

Runs EPISODES episodes (held-out seeds 2,000,000,000 + j, as `tsd eval --sle-size L` uses)
with ε = 0, 0.02, 0.05 and 0.1 and prints the successes, the mean length and the commonest last
six actions of the failed episodes: a greedy policy caught in a cycle of in-place turns ends
its episodes in (3, 4, 3, 4, 3, 4) (actions: 0 forward, 1 forward-left, 2 forward-right, 3 turn
left, 4 turn right).
"""

from __future__ import annotations

import collections
import sys

import gymnasium as gym
import numpy as np
import tsd


def main() -> None:
    model = sys.argv[1]
    size = float(sys.argv[2]) if len(sys.argv) > 2 else 6.0
    episodes = int(sys.argv[3]) if len(sys.argv) > 3 else 50
    policy = tsd.Policy.load(model)
    env = gym.make("tsd/PushBox-v0", sle_size=size)
    rng = np.random.default_rng(0)
    for eps in (0.0, 0.02, 0.05, 0.1):
        wins, lengths, tails = 0, [], collections.Counter()
        for j in range(episodes):
            obs, _ = env.reset(seed=2_000_000_000 + j)
            actions: list[int] = []
            success = False
            for _ in range(1000):
                a = int(rng.integers(5)) if rng.random() < eps else policy.act(obs)
                actions.append(a)
                obs, reward, terminated, truncated, _ = env.step(a)
                if terminated or truncated:
                    success = terminated and reward > 0.5
                    break
            wins += success
            lengths.append(len(actions))
            if not success:
                tails[tuple(actions[-6:])] += 1
        print(
            f"eps {eps}: {wins}/{episodes} successes, mean length {np.mean(lengths):.0f}; "
            f"commonest last 6 actions of the failures: {tails.most_common(3)}"
        )


if __name__ == "__main__":
    main()
