"""`tsd.evaluate_sle` and `tsd eval` without `--map` run one Rust function
(`tsd_dqn::evaluate_sle`) and give the same report: the same keys and the same values, with the
plain greedy policy and through a runner's step rules."""

import pytest
import tsd
from conftest import assert_same_report, cli_eval


def test_the_greedy_sle_evaluation_is_the_clis_with_its_defaults() -> None:
    cli = cli_eval("--trials", "6")
    py = tsd.evaluate_sle(trials=6)
    assert_same_report(cli, py)
    assert py["model"] == "<built-in>/buildings12.safetensors"
    assert py["sle_size"] == 12.0 and py["seed_base"] == 2_000_000_000
    assert py["trials"] == 6 and 0 <= py["successes"] <= 6
    assert "mean_return" in py and "runner" not in py


def test_the_runner_sle_evaluation_is_the_clis_for_another_robot_and_seed(tmp_path) -> None:
    args = ["--model", "buildings_tb3_burger12", "--trials", "5", "--seed", "7"]
    cli = cli_eval(*args, "--runner", "buildings")
    py = tsd.evaluate_sle(model="buildings_tb3_burger12", trials=5, seed=7, runner="buildings")
    assert_same_report(cli, py)
    assert py["runner"] == "buildings" and py["robot"] == "tb3_burger"
    assert py["seed_base"] == 2_000_000_007
    assert set(py["failures"]) == {"collision", "budget"}
    assert len(py["failed_episodes"]) == py["trials"] - py["successes"]
    # A runner's settings: a TOML file for the CLI, a dict for Python, over `buildings`.
    toml = tmp_path / "runner.toml"
    toml.write_text("burst_steps = 0\n")
    cli = cli_eval(*args, "--runner-config", str(toml))
    py = tsd.evaluate_sle(
        model="buildings_tb3_burger12", trials=5, seed=7, runner_config={"burst_steps": 0}
    )
    assert_same_report(cli, py)
    assert py["runner_config"]["burst_steps"] == 0 and py["bursts"] == 0


def test_the_papers_runner_takes_the_greedy_episodes_steps() -> None:
    greedy = tsd.evaluate_sle(model="sle6", trials=8)
    paper = tsd.evaluate_sle(model="sle6", trials=8, runner="paper")
    assert greedy["sle_size"] == 6.0 and greedy["sle_regime"] == "empty"
    assert (paper["successes"], paper["mean_steps"]) == (
        greedy["successes"],
        greedy["mean_steps"],
    )


def test_another_regime_and_object_are_the_clis_and_warned_about() -> None:
    cli = cli_eval("--trials", "4", "--sle-regime", "empty", "--object", "box:0.5")
    with pytest.warns(UserWarning, match="box:0.5"):
        py = tsd.evaluate_sle(trials=4, sle_regime="empty", object="box:0.5")
    assert_same_report(cli, py)
    assert py["sle_regime"] == "empty" and py["object"].startswith("box:0.5")


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"trials": 0}, "trials"),
        ({"seed": 2**64 - 1}, "seed"),
        ({"runner": "fast"}, "runner"),
        ({"runner_config": {"no_such_field": 1}}, "no_such_field"),
        ({"runner_config": {"burst_steps": -3}}, "burst_steps"),
        ({"sle_regime": "forest"}, "sle_regime"),
        ({"model": "sle6", "models": "paper"}, "models"),
        ({"sle_size": float("nan")}, "sle_size"),
    ],
)
def test_bad_arguments_raise_a_config_error_naming_them(kwargs, needle) -> None:
    with pytest.raises(tsd.ConfigError, match=needle):
        tsd.evaluate_sle(**kwargs)


@pytest.mark.parametrize("runner", [None, "buildings"])
def test_the_gif_of_an_sle_episode_is_the_clis(runner, tmp_path) -> None:
    path = tmp_path / "sle.gif"
    extra = ["--runner", runner] if runner else []
    cli = cli_eval("--trials", "4", "--gif", str(path), "--gif-trial", "2", *extra)
    py = tsd.evaluate_sle(trials=4, gif=path, gif_trial=2, runner=runner)
    assert_same_report(cli, py)
    g = py["gif"]
    assert g["replay_matches_evaluation"] is True and g["trial"] == 2, g
    assert g["seed"] == 2_000_000_002 and path.read_bytes()[:6] == b"GIF89a"
    with pytest.raises(tsd.ConfigError, match="gif_trial"):
        tsd.evaluate_sle(trials=4, gif=path, gif_trial=4, runner=runner)
