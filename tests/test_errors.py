"""Every error path: bad maps, bad arguments, bad actions, stepping before reset, bad models.
Each raises a specific exception with a message naming the problem; nothing aborts."""

from __future__ import annotations

import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import tsd
from conftest import linear_model, write_model


def test_missing_map_file_is_file_not_found(tmp_path: Path) -> None:
    path = tmp_path / "nope.toml"
    with pytest.raises(FileNotFoundError) as e:
        tsd.load_map(path)
    assert e.value.filename == str(path), "FileNotFoundError.filename is not the map file"


def test_unknown_bundled_map_is_map_error_listing_the_names() -> None:
    with pytest.raises(tsd.MapError, match="corridor"):
        tsd.load_map("no_such_map")


def test_malformed_toml_is_map_error_naming_the_file(tmp_path: Path) -> None:
    path = tmp_path / "bad.toml"
    path.write_text("name = \n")
    with pytest.raises(tsd.MapError, match="bad.toml"):
        tsd.load_map(path)


def test_self_intersecting_boundary_is_map_error() -> None:
    text = 'name = "bow"\nboundary = [[0, 0], [4, 4], [4, 0], [0, 4]]\n'
    with pytest.raises(tsd.MapError, match="intersects itself"):
        tsd.Map.from_toml(text)


def test_obstacle_outside_the_boundary_is_map_error() -> None:
    text = (
        'name = "m"\nboundary = [[0, 0], [4, 0], [4, 4], [0, 4]]\n'
        "[[obstacles]]\npoints = [[5, 5], [6, 5], [6, 6]]\n"
    )
    with pytest.raises(tsd.MapError, match="outside the boundary"):
        tsd.Map.from_toml(text)


@pytest.mark.parametrize("size", [math.nan, math.inf, 2.0, -6.0])
def test_bad_sle_size_is_config_error(size: float) -> None:
    with pytest.raises(tsd.ConfigError, match="sle_size"):
        tsd.PushBoxEnv(sle_size=size)
    with pytest.raises(tsd.ConfigError, match="sle_size"):
        tsd.PushBoxVectorEnv(2, sle_size=size)


def test_unknown_config_field_is_config_error() -> None:
    with pytest.raises(tsd.ConfigError, match="no_such_field"):
        tsd.PushBoxEnv(config={"no_such_field": 1})


def test_nan_in_config_is_config_error() -> None:
    with pytest.raises(tsd.ConfigError):
        tsd.PushBoxEnv(config={"w_o": math.nan})
    with pytest.raises(tsd.ConfigError, match="n_rays"):
        tsd.PushBoxEnv(n_rays=0)


def test_bad_render_mode_is_config_error() -> None:
    with pytest.raises(tsd.ConfigError, match="render_mode"):
        tsd.PushBoxEnv(render_mode="human")


@pytest.mark.parametrize("action", [5, -1, 1.5, "0", None, np.float64(1.0)])
def test_action_outside_the_space_is_action_error(action: object) -> None:
    env = tsd.PushBoxEnv()
    env.reset(seed=0)
    with pytest.raises(tsd.ActionError):
        env.step(action)  # type: ignore[arg-type]


def test_numpy_integer_actions_are_accepted() -> None:
    env, ref = tsd.PushBoxEnv(), tsd.PushBoxEnv()
    env.reset(seed=0)
    ref.reset(seed=0)
    for numpy_action, action in [(np.int64(2), 2), (np.array(3), 3), (np.uint8(1), 1)]:
        got = env.step(numpy_action)
        want = ref.step(action)
        assert np.array_equal(got[0], want[0]), f"{numpy_action!r} is not action {action}"
        assert got[1:4] == want[1:4]


def test_step_before_reset_raises_gymnasium_reset_needed() -> None:
    with pytest.raises(gym.error.ResetNeeded):
        tsd.PushBoxEnv().step(0)
    with pytest.raises(gym.error.ResetNeeded):
        tsd.TransportEnv(map="corridor").step(0)


