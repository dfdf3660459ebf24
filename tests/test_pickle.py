"""Environments, maps and plans survive pickling: an environment is rebuilt from its
constructor arguments and keeps its seed generator."""

from __future__ import annotations

import pickle

import gymnasium as gym
import numpy as np
import tsd


def test_pushbox_env_pickles_and_continues_its_seed_sequence() -> None:
    env = tsd.PushBoxEnv(sle_size=8.0, max_steps=500)
    env.reset(seed=3)
    env.step(0)
    clone = pickle.loads(pickle.dumps(env))
    assert clone.sle_size == 8.0
    assert clone.observation_space == env.observation_space
    a, _ = env.reset()
    b, _ = clone.reset()
    assert np.array_equal(a, b), "the unpickled env does not continue the seed sequence"
    a, _ = env.reset(seed=9)
    b, _ = clone.reset(seed=9)
    assert np.array_equal(a, b)
    assert np.array_equal(env.step(1)[0], clone.step(1)[0])


def test_made_env_pickles_with_its_wrappers() -> None:
    env = gym.make("tsd/PushBox-v0", sle_size=6.0)
    clone = pickle.loads(pickle.dumps(env))
    a, _ = env.reset(seed=1)
    b, _ = clone.reset(seed=1)
    assert np.array_equal(a, b)


def test_transport_env_pickles() -> None:
    env = tsd.TransportEnv(map="corridor", sle_size=8.0, max_subgoal_distance=4.0)
    clone = pickle.loads(pickle.dumps(env))
    assert np.array_equal(clone.subgoals, env.subgoals), "the plan changed in the round trip"
    a, ia = env.reset(seed=2)
    b, ib = clone.reset(seed=2)
    assert np.array_equal(a, b)
    assert ia["num_subgoals"] == ib["num_subgoals"]


def test_vector_env_pickles() -> None:
    env = tsd.PushBoxVectorEnv(3, sle_size=6.0)
    env.reset(seed=0)
    clone = pickle.loads(pickle.dumps(env))
    a, _ = env.reset(seed=5)
    b, _ = clone.reset(seed=5)
    assert np.array_equal(a, b)


def test_map_and_plan_pickle() -> None:
    m = tsd.load_map("simple_polygon")
    m2 = pickle.loads(pickle.dumps(m))
    assert np.array_equal(m.boundary, m2.boundary) and m.name == m2.name
    plan = tsd.decompose(m, sle_size=8.0, max_subgoal_distance=2.0)
    plan2 = pickle.loads(pickle.dumps(plan))
    assert plan.to_json() == plan2.to_json(), "the plan changed in the round trip"
