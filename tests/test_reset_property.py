"""Property: ``reset(seed=s)`` gives the same episode, step for step, whatever the environment
did before — random actions, re-plans, truncations, collisions, refused actions, steps after
the end — for every environment of the package (issue 22: ``tsd/Transport-v0`` with the
buildings runner carried a re-plan into the next episode)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import tsd
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

FLOORS = Path(__file__).resolve().parent.parent / "maps" / "buildings"

#: How many steps of the final episode are compared.
CHECKED_STEPS = 120

# Each factory makes a fresh environment whose episodes end quickly (small budgets and step
# limits) so that a short history holds truncations, collisions and, on the floor, re-plans.
SINGLE_ENVS: dict[str, Callable[[], gym.Env[Any, Any]]] = {
    "PushBox-v0": lambda: gym.make("tsd/PushBox-v0", max_steps=60).unwrapped,
    "Transport-v0 paper": lambda: tsd.TransportEnv(
        map="corridor", sle_size=8.0, max_subgoal_distance=2.0, subgoal_budget=40
    ),
    # A 25-step budget per sub-goal: the buildings runner re-plans whenever one is spent.
    "Transport-v0 buildings": lambda: tsd.TransportEnv(
        map=str(FLOORS / "door080.yaml"),
        sle_size=12.0,
        max_subgoal_distance=4.0,
        runner="buildings",
        subgoal_budget=25,
    ),
    "Transport-v0 buildings, no TSD": lambda: tsd.TransportEnv(
        map=str(FLOORS / "door080.yaml"),
        max_subgoal_distance=None,
        runner="buildings",
        subgoal_budget=60,
    ),
}

# One history operation: reset (seeded or not), a run of random actions, a run of forward
# drives (collisions), a refused action, or a step after the episode ended.
OPS = st.lists(
    st.one_of(
        st.tuples(st.just("reset"), st.one_of(st.none(), st.integers(0, 2**32))),
        st.tuples(st.just("act"), st.integers(0, 2**16), st.integers(1, 90)),
        st.tuples(st.just("drive"), st.integers(1, 60)),
        st.tuples(st.just("bad"), st.sampled_from([5, -1, 1.5, "0", True])),
    ),
    min_size=1,
    max_size=6,
)


def _comparable(info: dict[str, Any]) -> Any:
    return tsd.jsonable({k: v for k, v in info.items() if k != "plan"})


def _episode(env: gym.Env[Any, Any], seed: int, action_seed: int) -> list[Any]:
    """The first CHECKED_STEPS steps of the episode ``reset(seed=seed)`` under random actions
    drawn from ``action_seed``: every observation, reward, end flag and info."""
    obs, info = env.reset(seed=seed)
    out: list[Any] = [obs.tolist(), _comparable(info)]
    rng = np.random.default_rng(action_seed)
    for _ in range(CHECKED_STEPS):
        obs, reward, terminated, truncated, info = env.step(int(rng.integers(0, 5)))
        out.append((obs.tolist(), float(reward), terminated, truncated, _comparable(info)))
        if terminated or truncated:
            break
    return out


def _run_history(env: gym.Env[Any, Any], ops: list[tuple[Any, ...]], started: bool) -> bool:
    """Run ``ops`` on ``env`` (in an episode or not, as ``started`` says); whether it ends in
    an episode."""
    for op in ops:
        if op[0] == "reset":
            env.reset(seed=op[1])
            started = True
        elif op[0] in ("act", "drive"):
            rng = np.random.default_rng(op[1])
            n = op[2] if op[0] == "act" else op[1]
            for _ in range(n):
                a = int(rng.integers(0, 5)) if op[0] == "act" else 0
                if not started:
                    with pytest.raises(gym.error.ResetNeeded):
                        env.step(a)
                    break
                _, _, terminated, truncated, _ = env.step(a)
                if terminated or truncated:
                    with pytest.raises(gym.error.ResetNeeded):
                        env.step(a)
                    started = False
                    break
        else:
            with pytest.raises((tsd.ActionError, gym.error.ResetNeeded)):
                env.step(op[1])
    return started


_reference: dict[tuple[str, int, int], list[Any]] = {}
_envs: dict[str, gym.Env[Any, Any]] = {}
#: Whether each shared environment is in an episode (after the example before).
_in_episode: dict[str, bool] = {}


@pytest.mark.parametrize("kind", list(SINGLE_ENVS))
@settings(
    max_examples=25,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
    derandomize=True,
)
@given(ops=OPS, seed=st.integers(0, 3), action_seed=st.integers(0, 1))
def test_reset_with_a_seed_replays_the_episode_whatever_came_before(
    kind: str, ops: list[tuple[Any, ...]], seed: int, action_seed: int
) -> None:
    key = (kind, seed, action_seed)
    if key not in _reference:
        _reference[key] = _episode(SINGLE_ENVS[kind](), seed, action_seed)
    # One environment per kind lives through every example: its history is every earlier
    # example's too.
    if kind not in _envs:
        _envs[kind] = SINGLE_ENVS[kind]()
    env = _envs[kind]
    _run_history(env, ops, _in_episode.get(kind, False))
    got = _episode(env, seed, action_seed)
    _in_episode[kind] = not (got[-1][2] or got[-1][3]) if len(got) > 2 else True
    want = _reference[key]
    assert len(got) == len(want), f"{kind}: {len(got) - 1} steps, a fresh env takes {len(want) - 1}"
    for i, (g, w) in enumerate(zip(got, want, strict=False)):
        assert g == w, f"{kind}: step {i} differs from a fresh env's after history {ops}"


def test_the_buildings_history_holds_re_plans_and_truncations() -> None:
    """The buildings factory does exercise what the property is about: within the random
    histories' lengths it re-plans, and a spent budget truncates."""
    env = SINGLE_ENVS["Transport-v0 buildings"]()
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    replans, ends = 0, set()
    for _ in range(400):
        _, _, terminated, truncated, info = env.step(int(rng.integers(0, 5)))
        replans = max(replans, info["replans"])
        if terminated or truncated:
            ends.add(info["end_reason"])
            env.reset()
    assert replans >= 1, "no re-plan in 400 random steps: the property would not test one"
    assert "truncated" in ends, f"no truncation in 400 random steps (ends: {ends})"