def test_step_after_the_episode_ended_raises_reset_needed() -> None:
    env = tsd.PushBoxEnv(max_steps=2)
    env.reset(seed=0)
    env.step(3)
    _, _, terminated, truncated, _ = env.step(3)
    assert terminated or truncated, "max_steps=2 should end the episode at step 2"
    with pytest.raises(gym.error.ResetNeeded):
        env.step(3)


def test_native_step_before_reset_raises_tsd_reset_needed() -> None:
    with pytest.raises(tsd.ResetNeeded):
        tsd.PushEnv().step(0)


def test_negative_or_huge_seed_is_rejected() -> None:
    with pytest.raises((tsd.ConfigError, gym.error.Error)):
        tsd.PushBoxEnv().reset(seed=-1)
    with pytest.raises(tsd.ConfigError, match="seed"):
        tsd.PushBoxEnv().reset(seed=2**70)


def test_unknown_reset_option_is_config_error() -> None:
    with pytest.raises(tsd.ConfigError, match="bogus"):
        tsd.PushBoxEnv().reset(seed=0, options={"bogus": 1})


def test_nan_goal_option_is_config_error() -> None:
    with pytest.raises(tsd.ConfigError, match="goal"):
        tsd.PushBoxEnv().reset(seed=0, options={"goal": (math.nan, 1.0)})


def test_subgoal_distance_above_half_the_sle_is_config_error() -> None:
    with pytest.raises(tsd.ConfigError, match="half the SLE side"):
        tsd.decompose("corridor", sle_size=6.0, max_subgoal_distance=4.0)
    with pytest.raises(tsd.ConfigError, match="half the SLE side"):
        tsd.TransportEnv(map="corridor", sle_size=6.0, max_subgoal_distance=4.0)


def test_start_inside_a_wall_is_plan_error() -> None:
    with pytest.raises(tsd.PlanError, match="start"):
        tsd.decompose("corridor", start=(-1.0, 1.0), sle_size=8.0, max_subgoal_distance=2.0)


def test_unreachable_goal_is_plan_error() -> None:
    text = (
        'name = "two_rooms"\nboundary = [[0, 0], [10, 0], [10, 4], [0, 4]]\n'
        "[[obstacles]]\npoints = [[4.9, 0.01], [5.1, 0.01], [5.1, 3.99], [4.9, 3.99]]\n"
    )
    m = tsd.Map.from_toml(text)
    with pytest.raises(tsd.PlanError, match="no path"):
        tsd.decompose(m, start=(2.0, 2.0), goal=(8.0, 2.0), sle_size=8.0, max_subgoal_distance=2.0)


def test_nan_start_is_config_error() -> None:
    with pytest.raises(tsd.ConfigError, match="start"):
        tsd.decompose("corridor", start=(math.nan, 1.0))


def test_map_without_task_needs_start_and_goal() -> None:
    with pytest.raises(tsd.PlanError, match="no default task"):
        tsd.decompose(tsd.Map.square(6.0))


def test_missing_model_is_file_not_found(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError):
        tsd.Policy.load(tmp_path / "missing.safetensors")
    with pytest.raises(FileNotFoundError, match="no model named"):
        tsd.Policy.load("no_such_model")


def test_corrupt_model_is_model_error(tmp_path: Path) -> None:
    path = tmp_path / "junk.safetensors"
    path.write_bytes(b"\x00" * 64)
    with pytest.raises(tsd.ModelError, match="junk.safetensors"):
        tsd.Policy.load(path)


def test_model_of_another_layout_is_model_error(tmp_path: Path) -> None:
    path, _, _ = linear_model(tmp_path / "m.safetensors", obs_layout="lidar24/3.5m+something_else")
    with pytest.raises(tsd.ModelError, match="obs_layout"):
        tsd.Policy.load(path)


