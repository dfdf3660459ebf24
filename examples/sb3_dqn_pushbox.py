"""Train Stable-Baselines3's DQN on ``tsd/PushBox-v0`` (an example; not run in CI).

    pip install "stable-baselines3>=2.4" torch
    python examples/sb3_dqn_pushbox.py --sle-size 6 --timesteps 300000

The hyperparameters follow the paper's DQN (4 hidden layers of 256, Adam 1e-3, gamma 0.99,
batch 512, epsilon 1.0 -> 0.1). The native trainer (``tsd train``) is much faster on a CPU;
this script shows that the environment plugs into the usual Python tooling. At the end the
trained agent is evaluated on 100 fresh seeded episodes (seeds 10_000 + i).
"""

from __future__ import annotations

import argparse
from typing import Any

import gymnasium as gym
import numpy as np
import tsd  # noqa: F401  (registers tsd/PushBox-v0)


def greedy_successes(model: Any, sle_size: float, seed_base: int, episodes: int = 100) -> int:
    """Successes of ``model.predict(obs, deterministic=True)`` over ``episodes`` fresh
    ``tsd/PushBox-v0`` episodes of the ``sle_size`` SLE, seeded ``seed_base + i``."""
    test = gym.make("tsd/PushBox-v0", sle_size=sle_size)
    successes = 0
    for i in range(episodes):
        obs, info = test.reset(seed=seed_base + i)
        terminated = truncated = False
        while not (terminated or truncated):
            action, _ = model.predict(obs, deterministic=True)
            obs, _, terminated, truncated, info = test.step(int(np.asarray(action)))
        successes += bool(info["is_success"])
    return successes


def main() -> None:
    from stable_baselines3 import DQN
    from stable_baselines3.common.env_util import make_vec_env

    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--sle-size", type=float, default=6.0)
    p.add_argument("--timesteps", type=int, default=300_000)
    p.add_argument("--num-envs", type=int, default=4)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="runs/sb3_dqn_pushbox")
    args = p.parse_args()

    env = make_vec_env(
        "tsd/PushBox-v0",
        n_envs=args.num_envs,
        seed=args.seed,
        env_kwargs={"sle_size": args.sle_size},
    )
    model = DQN(
        "MlpPolicy",
        env,
        policy_kwargs={"net_arch": [256, 256, 256, 256]},
        learning_rate=1e-3,
        gamma=0.99,
        batch_size=512,
        buffer_size=100_000,
        learning_starts=5_000,
        train_freq=4,
        target_update_interval=1_000,
        exploration_initial_eps=1.0,
        exploration_final_eps=0.1,
        exploration_fraction=0.3,
        seed=args.seed,
        verbose=1,
    )
    model.learn(total_timesteps=args.timesteps, progress_bar=False)
    model.save(args.out)

    successes = greedy_successes(model, args.sle_size, seed_base=10_000)
    print(f"greedy success over 100 fresh episodes: {successes}/100 (model saved to {args.out})")


if __name__ == "__main__":
    main()
