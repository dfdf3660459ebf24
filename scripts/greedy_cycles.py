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

HELD_OUT = 2_000_000_000


def setup(default_episodes: int) -> tuple[tsd.Policy, gym.Env, int]:
    """The policy, the SLE env and the episode count from ``MODEL [SLE_SIZE] [EPISODES]``."""
    policy = tsd.Policy.load(sys.argv[1])
    size = float(sys.argv[2]) if len(sys.argv) > 2 else 6.0
    episodes = int(sys.argv[3]) if len(sys.argv) > 3 else default_episodes
    return policy, gym.make("tsd/PushBox-v0", sle_size=size), episodes


def episode(
    env: gym.Env, policy: tsd.Policy, seed: int, eps: float, rng: np.random.Generator
) -> tuple[list[int], bool, np.ndarray]:
    """One episode acted ε-greedily (one draw of ``rng`` per step, whatever ε): its actions,
    whether it succeeded, and the observation its last action was chosen in."""
    obs, _ = env.reset(seed=seed)
    actions: list[int] = []
    last = obs
    success = False
    for _ in range(1000):
        a = int(rng.integers(5)) if rng.random() < eps else policy.act(obs)
        actions.append(a)
        last = obs
        obs, reward, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            success = terminated and reward > 0.5
            break
    return actions, success, last


def main() -> None:
    policy, env, episodes = setup(50)
    rng = np.random.default_rng(0)
    for eps in (0.0, 0.02, 0.05, 0.1):
        wins, lengths, tails = 0, [], collections.Counter()
        for j in range(episodes):
            actions, success, _ = episode(env, policy, HELD_OUT + j, eps, rng)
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
