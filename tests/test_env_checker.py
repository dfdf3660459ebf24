"""Gymnasium's own environment checker passes on both environments, with every warning an
error (pyproject sets ``filterwarnings = ["error"]``)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import tsd  # noqa: F401  (registers the ids)
from gymnasium.utils.env_checker import check_env


def test_pushbox_passes_the_gymnasium_env_checker() -> None:
    env = gym.make("tsd/PushBox-v0", sle_size=6.0)
    check_env(env.unwrapped)
    env.close()


def test_pushbox_with_rgb_rendering_passes_the_env_checker() -> None:
    env = gym.make("tsd/PushBox-v0", sle_size=8.0, render_mode="rgb_array")
    check_env(env.unwrapped)
    env.close()


def test_transport_passes_the_gymnasium_env_checker() -> None:
    env = gym.make("tsd/Transport-v0", map="corridor", sle_size=8.0, max_subgoal_distance=4.0)
    check_env(env.unwrapped)
    env.close()


def test_transport_without_decomposition_passes_the_env_checker() -> None:
    env = gym.make("tsd/Transport-v0", map="simple_polygon", max_subgoal_distance=None)
    check_env(env.unwrapped)
    env.close()


def test_made_env_steps_through_the_passive_checker_without_warnings() -> None:
    env = gym.make("tsd/PushBox-v0")
    obs, info = env.reset(seed=3)
    for _ in range(50):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert obs.dtype == np.float32, f"observation dtype {obs.dtype}"
        if terminated or truncated:
            obs, info = env.reset()
    env.close()


def test_observations_stay_inside_the_declared_space() -> None:
    env = tsd.PushBoxEnv(sle_size=6.0)
    space = env.observation_space
    env.action_space.seed(0)
    obs, _ = env.reset(seed=0)
    for _ in range(3000):
        assert space.contains(obs), f"observation outside the space: {obs}"
        obs, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            obs, _ = env.reset()
