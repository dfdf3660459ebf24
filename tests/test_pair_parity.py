"""``tsd eval --object --robot --perturb`` and ``tsd.evaluate(object=, robot=, perturb=)`` run
the same cell (tsd-sim's ``Pair`` laid over the model's environment, the planner's clearances
from the object) and give the same trials: trial for trial the same success, failure and steps,
and the same report. A pair that is not the model's is warned about in both."""

from __future__ import annotations

import warnings

import pytest
import tsd
from conftest import REPO, TIMING_KEYS, cli_eval

COMBOS = [
    ("corridor", ["cylinder:0.4", "tb3_burger", "realistic"]),
    ("corridor", ["rect:0.6x0.3", "tb3_waffle_pi", "none"]),
    ("simple_polygon", ["box:0.5,mass=2.0", "paper", "realistic"]),
]
#: The robots with a shipped model of their own (``buildings_<robot>12``, objects drawn): the
#: default model is that one, trained with the robot and these objects, so nothing is warned.
OWN_MODEL = {"tb3_burger", "tb3_waffle_pi"}
TRIALS = 2


@pytest.mark.parametrize(
    "args",
    [
        {"robot": "tb3_waffle_pi"},
        {"robot": "tb3_burger"},
        {"robot": "tb3_waffle_pi", "sle_size": 6.0},
        {"robot": "tb3_waffle_pi", "paper": True},
        {"robot": "tb3_waffle_pi", "models": "paper"},
        {"sle_size": 8.0},
        {},
    ],
)
def test_default_model_is_the_one_both_front_ends_pick(args: dict) -> None:
    """``tsd.default_model`` names the model ``tsd eval`` and ``tsd.evaluate`` load without one."""
    name = tsd.default_model(**args)
    flags = []
    for key, flag in [("robot", "--robot"), ("sle_size", "--sle-size"), ("models", "--models")]:
        if key in args:
            flags += [flag, str(args[key])]
    if args.get("paper"):
        flags.append("--paper")
    cli = cli_eval("--map", "corridor", "--trials", "1", *flags)
    assert cli["model"] == f"<built-in>/{name}.safetensors", (args, name, cli["model"])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a robot that is not the model's own is warned about
        py = tsd.evaluate(map="corridor", trials=1, **args)
    assert py["model"] == cli["model"], (args, py["model"])


def test_default_model_refuses_bad_values() -> None:
    with pytest.raises(tsd.ConfigError, match="sle_size"):
        tsd.default_model(sle_size=float("nan"))
    with pytest.raises(tsd.ConfigError, match="unknown model family"):
        tsd.default_model(models="nope")
    with pytest.raises(tsd.TsdError, match="nope"):
        tsd.default_model(robot="nope")


@pytest.mark.parametrize(("floor", "pair"), COMBOS)
def test_cli_and_python_give_the_same_trials_with_the_pair(floor: str, pair: list[str]) -> None:
    obj, robot, perturb = pair
    flags = ["--object", obj, "--robot", robot, "--perturb", perturb]
    spec = floor if not floor.endswith(".yaml") else str(REPO / floor)

    def run() -> dict:
        return tsd.evaluate(
            map=spec,
            trials=TRIALS,
            keep_trials=True,
            object=obj,
            robot=robot,
            perturb=perturb,
        )

    if robot in OWN_MODEL:
        py = run()
        assert py["warning"] is None, py["warning"]
        assert py["model"] == f"<built-in>/buildings_{robot}12.safetensors", py["model"]
    else:
        with pytest.warns(UserWarning, match="the model was trained with"):
            py = run()
    trials = py.pop("trial_results")
    assert [t["seed"] for t in trials] == list(range(TRIALS))
    cli = cli_eval("--map", spec, "--trials", str(TRIALS), *flags)
    assert set(cli) == set(py), set(cli) ^ set(py)
    for key in set(cli) - TIMING_KEYS:
        assert cli[key] == py[key], f"{key}: CLI {cli[key]!r}, Python {py[key]!r}"
    assert (py["robot"], py["perturb"]) == (robot, perturb)
    assert py["object"].startswith(obj.split(",")[0])
    # Trial by trial: `tsd eval --trials 1 --seed s` is trial s of the Python run.
    for t in trials:
        one = cli_eval("--map", spec, "--trials", "1", "--seed", str(t["seed"]), *flags)
        assert one["successes"] == int(t["success"]), (t, one)
        assert one["mean_steps"] == t["steps"], (t, one)
        failed = {k for k, n in one["failures"].items() if n}
        assert failed == ({t["failure"]} if t["failure"] else set()), (t, one)


def test_the_default_pair_is_the_models_and_moves_nothing() -> None:
    plain = tsd.evaluate(map="corridor", trials=2, keep_trials=True)
    named = tsd.evaluate(
        map="corridor",
        trials=2,
        keep_trials=True,
        object="box:0.4",
        robot="paper",
        perturb="none",
    )
    for r in (plain, named):
        r.pop("wall_time_s")
    assert plain == named
    assert plain["warning"] is None
    assert (plain["object"], plain["robot"], plain["perturb"]) == (
        "box:0.4,mass=0.5,friction=0.5",
        "paper",
        "none",
    )


def test_a_perturbed_evaluation_is_reproducible() -> None:
    runs = [
        tsd.evaluate(map="corridor", trials=2, keep_trials=True, perturb="realistic")
        for _ in range(2)
    ]
    assert runs[0]["perturb"] == "realistic" and runs[0]["warning"] is None
    assert runs[0]["trial_results"] == runs[1]["trial_results"], "the same seeds, the same trials"


@pytest.mark.parametrize(
    ("kwargs", "error", "words"),
    [
        ({"object": "sphere:0.4"}, tsd.ConfigError, "sphere"),
        ({"robot": "roomba"}, tsd.ConfigError, "roomba"),
        ({"robot": "missing/robot.toml"}, FileNotFoundError, "missing/robot.toml"),
        ({"perturb": "stormy"}, tsd.ConfigError, "stormy"),
    ],
)
def test_bad_values_raise_the_named_errors(kwargs: dict, error: type, words: str) -> None:
    with pytest.raises(error, match=words):
        tsd.evaluate(map="corridor", trials=1, **kwargs)
    with pytest.raises(error, match=words):
        tsd.train(sle_size=3.0, total_timesteps=10, progress=False, **kwargs)


def test_substeps_reach_both_front_ends_alike_and_are_warned_about() -> None:
    """``tsd eval --substeps N`` and ``tsd.evaluate(substeps=N)``: the same trials in the finer
    physics, the count in the report, a warning when it is not the model's (the shipped
    models' is 1), and different trials than the model's own physics."""
    py = tsd.evaluate(map="corridor", trials=TRIALS, keep_trials=True, substeps=4)
    assert py["substeps"] == 4
    assert "trained at substeps = 1 and is run at substeps = 4" in py["warning"]
    cli = cli_eval("--map", "corridor", "--trials", str(TRIALS), "--substeps", "4")
    trials = py.pop("trial_results")
    for key in set(cli) - TIMING_KEYS:
        assert cli[key] == py[key], f"{key}: CLI {cli[key]!r}, Python {py[key]!r}"
    own = tsd.evaluate(map="corridor", trials=TRIALS, keep_trials=True)
    assert own["substeps"] == 1 and own["warning"] is None
    assert [t["steps"] for t in own["trial_results"]] != [t["steps"] for t in trials], (
        "4 substeps ran the trials of 1"
    )
    for bad in (0, 101):
        with pytest.raises(tsd.ConfigError, match="substeps"):
            tsd.evaluate(map="corridor", trials=1, substeps=bad)