def test_model_of_another_dimension_is_refused_by_the_env(tmp_path: Path) -> None:
    layout = "lidar16/3.5m+box(d/10m,cos,sin)+goal_from_box(d/10m,cos,sin)+yaw4(cos,sin)"
    path, _, _ = linear_model(
        tmp_path / "m16.safetensors", obs_dim=24, obs_layout=layout, env_config={"n_rays": 16}
    )
    policy = tsd.Policy.load(path)
    env = tsd.PushBoxEnv()
    with pytest.raises(tsd.ModelError, match="obs_dim"):
        policy.check_compatible(env)
    obs, _ = env.reset(seed=0)
    with pytest.raises(tsd.ModelError, match="24 floats, got 32"):
        policy.act(obs)
    policy.check_compatible(tsd.PushBoxEnv(n_rays=16))


def test_model_whose_sizes_do_not_match_its_tensors_is_model_error(tmp_path: Path) -> None:
    w = np.zeros((32, 5), np.float32)
    b = np.zeros(5, np.float32)
    path = write_model(tmp_path / "m.safetensors", [(w, b)], meta_overrides={"sizes": [32, 7]})
    with pytest.raises(tsd.ModelError):
        tsd.Policy.load(path)


def test_render_width_out_of_range_is_config_error() -> None:
    env = tsd.PushEnv()
    env.reset(0)
    with pytest.raises(tsd.ConfigError, match="width"):
        env.render(0)


@pytest.mark.parametrize("side", [math.nan, math.inf, -6.0, 2.5])
def test_evaluate_refuses_a_bad_sle_size_before_it_names_a_model(side: float) -> None:
    # NaN once rounded to the shipped name `buildings0` and surfaced as a missing file.
    with pytest.raises(tsd.ConfigError, match="sle_size"):
        tsd.evaluate(map="corridor", sle_size=side, trials=1)


def test_plan_json_indent_is_bounded_and_broken_plan_json_is_plan_error() -> None:
    plan = tsd.decompose("corridor", sle_size=8, max_subgoal_distance=2)
    assert tsd.Plan.from_json(plan.to_json(indent=2)) == plan
    with pytest.raises(tsd.ConfigError, match="indent"):
        plan.to_json(indent=10**9)  # once allocated gigabytes and aborted the interpreter
    import json

    good = json.loads(plan.to_json())
    for field, value, want in [
        ("subgoals", [], "subgoals: empty"),
        ("sle_size_m", -8, "sle_size_m"),
        ("subgoal_roles", ["path"], "subgoal_roles"),
    ]:
        with pytest.raises(tsd.PlanError, match=want):
            tsd.Plan.from_json(json.dumps({**good, field: value}))


def test_a_start_at_the_goal_is_a_one_sub_goal_plan_not_a_panic() -> None:
    plan = tsd.decompose("corridor", start=(5, 1), goal=(5, 1), sle_size=8, max_subgoal_distance=2)
    assert len(plan.subgoals) == 1 and tuple(plan.subgoals[-1]) == (5, 1)


def test_a_goal_outside_the_walls_is_refused() -> None:
    env = tsd.PushBoxEnv()
    with pytest.raises(tsd.TsdError, match="outside the boundary"):
        env.reset(seed=0, options={"goal": (100.0, 100.0)})
    env.reset(seed=0, options={"goal": (3.0, 3.0)})  # inside: fine


def test_non_finite_observations_are_refused_by_the_policy() -> None:
    policy = tsd.Policy.load("sle6")
    obs = np.zeros(policy.obs_dim, np.float32)
    for bad in (np.nan, np.inf):
        row = obs.copy()
        row[3] = bad
        with pytest.raises(tsd.ConfigError, match="element 3"):
            policy.act(row)
        with pytest.raises(tsd.ConfigError, match="element 3"):
            policy.q_values(row)
        with pytest.raises(tsd.ConfigError, match="row 1, element 3"):
            policy.act(np.stack([obs, row]))
    # A strided view of a valid observation is an observation, not a TypeError.
    wide = np.zeros(2 * policy.obs_dim, np.float32)
    assert policy.act(wide[::2]) == policy.act(obs)


