#!/usr/bin/env python3
"""SB3 DQN on tsd/PushBox-v0 with the recipe of tsd's `fast` preset, as close as SB3 allows:
16 envs, batch 256, one gradient step per 4 vector steps (64 env steps), target copy every 250
gradient steps, lr 5e-4, Huber + grad clip 10 (SB3 defaults), 4x256 net, buffer 200k,
learning starts 5k. No double DQN in SB3. eps 1.0 -> 0.1 over the whole budget.
Prints wall time and greedy success on 100 fresh episodes.

The SLE side is the optional third argument:
    sb3_fast_recipe.py STEPS SEED [L]   (L = 6 by default, the runs of docs/results.md)"""

import sys
import time
from pathlib import Path

import tsd  # noqa: F401
from stable_baselines3 import DQN
from stable_baselines3.common.env_util import make_vec_env

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))
from sb3_dqn_pushbox import greedy_successes  # noqa: E402

steps = int(sys.argv[1]) if len(sys.argv) > 1 else 500_000
L = float(sys.argv[3]) if len(sys.argv) > 3 else 6.0
env = make_vec_env(
    "tsd/PushBox-v0",
    n_envs=16,
    seed=int(sys.argv[2]) if len(sys.argv) > 2 else 0,
    env_kwargs={"sle_size": L},
)
model = DQN(
    "MlpPolicy",
    env,
    policy_kwargs={"net_arch": [256] * 4},
    learning_rate=5e-4,
    gamma=0.99,
    batch_size=256,
    buffer_size=200_000,
    learning_starts=5_000,
    train_freq=4,
    gradient_steps=1,
    target_update_interval=250 * 64,
    exploration_initial_eps=1.0,
    exploration_final_eps=0.1,
    exploration_fraction=1.0,
    seed=int(sys.argv[2]) if len(sys.argv) > 2 else 0,
    verbose=0,
)
t0 = time.perf_counter()
model.learn(total_timesteps=steps)
wall = time.perf_counter() - t0
ok = greedy_successes(model, L, seed_base=300_000)
print(f"SB3 DQN fast-like recipe, L = {L:g} m: {steps} steps in {wall:.0f} s; greedy {ok}/100")
