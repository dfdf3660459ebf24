"""``tsd.Policy`` (load, act on one observation and on a batch, metadata) and
``tsd.evaluate`` (the fields of ``tsd eval --json``, agreement with ``tsd/Transport-v0``)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import tsd
from conftest import MODELS, linear_model, shipped_model


def test_act_on_one_observation_is_the_argmax_of_the_q_values(linear_policy) -> None:
    policy, w, b = linear_policy
    env = tsd.PushBoxEnv()
    obs, _ = env.reset(seed=0)
    q = obs.astype(np.float64) @ w + b
    action = policy.act(obs)
    assert isinstance(action, int)
    assert action == int(np.argmax(q)), f"act gave {action}, argmax Q is {np.argmax(q)}"
    assert np.allclose(policy.q_values(obs), q, atol=1e-4)


def test_act_on_a_batch_gives_an_int_array(linear_policy) -> None:
    policy, w, b = linear_policy
    venv = tsd.PushBoxVectorEnv(6)
    obs, _ = venv.reset(seed=0)
    actions = policy.act(obs)
    assert isinstance(actions, np.ndarray) and actions.dtype == np.int64
    assert actions.shape == (6,)
    expected = np.argmax(obs.astype(np.float64) @ w + b, axis=1)
    assert np.array_equal(actions, expected)
    assert np.array_equal(policy.act(obs.astype(np.float64)), expected), "float64 input"
    assert np.array_equal(policy.act(obs[::2]), expected[::2]), "non-contiguous input"


def test_policy_reports_its_metadata(linear_policy) -> None:
    policy, _, _ = linear_policy
    assert policy.obs_dim == 32 and policy.n_actions == 5 and policy.sle_size == 6.0
    assert policy.obs_layout.startswith("lidar24/")
    meta = json.loads(policy.metadata)
    assert meta["sizes"] == [32, 5]
    assert json.loads(policy.env_config)["n_rays"] == 24
    policy.check_compatible(tsd.PushBoxEnv())
    assert policy.path is not None and policy.path.name == "linear.safetensors"


def test_named_models_are_found_in_tsd_models_dir(tmp_path: Path, monkeypatch) -> None:
    linear_model(tmp_path / "mine.safetensors")
    monkeypatch.setenv("TSD_MODELS_DIR", str(tmp_path))
    assert tsd.Policy.load("mine").obs_dim == 32


def test_evaluate_reports_the_fields_of_tsd_eval(tmp_path: Path) -> None:
    path, _, _ = linear_model(tmp_path / "m.safetensors")
    report = tsd.evaluate(
        map="corridor",
        model=str(path),
        sle_size=8.0,
        max_subgoal_distance=4.0,
        trials=3,
        seed=0,
        subgoal_budget=50,
    )
    for key in (
        "map",
        "sle_size",
        "max_subgoal_distance",
        "trials",
        "successes",
        "success_rate",
        "mean_object_travel_m",
        "mean_robot_travel_m",
        "shortest_path_m",
        "mean_steps",
        "failures",
    ):
        assert key in report, f"the report lacks {key}"
    assert report["map"] == "corridor" and report["trials"] == 3
    assert report["successes"] + sum(report["failures"].values()) == 3
    assert 19.0 < report["shortest_path_m"] < 21.5


def test_evaluate_is_deterministic_and_matches_the_transport_env(tmp_path: Path) -> None:
    path, _, _ = linear_model(tmp_path / "m.safetensors", seed=3)
    policy = tsd.Policy.load(path)
    kw = {
        "map": "corridor",
        "sle_size": 8.0,
        "max_subgoal_distance": 2.0,
        "trials": 3,
        "seed": 10,
        "subgoal_budget": 40,
        "keep_trials": True,
        "runner": "paper",
    }
    a = tsd.evaluate(model=policy, **kw)
    b = tsd.evaluate(model=policy, **kw)
    assert a["trial_results"] == b["trial_results"], "evaluate is not deterministic"
    env = tsd.TransportEnv(
        map="corridor", sle_size=8.0, max_subgoal_distance=2.0, subgoal_budget=40
    )
    for trial in a["trial_results"]:
        obs, info = env.reset(seed=trial["seed"])
        steps, terminated, truncated = 0, False, False
        while not (terminated or truncated):
            obs, _, terminated, truncated, info = env.step(policy.act(obs))
            steps += 1
        assert steps == trial["steps"], f"trial {trial['seed']}: {steps} vs {trial['steps']} steps"
        assert info["is_success"] == trial["success"]
        assert abs(info["box_travel_m"] - trial["object_travel_m"]) < 1e-4


def test_without_decomposition_evaluate_uses_the_goal_alone(tmp_path: Path) -> None:
    path, _, _ = linear_model(tmp_path / "m.safetensors")
    report = tsd.evaluate(
        map="corridor",
        model=str(path),
        sle_size=8.0,
        tsd=False,
        trials=2,
        subgoal_budget=20,
    )
    assert report["max_subgoal_distance"] is None and report["n_subgoals"] == 1


def test_shipped_sle6_model_reaches_the_goal_in_a_seeded_episode() -> None:
    shipped_model("sle6")
    policy = tsd.Policy.load("sle6")
    env = tsd.PushBoxEnv(sle_size=6.0, config=json.loads(policy.env_config))
    policy.check_compatible(env)
    successes = 0
    for seed in range(5):
        obs, info = env.reset(seed=seed)
        terminated = truncated = False
        while not (terminated or truncated):
            obs, _, terminated, truncated, info = env.step(policy.act(obs))
        successes += info["is_success"]
    assert successes >= 4, f"the shipped sle6 model reached the goal in {successes}/5 episodes"


def test_shipped_models_are_built_into_the_extension() -> None:
    shipped_model("sle6")
    assert "sle6" in tsd.builtin_models(), (
        "models/sle6.safetensors exists but the extension was built without it"
    )


@pytest.mark.slow
def test_shipped_sle8_model_transports_the_box_through_the_corridor() -> None:
    shipped_model("sle8")
    report = tsd.evaluate(
        map="corridor", model="sle8", sle_size=8.0, max_subgoal_distance=4.0, trials=10, seed=0
    )
    assert report["success_rate"] >= 0.5, f"sle8 on the corridor: {report['success_rate']}"


def test_builtin_model_loads_when_no_models_folder_is_found(monkeypatch, tmp_path) -> None:
    if "sle6" not in tsd.builtin_models():
        pytest.skip("the extension was built without models/sle6.safetensors")
    monkeypatch.delenv("TSD_MODELS_DIR", raising=False)
    monkeypatch.chdir(tmp_path)
    policy = tsd.Policy.load("sle6")
    assert str(policy.path) == "<built-in>/sle6.safetensors"
    on_disk = MODELS / "sle6.safetensors"
    if on_disk.is_file():
        obs, _ = tsd.PushBoxEnv().reset(seed=0)
        assert policy.act(obs) == tsd.Policy.load(on_disk).act(obs)


def test_the_working_directory_is_not_searched_for_a_name(monkeypatch, tmp_path) -> None:
    if "sle6" not in tsd.builtin_models():
        pytest.skip("the extension was built without models/sle6.safetensors")
    monkeypatch.delenv("TSD_MODELS_DIR", raising=False)
    monkeypatch.chdir(tmp_path)
    (tmp_path / "models").mkdir()
    (tmp_path / "models" / "sle6.safetensors").write_bytes(b"not a model")
    (tmp_path / "sle6").write_bytes(b"not a model either")
    assert str(tsd.Policy.load("sle6").path) == "<built-in>/sle6.safetensors"
    # A path is a path: with a folder, or with the suffix.
    with pytest.raises(tsd.ModelError):
        tsd.Policy.load("models/sle6.safetensors")
    linear_model(tmp_path / "here.safetensors")
    assert tsd.Policy.load("here.safetensors").obs_dim == 32
    with pytest.raises(FileNotFoundError, match="sle6"):
        tsd.Policy.load("here")  # a name: not a file of the working directory


def test_transport_env_replays_the_trials_of_evaluate_with_the_shipped_model() -> None:
    shipped_model("sle8")
    policy = tsd.Policy.load("sle8")
    kw = {"map": "simple_polygon", "sle_size": 8.0, "max_subgoal_distance": 2.0}
    # TransportEnv is the paper's runner (Algorithm 5).
    report = tsd.evaluate(model=policy, trials=3, seed=0, keep_trials=True, runner="paper", **kw)
    env = tsd.TransportEnv(**kw)
    for trial in report["trial_results"]:
        obs, info = env.reset(seed=trial["seed"])
        steps, terminated, truncated = 0, False, False
        while not (terminated or truncated):
            obs, _, terminated, truncated, info = env.step(policy.act(obs))
            steps += 1
        assert steps == trial["steps"], f"trial {trial['seed']}: {steps} vs {trial['steps']}"
        assert info["is_success"] == trial["success"]
        reached = info["subgoal_index"] + int(info["is_success"])
        assert reached == trial["subgoals_reached"], f"trial {trial['seed']} sub-goals differ"


@pytest.mark.parametrize(
    ("kw", "words"),
    [
        ({"paper": True, "runner": "paper"}, "fixes the runner"),
        ({"paper": True, "models": "paper"}, "fixes the runner and the models"),
        ({"tsd": False, "max_subgoal_distance": 2.0}, "without decomposition"),
        ({"model": "sle6", "models": "paper"}, "picks a shipped model"),
        ({"models": "nope"}, "unknown model family"),
        ({"runner": "nope"}, "unknown runner"),
    ],
)
def test_evaluate_refuses_contradictory_or_unknown_settings(kw, words) -> None:
    with pytest.raises(tsd.ConfigError, match=words):
        tsd.evaluate(map="corridor", trials=1, **kw)
