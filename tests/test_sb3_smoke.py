"""Stable-Baselines3 trains on ``tsd/PushBox-v0`` in the SLE's building regime (a smoke test:
a few hundred steps of DQN, then the greedy policy drives an episode).

SB3 needs PyTorch, whose PyPI wheel for Linux pulls the CUDA libraries (several GB, minutes to
install); CI installs neither, so this test is skipped there. Run it with
``pip install stable-baselines3``."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
import tsd

sb3 = pytest.importorskip(
    "stable_baselines3",
    reason="stable-baselines3 (and torch) not installed: CI does not install the CUDA-sized torch",
)


def test_sb3_dqn_trains_on_pushbox_in_the_building_regime() -> None:
    from stable_baselines3 import DQN
    from stable_baselines3.common.env_checker import check_env as sb3_check_env
    from stable_baselines3.common.env_util import make_vec_env

    kw = dict(sle_size=6.0, sle_regime="buildings", object="box:0.5", robot="tb3_burger")
    single = gym.make("tsd/PushBox-v0", **kw)
    with warnings.catch_warnings():
        # SB3's checker advises on the observation's scaling and the like.
        warnings.simplefilter("ignore")
        sb3_check_env(single.unwrapped)
    env = make_vec_env("tsd/PushBox-v0", n_envs=2, seed=0, env_kwargs=kw)
    assert tsd.PushBoxEnv(**kw).native.config == env.envs[0].unwrapped.native.config
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        model = DQN(
            "MlpPolicy",
            env,
            learning_starts=100,
            buffer_size=2000,
            batch_size=32,
            train_freq=4,
            target_update_interval=100,
            policy_kwargs={"net_arch": [64, 64]},
            seed=0,
            device="cpu",
        )
        model.learn(total_timesteps=400)
    assert model.num_timesteps >= 400
    obs, _ = single.reset(seed=1)
    for _ in range(20):
        action, _ = model.predict(obs, deterministic=True)
        obs, _, terminated, truncated, _ = single.step(int(np.asarray(action)))
        assert single.observation_space.contains(obs)
        if terminated or truncated:
            break
    env.close()
    single.close()