def _vector_episode(env: tsd.PushBoxVectorEnv, seed: int, action_seed: int) -> list[Any]:
    obs, info = env.reset(seed=seed)
    out: list[Any] = [obs.tolist(), tsd.jsonable(info)]
    rng = np.random.default_rng(action_seed)
    for _ in range(CHECKED_STEPS):
        step = env.step(rng.integers(0, 5, size=env.num_envs))
        out.append(tsd.jsonable(list(step)))
    return out


_vreference: dict[tuple[int, int], list[Any]] = {}
_venvs: dict[str, tsd.PushBoxVectorEnv] = {}


@settings(
    max_examples=15,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
    derandomize=True,
)
@given(
    ops=st.lists(
        st.one_of(
            st.tuples(st.just("reset"), st.one_of(st.none(), st.integers(0, 2**32))),
            st.tuples(st.just("act"), st.integers(0, 2**16), st.integers(1, 80)),
            st.tuples(st.just("bad"), st.sampled_from([[5, 0, 0], [0, 0], [0.5, 1, 2]])),
        ),
        min_size=1,
        max_size=6,
    ),
    seed=st.integers(0, 3),
    action_seed=st.integers(0, 1),
)
def test_vector_reset_with_a_seed_replays_the_episodes_whatever_came_before(
    ops: list[tuple[Any, ...]], seed: int, action_seed: int
) -> None:
    def make() -> tsd.PushBoxVectorEnv:
        return tsd.PushBoxVectorEnv(3, max_steps=40)

    key = (seed, action_seed)
    if key not in _vreference:
        _vreference[key] = _vector_episode(make(), seed, action_seed)
    if "vector" not in _venvs:
        _venvs["vector"] = make()
    env = _venvs["vector"]
    started = "vector" in _in_episode
    for op in ops:
        if op[0] == "reset":
            env.reset(seed=op[1])
            started = True
        elif op[0] == "act":
            rng = np.random.default_rng(op[1])
            for _ in range(op[2]):
                a = rng.integers(0, 5, size=3)
                if not started:
                    with pytest.raises(gym.error.ResetNeeded):
                        env.step(a)
                    break
                env.step(a)
        else:
            with pytest.raises((tsd.ActionError, gym.error.ResetNeeded)):
                env.step(np.asarray(op[1]))
    got = _vector_episode(env, seed, action_seed)
    _in_episode["vector"] = True
    want = _vreference[key]
    for i, (g, w) in enumerate(zip(got, want, strict=False)):
        assert g == w, f"vector env: step {i} differs from a fresh env's after history {ops}"
