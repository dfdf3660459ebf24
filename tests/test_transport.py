"""``tsd/Transport-v0``: the policy sees the current sub-goal; sub-goals advance as in
Algorithm 5; episodes end on success or collision (terminated) or the per-sub-goal budget
(truncated)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import tsd


def test_first_observation_points_at_the_first_subgoal() -> None:
    env = tsd.TransportEnv(map="corridor", sle_size=8.0, max_subgoal_distance=2.0)
    obs, info = env.reset(seed=0)
    assert info["subgoal_index"] == 0 and info["num_subgoals"] == len(env.subgoals)
    assert np.allclose(info["goal"], env.subgoals[0]), "the native goal is not sub-goal 0"
    assert np.allclose(info["subgoal"], env.subgoals[0])
    d = np.linalg.norm(info["box_pos"] - env.subgoals[0]) / 10.0
    assert abs(obs[24 + 3] - d) < 1e-5, "the observation's goal distance is not sub-goal 0's"
    assert isinstance(info["plan"], tsd.Plan)


def test_subgoals_within_the_radius_are_passed_at_once() -> None:
    env = tsd.TransportEnv(map="corridor", max_subgoal_distance=2.0, subgoal_radius=100.0)
    _, info = env.reset(seed=0)
    assert info["subgoal_index"] == info["num_subgoals"] - 1, (
        "with a 100 m radius every sub-goal but the goal counts as reached"
    )
    assert np.allclose(info["goal"], env.subgoals[-1])


def test_subgoal_budget_truncates_the_episode() -> None:
    env = tsd.TransportEnv(map="corridor", max_subgoal_distance=2.0, subgoal_budget=4)
    env.reset(seed=0)
    ends = []
    for _ in range(4):
        _, _, terminated, truncated, info = env.step(3)  # turn on the spot: no progress
        ends.append((terminated, truncated))
    assert ends[:3] == [(False, False)] * 3, f"ended before the budget: {ends}"
    assert ends[3] == (False, True), f"a spent budget must truncate, got {ends[3]}"


def test_without_decomposition_the_goal_is_the_only_subgoal() -> None:
    env = gym.make("tsd/Transport-v0", map="maze", max_subgoal_distance=None).unwrapped
    _, info = env.reset(seed=0)
    assert info["num_subgoals"] == 1 and info["plan"] is None
    assert np.allclose(info["goal"], env.map.goal)


def test_collision_terminates_the_transport() -> None:
    env = tsd.TransportEnv(map="corridor", max_subgoal_distance=2.0)
    collisions = 0
    for seed in range(10):
        env.reset(seed=seed)
        terminated = truncated = False
        while not (terminated or truncated):
            # Drive straight: in a 2 m corridor a random heading meets a wall quickly.
            _, reward, terminated, truncated, info = env.step(0)
        if info["end_reason"] == "collision":
            collisions += 1
            assert terminated and not truncated and reward == pytest.approx(-0.05)
            assert not info["is_success"]
    assert collisions > 0, "driving straight from 10 random headings never hit a wall"


def test_custom_start_and_goal_are_used() -> None:
    env = tsd.TransportEnv(
        map="corridor", start=(3.0, 1.0), goal=(12.0, 1.0), max_subgoal_distance=2.0
    )
    assert np.allclose(env.subgoals[-1], [12.0, 1.0], atol=1e-4)
    _, info = env.reset(seed=1)
    assert np.linalg.norm(info["box_pos"] - np.array([3.0, 1.0])) <= 0.25 * np.sqrt(2) + 1e-3


def test_the_buildings_runner_carries_the_box_through_a_doorway_from_python() -> None:
    from pathlib import Path

    floor = Path(__file__).resolve().parent.parent / "maps" / "buildings" / "door080.yaml"
    env = tsd.TransportEnv(
        map=str(floor), sle_size=12.0, max_subgoal_distance=4.0, runner="buildings"
    )
    assert "passage_entry" in env.plan.subgoal_roles
    policy = tsd.Policy.load("buildings12")
    successes = 0
    for seed in range(3):
        obs, info = env.reset(seed=seed)
        terminated = truncated = False
        while not (terminated or truncated):
            obs, _, terminated, truncated, info = env.step(policy.act(obs))
        assert "replans" in info and info["subgoal_index"] < info["num_subgoals"]
        successes += info["is_success"]
    assert successes >= 2, f"the buildings runner passed the door in {successes}/3 episodes"


def test_an_unknown_runner_is_refused() -> None:
    with pytest.raises(tsd.ConfigError, match="runner"):
        tsd.TransportEnv(map="corridor", runner="fast")
