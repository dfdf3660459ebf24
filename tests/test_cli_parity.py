"""`tsd eval --map M --json` and `tsd.evaluate(map=M)` build the same cell with the same defaults
(L, d_max, planner, runner, models, seeds; tsd-sim's `cell` module) and give the same report:
the same keys and the same values."""

import pytest
import tsd
from conftest import assert_same_report, cli_eval


@pytest.mark.parametrize("extra", [[], ["--paper"]])
def test_cli_and_python_evaluate_give_the_same_cell_with_their_defaults(extra) -> None:
    cli = cli_eval("--map", "corridor", "--trials", "6", *extra)
    py = tsd.evaluate(map="corridor", trials=6, paper=bool(extra))
    assert_same_report(cli, py)
    assert cli["sle_size"] == 12.0 and cli["max_subgoal_distance"] == 4.0
    for key in ("model_sle_size", "warning", "picture", "model"):
        assert key in py, f"tsd.evaluate's report lacks {key}"
    family = "sle12" if extra else "buildings12"
    assert py["model"] == f"<built-in>/{family}.safetensors"


def test_a_named_model_runs_at_its_own_l_in_the_cli_and_in_python() -> None:
    # Was: tsd.evaluate(model="sle6") ran at L = 12, d_max = 4 (the default L, not the model's).
    by_name = tsd.evaluate(map="corridor", model="sle6", trials=3)
    by_policy = tsd.evaluate(map="corridor", model=tsd.Policy.load("sle6"), trials=3)
    cli = cli_eval("--map", "corridor", "--model", "sle6", "--trials", "3")
    for r in (by_name, by_policy, cli):
        assert (r["sle_size"], r["max_subgoal_distance"]) == (6.0, 3.0), r
        assert r["model_sle_size"] == 6.0 and r["warning"] is None
    assert_same_report(cli, by_name)
    assert_same_report(cli, by_policy)


def test_a_model_run_at_another_l_is_warned_about_in_both_reports() -> None:
    py = tsd.evaluate(map="corridor", model="sle6", sle_size=8.0, trials=1)
    cli = cli_eval("--map", "corridor", "--model", "sle6", "--sle-size", "8", "--trials", "1")
    assert py["warning"] and "trained for L = 6 m" in py["warning"]
    assert_same_report(cli, py)


def test_without_tsd_both_reports_agree() -> None:
    py = tsd.evaluate(map="corridor", tsd=False, trials=2)
    cli = cli_eval("--map", "corridor", "--no-tsd", "--trials", "2")
    assert py["max_subgoal_distance"] is None and py["n_subgoals"] == 1
    assert_same_report(cli, py)
