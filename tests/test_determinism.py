"""Same seed, same rollout: step for step, for both environments (Gymnasium's determinism
test, made longer), and seeded resets follow Gymnasium's seeding rules."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import tsd
from gymnasium.utils.env_checker import data_equivalence


def rollout(env: gym.Env[Any, Any], seed: int, steps: int, action_seed: int = 7) -> list[Any]:
    rng = np.random.default_rng(action_seed)
    out: list[Any] = [env.reset(seed=seed)]
    for _ in range(steps):
        step = env.step(int(rng.integers(env.action_space.n)))
        out.append(step)
        if step[2] or step[3]:
            out.append(env.reset())
    return out


def test_same_seed_gives_the_same_pushbox_rollout() -> None:
    a = rollout(tsd.PushBoxEnv(sle_size=6.0), seed=11, steps=600)
    b = rollout(tsd.PushBoxEnv(sle_size=6.0), seed=11, steps=600)
    assert len(a) == len(b)
    for i, (x, y) in enumerate(zip(a, b, strict=False)):
        assert data_equivalence(x, y, exact=True), f"rollouts differ at entry {i}"


def test_different_seeds_give_different_starts() -> None:
    env = tsd.PushBoxEnv()
    o1, _ = env.reset(seed=1)
    o2, _ = env.reset(seed=2)
    assert not np.array_equal(o1, o2), "seeds 1 and 2 gave the same first observation"


def test_same_seed_gives_the_same_transport_rollout() -> None:
    def make() -> gym.Env[Any, Any]:
        return gym.make("tsd/Transport-v0", map="corridor", max_subgoal_distance=2.0).unwrapped

    a = rollout(make(), seed=5, steps=300)
    b = rollout(make(), seed=5, steps=300)
    for i, (x, y) in enumerate(zip(a, b, strict=False)):
        assert data_equivalence(x, y, exact=True), f"transport rollouts differ at entry {i}"


def test_unseeded_resets_continue_the_seeded_generator() -> None:
    a, b = tsd.PushBoxEnv(), tsd.PushBoxEnv()
    a.reset(seed=42)
    b.reset(seed=42)
    for _ in range(3):
        oa, _ = a.reset()
        ob, _ = b.reset()
        assert np.array_equal(oa, ob), "reset() after reset(seed=42) is not reproducible"


def test_seeded_reset_is_the_native_episode_of_that_seed() -> None:
    env = tsd.PushBoxEnv(sle_size=6.0)
    native = tsd.PushEnv(sle_size=6.0)
    obs, _ = env.reset(seed=1234)
    assert np.array_equal(obs, native.reset(1234)), "reset(seed=s) is not native episode s"


def test_unseeded_envs_differ() -> None:
    o1, _ = tsd.PushBoxEnv().reset()
    o2, _ = tsd.PushBoxEnv().reset()
    assert not np.array_equal(o1, o2), "two unseeded environments started alike"
