"""Environments, maps and plans survive pickling: an environment is rebuilt from its
constructor arguments and keeps its seed generator."""

from __future__ import annotations

import copy
import pickle
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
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


def test_vector_env_pickles_and_continues_its_seed_sequence() -> None:
    env = tsd.PushBoxVectorEnv(3, sle_size=6.0)
    env.reset(seed=0)
    clone = pickle.loads(pickle.dumps(env))
    # Unseeded resets draw from the generators: the copy's must be where the original's are.
    a, _ = env.reset()
    b, _ = clone.reset()
    assert np.array_equal(a, b), "the unpickled vector env does not continue its seed sequence"
    a, _ = env.reset(seed=5)
    b, _ = clone.reset(seed=5)
    assert np.array_equal(a, b)


@pytest.mark.parametrize("copier", [copy.deepcopy, lambda e: pickle.loads(pickle.dumps(e))])
def test_reading_np_random_seed_of_a_copy_keeps_its_generator(copier: Any) -> None:
    for make in (
        lambda: tsd.PushBoxEnv(),
        lambda: tsd.TransportEnv(map="corridor", max_subgoal_distance=2.0),
    ):
        env = make()
        env.reset(seed=3)
        clone = copier(env)
        assert clone.np_random_seed == env.np_random_seed == 3
        a, _ = env.reset()
        b, _ = clone.reset()
        assert np.array_equal(a, b), "reading np_random_seed replaced the copy's generator"


def test_vector_np_random_seed_is_the_tuple_of_the_sub_environments_seeds() -> None:
    env = tsd.PushBoxVectorEnv(3)
    env.reset(seed=5)
    assert env.np_random_seed == (5, 6, 7)
    sync = gym.vector.SyncVectorEnv([lambda: tsd.PushBoxEnv() for _ in range(3)])
    sync.reset(seed=5)
    assert env.np_random_seed == sync.np_random_seed
    env.reset(seed=[9, 1, 4])
    assert env.np_random_seed == (9, 1, 4)
    env.reset()
    assert env.np_random_seed == (9, 1, 4), "an unseeded reset does not reseed"
    clone = copy.deepcopy(env)
    assert clone.np_random_seed == (9, 1, 4)
    fresh = tsd.PushBoxVectorEnv(2).np_random_seed
    assert len(fresh) == 2 and all(isinstance(s, int) and s >= 0 for s in fresh)


def _steps(env: Any, actions: list[int]) -> list[Any]:
    out = []
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(a)
        info = {k: v for k, v in info.items() if k != "plan"}
        out.append(tsd.jsonable([obs, reward, terminated, truncated, info]))
        if terminated or truncated:
            break
    return out


@pytest.mark.parametrize("copier", [copy.deepcopy, lambda e: pickle.loads(pickle.dumps(e))])
def test_a_copy_made_mid_episode_continues_it(copier: Any) -> None:
    floor = Path(__file__).resolve().parent.parent / "maps" / "buildings" / "door080.yaml"
    makers = {
        "PushBox": lambda: tsd.PushBoxEnv(),
        "PushBox with a goal": lambda: tsd.PushBoxEnv(),
        "Transport paper": lambda: tsd.TransportEnv(map="corridor", max_subgoal_distance=2.0),
        # Re-plans before the copy: the copy must continue from the re-plan.
        "Transport buildings": lambda: tsd.TransportEnv(
            map=str(floor),
            sle_size=12.0,
            max_subgoal_distance=4.0,
            runner="buildings",
            subgoal_budget=20,
        ),
    }
    rng = np.random.default_rng(0)
    for name, make in makers.items():
        env = make()
        options = {"goal": (2.0, 4.5)} if name == "PushBox with a goal" else None
        env.reset(seed=4, options=options)
        head = [int(a) for a in rng.integers(3, 5, size=45)]  # turning: no early end
        _steps(env, head)
        clone = copier(env)
        tail = [int(a) for a in rng.integers(0, 5, size=60)]
        assert _steps(clone, tail) == _steps(env, tail), f"{name}: the copy took another path"


def test_a_copy_of_a_vector_env_mid_episode_asks_for_a_reset() -> None:
    env = tsd.PushBoxVectorEnv(2)
    env.reset(seed=0)
    env.step(np.array([0, 1]))
    clone = pickle.loads(pickle.dumps(env))
    with pytest.raises(gym.error.ResetNeeded, match="copy"):
        clone.step(np.array([0, 1]))
    a, _ = clone.reset(seed=1)
    b, _ = env.reset(seed=1)
    assert np.array_equal(a, b)
    clone.step(np.array([0, 1]))


def test_map_and_plan_pickle() -> None:
    m = tsd.load_map("simple_polygon")
    m2 = pickle.loads(pickle.dumps(m))
    assert np.array_equal(m.boundary, m2.boundary) and m.name == m2.name
    plan = tsd.decompose(m, sle_size=8.0, max_subgoal_distance=2.0)
    plan2 = pickle.loads(pickle.dumps(plan))
    assert plan.to_json() == plan2.to_json(), "the plan changed in the round trip"
