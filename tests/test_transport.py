"""``tsd/Transport-v0``: the policy sees the current sub-goal; sub-goals advance as in
Algorithm 5; episodes end on success or collision (terminated) or the per-sub-goal budget
(truncated)."""

from __future__ import annotations

import json
import warnings
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import tsd
from conftest import shipped_model
from tsd.env import best_allowed_action

FLOORS = Path(__file__).resolve().parent.parent / "maps" / "buildings"
OFFICE = FLOORS.parent / "floors" / "office_corridor.yaml"

#: ``tsd.evaluate(runner="buildings")`` cells replayed through Transport-v0: a floor where
#: every trial re-plans (a 60-step budget per sub-goal; two of the eight fail), and two trials
#: whose steps the one tie rule changed (``tsd eval`` took the last of equal Q-values:
#: door_turn trial 4 took 296 steps, now 295; switchback trial 17 926, now 911).
REPLAYED_CELLS = [
    ("floor door_turn", dict(map=str(FLOORS / "door_turn.yaml"), subgoal_budget=60), 0, 8),
    ("tie door_turn", dict(map=str(FLOORS / "door_turn.yaml")), 4, 1),
    ("tie switchback", dict(map=str(FLOORS / "switchback.yaml")), 17, 1),
    # The 0.55 m box stalls in the office corridor: trials 0 and 1 take recovery bursts (2 and
    # 8 of them); trial 2 has needed none since the planner's passages got their hysteresis.
    ("burst office_corridor", dict(map=str(OFFICE), object="box:0.55"), 0, 2),
]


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


def _greedy_episode(
    env: tsd.TransportEnv, policy: tsd.Policy, seed: int, masked: bool = False
) -> tuple[int, dict[str, Any], list[tuple[float, int, dict[str, Any]]]]:
    """One episode with the policy's greedy action (its best allowed one when ``masked``):
    the steps, the last info and per step ``(reward, sub-goals passed, info)``."""
    obs, info = env.reset(seed=seed)
    steps, done, log = 0, False, []
    while not done:
        if masked:
            a = best_allowed_action(policy.q_values(obs), env.native.transport_allowed_actions())
        else:
            a = int(policy.act(obs))
        k, n = info["subgoal_index"], info["num_subgoals"]
        obs, reward, terminated, truncated, info = env.step(a)
        steps += 1
        done = terminated or truncated
        if info["replanned"]:
            passed = -1  # a new plan: its indices do not continue the old ones
        else:
            passed = info["subgoal_index"] - k + int(info["is_success"])
            assert info["num_subgoals"] == n
        log.append((float(reward), passed, info))
    return steps, info, log


def test_the_reward_pays_one_exactly_once_per_subgoal_reached() -> None:
    shipped_model("sle8")
    policy = tsd.Policy.load("sle8")
    for radius in (tsd.env.SUBGOAL_RADIUS_M, 0.2):
        env = tsd.TransportEnv(
            map="corridor", sle_size=8.0, max_subgoal_distance=2.0, subgoal_radius=radius
        )
        for seed in range(2):
            _, info, log = _greedy_episode(env, policy, seed)
            reached = sum(passed for _, passed, _ in log)
            assert reached >= 2, f"radius {radius}, seed {seed}: {reached} sub-goals reached"
            for i, (r, passed, _) in enumerate(log):
                if passed > 0:
                    assert r == 1.0 * passed, f"radius {radius} step {i}: {passed} reached, {r}"
                else:
                    assert r < 0.5, f"radius {radius} step {i}: {r} paid, nothing reached"
            if info["is_success"]:
                assert reached == info["num_subgoals"]
            assert sum(r for r, _, _ in log if r >= 0.5) == reached


def test_a_budget_truncated_transport_reports_truncated() -> None:
    for runner in ("paper", "buildings"):
        env = tsd.TransportEnv(
            map="corridor", max_subgoal_distance=2.0, subgoal_budget=4, runner=runner
        )
        env.reset(seed=0)
        truncated = False
        while not truncated:
            _, _, terminated, truncated, info = env.step(3)  # turning on the spot
            assert not terminated
        assert info["end_reason"] == "truncated", f"{runner}: {info['end_reason']!r}"
        assert not info["is_success"]


def test_the_buildings_runner_masks_walls_without_decomposition_too() -> None:
    for dmax in (4.0, None):
        env = tsd.TransportEnv(
            map="corridor", sle_size=12.0, max_subgoal_distance=dmax, runner="buildings"
        )
        masked = 0
        for seed in range(5):
            env.reset(seed=seed)
            for _ in range(40):  # drive straight: the 2 m corridor's walls come quickly
                masked += not all(env.native.transport_allowed_actions())
                _, _, terminated, truncated, info = env.step(0)
                assert info["end_reason"] != "collision", (
                    f"d_max {dmax}, seed {seed}: the masked runner drove into the wall"
                )
                if terminated or truncated:
                    break
        assert masked > 0, f"d_max {dmax}: no action was ever masked"


def test_the_paper_runner_masks_nothing() -> None:
    env = tsd.TransportEnv(map="corridor", max_subgoal_distance=None)
    env.reset(seed=0)
    for _ in range(30):
        assert all(env.native.transport_allowed_actions())
        *_, terminated, truncated, _ = env.step(0)
        if terminated or truncated:
            break


def test_reset_info_has_the_keys_of_step_info() -> None:
    for runner in ("paper", "buildings"):
        env = tsd.TransportEnv(map="corridor", max_subgoal_distance=2.0, runner=runner)
        _, reset_info = env.reset(seed=0)
        *_, step_info = env.step(3)
        assert set(reset_info) == set(step_info), (
            f"{runner}: reset lacks {set(step_info) - set(reset_info)}"
        )
        assert reset_info["replans"] == 0 and reset_info["replanned"] is False


