"""The object, the robot and the SLE regime in the Gymnasium environments: Gymnasium's checker
passes on ``tsd/PushBox-v0`` and ``tsd/Transport-v0`` with each object and each robot, the
vector environment steps as the single ones do with them, and the settings given are the ones
the native environment runs (``object=``, ``robot=``, ``perturb=``, ``sle_regime=``)."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest
import tsd
from gymnasium.utils.env_checker import check_env

OBJECTS = ["box:0.3", "box:0.55", "rect:0.6x0.3", "cylinder:0.4", "box:0.5,mass=2.0"]
ROBOTS = ["paper", "tb3_burger", "tb3_waffle_pi"]
# Each object once and each robot once, plus the object × robot pairs of the acceptance list
# at the heaviest and widest: the checker takes about 0.1 s an environment.
PAIRS = [(o, r) for o in OBJECTS for r in ROBOTS]


def native_config(env: gym.Env) -> dict:
    return json.loads(env.unwrapped.native.config)


@pytest.mark.parametrize(("obj", "robot"), PAIRS)
def test_pushbox_passes_the_checker_with_each_object_and_robot(obj: str, robot: str) -> None:
    env = gym.make("tsd/PushBox-v0", sle_size=4.0, object=obj, robot=robot)
    check_env(env.unwrapped)
    cfg = native_config(env)
    profile = next(p for p in tsd.robots() if p["name"] == robot)
    np.testing.assert_allclose(cfg["actions"], profile["actions"], rtol=1e-6)
    assert cfg["physics"]["robot_footprint"] == profile["footprint"]
    env.close()


@pytest.mark.parametrize("obj", OBJECTS)
def test_transport_passes_the_checker_with_each_object(obj: str) -> None:
    env = gym.make(
        "tsd/Transport-v0",
        map="corridor",
        sle_size=8.0,
        max_subgoal_distance=4.0,
        object=obj,
        robot="tb3_burger",
    )
    check_env(env.unwrapped)
    own = tsd.decompose(
        "corridor", sle_size=8.0, max_subgoal_distance=4.0, object=obj, robot="tb3_burger"
    )
    assert env.unwrapped.plan.to_json() == own.to_json(), "the plan is for the object"
    env.close()


@pytest.mark.parametrize("robot", ROBOTS)
def test_transport_passes_the_checker_with_each_robot(robot: str) -> None:
    env = gym.make("tsd/Transport-v0", map="simple_polygon", max_subgoal_distance=None, robot=robot)
    check_env(env.unwrapped)
    env.close()


def test_pushbox_in_the_building_regime_passes_the_checker_and_draws_walls() -> None:
    env = gym.make("tsd/PushBox-v0", sle_size=6.0, sle_regime="buildings", object="box:0.55")
    check_env(env.unwrapped)
    assert native_config(env)["sle_regime"] == "buildings"
    empty = tsd.PushBoxEnv(sle_size=6.0)
    built = env.unwrapped
    # Over a few seeds, the building regime's lidar sees walls inside the square that the
    # empty square never has: some beam reads shorter than in the empty SLE.
    shorter = 0
    for seed in range(6):
        a, _ = empty.reset(seed=seed)
        b, _ = built.reset(seed=seed)
        assert a.shape == b.shape
        shorter += int(b[:24].min() < a[:24].min())
    assert shorter > 0, "the building regime looked like the empty square on every seed"
    env.close()


def test_the_vector_env_takes_the_pair_and_steps_as_the_single_envs() -> None:
    kw = dict(sle_size=6.0, object="cylinder:0.4", robot="tb3_waffle_pi", sle_regime="buildings")
    venv = tsd.PushBoxVectorEnv(3, **kw)
    singles = [tsd.PushBoxEnv(**kw) for _ in range(3)]
    assert venv.single_observation_space == singles[0].observation_space
    obs, _ = venv.reset(seed=10)
    for i, e in enumerate(singles):
        o, _ = e.reset(seed=10 + i)
        np.testing.assert_array_equal(obs[i], o)
    rng = np.random.default_rng(0)
    for _ in range(40):
        actions = rng.integers(0, 5, size=3)
        obs, rew, term, trunc, _ = venv.step(actions)
        for i, e in enumerate(singles):
            assert venv.single_observation_space.contains(obs[i])
            o, r, t, tr, _ = e.step(int(actions[i]))
            np.testing.assert_array_equal(obs[i], o)
            assert (rew[i], term[i], trunc[i]) == (pytest.approx(r), t, tr)
        if term.any() or trunc.any():
            break
    venv.close()


def test_decompose_keeps_the_clearance_of_a_larger_object() -> None:
    plain = tsd.decompose("simple_polygon")
    assert tsd.decompose("simple_polygon", object="box:0.4", robot="paper").to_json() == (
        plain.to_json()
    )
    assert tsd.decompose("simple_polygon", object="box:0.6").clearance > plain.clearance
    with pytest.raises(tsd.ConfigError, match="sphere"):
        tsd.decompose("simple_polygon", object="sphere:1")


def test_the_vector_env_from_make_vec_takes_the_kwargs() -> None:
    venv = gym.make_vec(
        "tsd/PushBox-v0",
        num_envs=2,
        vectorization_mode="vector_entry_point",
        object="rect:0.6x0.3",
        robot="tb3_burger",
        sle_regime="buildings",
    )
    obs, _ = venv.reset(seed=0)
    assert obs.shape[0] == 2
    venv.close()


def test_perturb_reaches_the_native_config() -> None:
    env = tsd.PushBoxEnv(perturb="realistic")
    assert native_config(env)["sensing"]["dropout_prob"] > 0
    assert native_config(tsd.PushBoxEnv())["sensing"]["dropout_prob"] == 0


def test_the_shortcuts_stay_over_the_robot() -> None:
    env = tsd.PushBoxEnv(robot="tb3_burger", n_rays=16, max_steps=77)
    cfg = native_config(env)
    assert (cfg["n_rays"], cfg["max_steps"]) == (16, 77)
    assert env.observation_space.shape == (16 + 8,)


@pytest.mark.parametrize(
    ("kwargs", "error", "words"),
    [
        ({"object": "sphere:0.4"}, tsd.ConfigError, "sphere"),
        ({"object": "box:0"}, tsd.ConfigError, "box:0"),
        ({"robot": "roomba"}, tsd.ConfigError, "roomba"),
        ({"robot": "/nonexistent/robot.toml"}, FileNotFoundError, "/nonexistent/robot.toml"),
        ({"perturb": "stormy"}, tsd.ConfigError, "stormy"),
        ({"sle_regime": "forest"}, tsd.ConfigError, "forest"),
        ({"object": 0.4}, tsd.ConfigError, "object"),
    ],
)
def test_bad_values_raise_the_named_errors(kwargs: dict, error: type, words: str) -> None:
    for make in (
        lambda: tsd.PushBoxEnv(**kwargs),
        lambda: tsd.PushBoxVectorEnv(2, **kwargs),
    ):
        with pytest.raises(error, match=words.replace("/", ".")):
            make()


def test_the_envs_pickle_with_the_pair() -> None:
    import pickle

    env = tsd.PushBoxEnv(object="cylinder:0.4", robot="tb3_burger", sle_regime="buildings")
    env.reset(seed=1)
    copy = pickle.loads(pickle.dumps(env))
    assert native_config(copy) == native_config(env)


def test_robots_lists_the_profiles() -> None:
    robots = tsd.robots()
    assert [r["name"] for r in robots] == ROBOTS
    burger = robots[1]
    assert (burger["max_v_mps"], burger["max_omega_radps"]) == (
        pytest.approx(0.22),
        pytest.approx(2.84),
    )
    assert burger["lidar"]["model"] == "LDS-01"
    assert len(burger["actions"]) == 5