def test_vector_seeds_must_be_integers_and_strided_actions_are_actions() -> None:
    env = tsd.PushBoxVectorEnv(2)
    for bad in ([1.5, 2], ["1", "2"], [True, 2]):
        with pytest.raises(tsd.ConfigError, match="seed"):
            env.reset(seed=bad)
    with pytest.raises(tsd.ConfigError, match="seed"):
        env.reset(seed=1.5)  # type: ignore[arg-type]
    env.reset(seed=[1, 2])
    env.step(np.arange(4)[::2])


def test_a_sub_goal_budget_beyond_the_maximum_is_refused_before_it_runs() -> None:
    with pytest.raises(tsd.ConfigError, match="budget_per_subgoal"):
        tsd.evaluate(map="maze", tsd=False, runner="paper", trials=1, subgoal_budget=2**32 - 1)


def test_a_bool_is_not_an_action_and_flags_are_not_dropped() -> None:
    env = tsd.PushBoxEnv()
    env.reset(seed=0)
    with pytest.raises(tsd.ActionError, match="bool"):
        env.step(True)
    with pytest.raises(tsd.ModelError, match="not a model file"):
        tsd.Policy.load("/dev/null")


def test_transport_setup_checks_its_arguments() -> None:
    env = tsd.PushEnv(map="corridor")
    with pytest.raises(tsd.ResetNeeded, match="transport_setup"):
        env.transport_start(0)
    plan = tsd.decompose("corridor", sle_size=8.0, max_subgoal_distance=2.0)
    other = tsd.decompose("maze", sle_size=8.0, max_subgoal_distance=2.0)
    with pytest.raises(tsd.ConfigError, match="plan"):
        env.transport_setup()
    with pytest.raises(tsd.ConfigError, match="plan"):
        env.transport_setup(plan=plan, goal=(12.0, 1.0))
    with pytest.raises(tsd.ConfigError, match="another map"):
        env.transport_setup(plan=other, runner="buildings")
    with pytest.raises(tsd.ConfigError, match="runner"):
        env.transport_setup(plan=plan, runner="fast")
    with pytest.raises(tsd.ConfigError, match="subgoal_radius"):
        env.transport_setup(plan=plan, subgoal_radius=math.nan)
    with pytest.raises(tsd.ConfigError, match="budget"):
        env.transport_setup(plan=plan, subgoal_budget=0)
    with pytest.raises(tsd.ConfigError, match="goal"):
        env.transport_setup(start=(3.0, 1.0), goal=(math.inf, 1.0))
    env.transport_setup(plan=plan, runner="buildings")
    env.transport_start(0)
    assert env.transport_info()["num_subgoals"] == len(plan.subgoals)


def test_numpy_numbers_are_numbers_and_floats_are_not_truncated_to_ints() -> None:
    env = tsd.TransportEnv(
        map="corridor", subgoal_radius=np.float32(0.5), subgoal_budget=np.int64(500)
    )
    assert env.subgoal_radius == 0.5 and env.subgoal_budget == 500
    with pytest.raises(tsd.ConfigError, match="subgoal_budget"):
        tsd.TransportEnv(map="corridor", subgoal_budget=2**40)
    for bad in (2.5, "480", True, 0):
        with pytest.raises(tsd.ConfigError, match="render_width"):
            tsd.PushBoxEnv(render_mode="rgb_array", render_width=bad)


def test_an_initial_model_of_other_sizes_names_hidden(tmp_path: Path) -> None:
    with pytest.raises(tsd.ConfigError, match="hidden.*initial model"):
        tsd.train(
            6.0,
            init_model="sle6",
            config={"hidden": [8]},
            max_episodes=1,
            progress=False,
            out=tmp_path / "run",
        )
    assert not (tmp_path / "run").exists(), "a refused run left its folder behind"
