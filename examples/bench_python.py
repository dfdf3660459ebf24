"""Steps per second of tsd's environments through the Python API.

    python examples/bench_python.py [--steps 20000] [--num-envs 16] [--vector-steps 4000]

Measures (random actions, episodes reset as they end):

1. one ``tsd/PushBox-v0`` made with ``gymnasium.make`` (its checker and order wrappers
   included), stepped through the Gymnasium API;
2. the same environment unwrapped (the class itself);
3. the native vector environment ``tsd.PushBoxVectorEnv(num_envs=16)``, counting sub-steps.

Build the extension in release mode first (``maturin develop --release`` or the wheel).
"""

from __future__ import annotations

import argparse
import os
import time

import gymnasium as gym
import numpy as np
import tsd


def bench_single(env: gym.Env, steps: int) -> tuple[float, float]:
    """(steps per second of wall time, CPU microseconds per step)."""
    rng = np.random.default_rng(0)
    actions = rng.integers(0, 5, size=steps)
    env.reset(seed=0)
    t, c = time.perf_counter(), time.process_time()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - t), (time.process_time() - c) / steps * 1e6


def bench_vector(num_envs: int, steps: int, sle_size: float) -> tuple[float, float]:
    """(sub-steps per second of wall time, CPU microseconds per sub-step, all threads)."""
    env = tsd.PushBoxVectorEnv(num_envs, sle_size=sle_size)
    rng = np.random.default_rng(0)
    actions = rng.integers(0, 5, size=(steps, num_envs))
    env.reset(seed=0)
    t, c = time.perf_counter(), time.process_time()
    for a in actions:
        env.step(a)
    n = steps * num_envs
    return n / (time.perf_counter() - t), (time.process_time() - c) / n * 1e6


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--steps", type=int, default=20_000, help="single-env steps")
    p.add_argument("--num-envs", type=int, default=16)
    p.add_argument("--vector-steps", type=int, default=4_000, help="vector steps (each num-envs)")
    p.add_argument("--sle-size", type=float, default=6.0)
    args = p.parse_args()
    made = gym.make("tsd/PushBox-v0", sle_size=args.sle_size)
    r1 = bench_single(made, args.steps)
    r2 = bench_single(made.unwrapped, args.steps)
    r3 = bench_vector(args.num_envs, args.vector_steps, args.sle_size)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"tsd {tsd.__version__}, SLE {args.sle_size} m, {os.cpu_count()} cores, load {load:.1f}")
    rows = [
        ("gymnasium.make('tsd/PushBox-v0')", r1, "target >= 20,000"),
        ("PushBoxEnv (unwrapped)", r2, ""),
        (f"PushBoxVectorEnv({args.num_envs})", r3, "target >= 150,000"),
    ]
    for name, (rate, cpu_us), note in rows:
        print(f"{name:34s} {rate:10,.0f} steps/s  {cpu_us:6.2f} CPU us/step  {note}")


if __name__ == "__main__":
    main()