def test_transport_info_serialises_with_jsonable() -> None:
    env = tsd.TransportEnv(map="corridor", max_subgoal_distance=2.0)
    _, info = env.reset(seed=0)
    with pytest.raises(TypeError):
        json.dumps(info)
    back = json.loads(json.dumps(tsd.jsonable(info)))
    assert np.allclose(back["box_pos"], info["box_pos"])
    assert np.allclose(back["plan"]["subgoals"], env.plan.subgoals)


def test_a_new_episode_starts_from_the_plan_after_a_re_plan() -> None:
    """The bug of issue 22: after an episode that re-planned, the next reset sent the re-plan's
    sub-goals with the first plan's roles (ConfigError), or started from the re-plan."""
    kw = dict(
        map=str(FLOORS / "door080.yaml"),
        sle_size=12.0,
        max_subgoal_distance=4.0,
        runner="buildings",
        subgoal_budget=30,
    )
    env = tsd.TransportEnv(**kw)
    plan_subgoals = env.plan.subgoals.copy()
    _, first = env.reset(seed=1)
    replans = 0
    for _ in range(200):  # turning on the spot: every budget spent re-plans
        *_, terminated, truncated, info = env.step(3)
        replans = info["replans"]
        if terminated or truncated:
            break
    assert replans >= 1, "the budget was spent without a re-plan"
    _, again = env.reset(seed=1)
    assert np.array_equal(env.subgoals, plan_subgoals), "the reset kept the re-plan's sub-goals"
    fresh = tsd.TransportEnv(**kw)
    _, want = fresh.reset(seed=1)
    assert tsd.jsonable({**again, "plan": None}) == tsd.jsonable({**want, "plan": None})
    assert again["num_subgoals"] == len(plan_subgoals) == first["num_subgoals"]


@pytest.mark.parametrize(("name", "cell", "seed", "trials"), REPLAYED_CELLS)
def test_the_buildings_evaluation_replays_through_transport_v0_trial_by_trial(
    name: str, cell: dict[str, Any], seed: int, trials: int
) -> None:
    """``tsd.evaluate(runner="buildings")``'s trials, one by one through Transport-v0 with the
    policy's best allowed action (ties to the lowest index, as the Rust runner)."""
    shipped_model("buildings12")
    policy = tsd.Policy.load("buildings12")
    kw = dict(sle_size=12.0, max_subgoal_distance=4.0, **cell)
    with warnings.catch_warnings():
        # Another object than the model's is warned about (and meant here).
        warnings.simplefilter("ignore" if "object" in cell else "error", UserWarning)
        report = tsd.evaluate(
            model=policy, trials=trials, seed=seed, keep_trials=True, runner="buildings", **kw
        )
        env = tsd.TransportEnv(runner="buildings", **kw)
    if name.startswith("floor"):
        replanned = sum(t["replans"] > 0 for t in report["trial_results"])
        assert replanned == trials, f"{name}: {replanned} of {trials} trials re-planned"
    if name.startswith("burst"):
        bursty = sum(t["bursts"] > 0 for t in report["trial_results"])
        assert bursty == trials, f"{name}: {bursty} of {trials} trials took a burst"
    for trial in report["trial_results"]:
        steps, info, _ = _greedy_episode(env, policy, trial["seed"], masked=True)
        assert steps == trial["steps"], f"trial {trial['seed']}: {steps} vs {trial['steps']}"
        assert info["is_success"] == trial["success"], f"trial {trial['seed']}"
        assert info["replans"] == trial["replans"], f"trial {trial['seed']}: replans differ"
        assert info["bursts"] == trial["bursts"], f"trial {trial['seed']}: bursts differ"
        assert info["in_burst"] in (True, False)
        reached = info["subgoal_index"] + int(info["is_success"])
        assert reached == trial["subgoals_reached"], f"trial {trial['seed']} sub-goals differ"


def test_the_evaluation_at_other_substeps_replays_through_transport_v0() -> None:
    """``tsd.evaluate(substeps=4)`` and Transport-v0 built with the same physics
    (``config={"substeps": 4}``): trial for trial the same steps and outcome, and other trials
    than at the model's own 1 substep."""
    shipped_model("buildings12")
    policy = tsd.Policy.load("buildings12")
    kw = dict(map=str(FLOORS / "door_turn.yaml"), sle_size=12.0, max_subgoal_distance=4.0)
    report = tsd.evaluate(
        model=policy, trials=3, keep_trials=True, runner="buildings", substeps=4, **kw
    )
    assert report["substeps"] == 4 and "run at substeps = 4" in report["warning"]
    env = tsd.TransportEnv(runner="buildings", config={"substeps": 4}, **kw)
    assert json.loads(env.native.config)["substeps"] == 4
    own = tsd.evaluate(model=policy, trials=3, keep_trials=True, runner="buildings", **kw)
    assert [t["steps"] for t in own["trial_results"]] != [
        t["steps"] for t in report["trial_results"]
    ], "4 substeps ran the trials of 1"
    for trial in report["trial_results"]:
        steps, info, _ = _greedy_episode(env, policy, trial["seed"], masked=True)
        assert steps == trial["steps"], f"trial {trial['seed']}: {steps} vs {trial['steps']}"
        assert info["is_success"] == trial["success"], f"trial {trial['seed']}"
        assert info["replans"] == trial["replans"] and info["bursts"] == trial["bursts"]
